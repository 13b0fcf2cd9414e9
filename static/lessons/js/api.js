// Talking to the QuatLab server. Every number a lesson displays comes from
// here, so what the page shows IS quat_core's answer.

const BASE = "/api/v1";

export class ApiError extends Error {
  constructor(message, type) {
    super(message);
    this.type = type;
  }
}

function detailMessage(body) {
  const d = body && body.detail;
  if (Array.isArray(d) && d.length) return { msg: d.map((e) => e.msg).join("; "), type: d[0].type };
  if (typeof d === "string") return { msg: d, type: "error" };
  return { msg: "the server could not answer", type: "error" };
}

/** The reply body of BASE + path as JSON, or an ApiError with the server's message. */
async function request(path, init) {
  const res = await fetch(BASE + path, init);
  const data = await res.json().catch(() => null);
  if (!res.ok) {
    const { msg, type } = detailMessage(data);
    throw new ApiError(`${res.status}: ${msg}`, type);
  }
  return data;
}

export function post(path, body) {
  return request(path, {
    method: "POST",
    headers: { "Content-Type": "application/json" },
    body: JSON.stringify(body),
  });
}

export function get(path) {
  return request(path);
}

/** Run several operations in one request: ops is [[op, args], ...] or
 *  {name: [op, args]}; the reply has each op's whole reply body, or throws
 *  with the first op's error (a lesson's inputs are always valid, so an
 *  error here is worth showing). */
export async function batch(ops) {
  const named = !Array.isArray(ops);
  const entries = named ? Object.entries(ops) : ops.map((o, i) => [i, o]);
  const data = await post("/batch", { ops: entries.map(([, [op, args]]) => ({ op, args })) });
  const out = named ? {} : [];
  data.results.forEach((r, i) => {
    if (r && r.error) throw new ApiError(`${entries[i][1][0]}: ${r.error.msg}`, r.error.type);
    out[entries[i][0]] = r;
  });
  return out;
}

/** Like batch(), but yields only each op's `result`. */
export async function results(ops) {
  const out = await batch(ops);
  if (Array.isArray(out)) return out.map((r) => r.result);
  return Object.fromEntries(Object.entries(out).map(([k, r]) => [k, r.result]));
}

// How many widget updates are still running: tests (and a curious reader of
// the DOM) can wait for <html data-pending="0"> before reading the values.
let pending = 0;
function track(delta) {
  pending += delta;
  document.documentElement.dataset.pending = String(pending);
}
track(0);

/** Wraps an async update so that calls never overlap and a burst of calls
 *  (a slider dragged) runs once more at the end with the newest inputs:
 *  a late, older answer can never overwrite a newer one. */
export function latest(fn, onError) {
  let running = null;
  let queued = false;
  return function update() {
    if (running) {
      if (!queued) { queued = true; track(1); }
      return running;
    }
    track(1);
    running = (async () => {
      try { await fn(); } catch (e) { if (onError) onError(e); else console.info(e); }
    })().finally(() => {
      running = null;
      track(-1);
      if (queued) { queued = false; track(-1); update(); }
    });
    return running;
  };
}

// Every widget keeps its state in the URL's query string, so an instructor
// can bookmark a moment of a lesson and a reload brings it back.

const params = () => new URLSearchParams(location.search);

export function getStr(name, fallback) {
  const v = params().get(name);
  return v === null ? fallback : v;
}

export function getNum(name, fallback, min = -Infinity, max = Infinity) {
  const v = Number(params().get(name));
  if (params().get(name) === null || !Number.isFinite(v)) return fallback;
  return Math.min(max, Math.max(min, v));
}

export function getList(name, fallback) {
  const raw = params().get(name);
  if (raw === null) return fallback;
  const v = raw.split(",").map(Number);
  return v.length === fallback.length && v.every(Number.isFinite) ? v : fallback;
}

// Writes are gathered and flushed at most every 150 ms: Chromium warns (a
// console warning) when a page calls history.replaceState more than about
// 100 times in 10 seconds, which a dragged slider would.
let queued = {};
let timer = null;

function flush() {
  timer = null;
  const p = params();
  for (const [k, v] of Object.entries(queued)) {
    if (v === null || v === undefined) p.delete(k);
    else p.set(k, Array.isArray(v) ? v.join(",") : String(v));
  }
  queued = {};
  const q = p.toString();
  history.replaceState(history.state, "", `${location.pathname}${q ? "?" + q : ""}${location.hash}`);
}

/** Write some keys into the URL without adding a history entry (dragging
 *  a slider must not fill the back button). null removes a key. */
export function setState(values) {
  Object.assign(queued, values);
  if (!timer) timer = setTimeout(flush, 150);
}

/** Write what is queued now (before leaving the page, for instance). */
export function flushState() {
  if (timer) { clearTimeout(timer); flush(); }
}

/** The query parameters that follow the reader from page to page. */
export function carriedQuery() {
  const mode = getStr("mode", null);
  return mode ? `?mode=${encodeURIComponent(mode)}` : "";
}

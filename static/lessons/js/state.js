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

/** Write some keys into the URL without adding a history entry (dragging
 *  a slider must not fill the back button). null removes a key. */
export function setState(values) {
  const p = params();
  for (const [k, v] of Object.entries(values)) {
    if (v === null || v === undefined) p.delete(k);
    else p.set(k, Array.isArray(v) ? v.join(",") : String(v));
  }
  const q = p.toString();
  history.replaceState(history.state, "", `${location.pathname}${q ? "?" + q : ""}${location.hash}`);
}

/** The query parameters that follow the reader from page to page. */
export function carriedQuery() {
  const mode = getStr("mode", null);
  return mode ? `?mode=${encodeURIComponent(mode)}` : "";
}

// The scene state in a URL: the live view's fragment #s=<base64url of the
// state JSON>, and (with the same encodeState/decodeState) a lesson's
// ?scene=<base64url of the state JSON>. One codec, two places in a URL.
//
// The fragment carries the contract's state object itself, {"version": 1, ...},
// so a reload or a shared link shows the same view, and the version inside
// says how to read it if the format ever changes. A fragment never reaches
// the server in a request: the page sends the state over the WebSocket.

const PREFIX = "s=";

/** base64url (RFC 4648 section 5, no padding) of a string of ASCII. */
function toBase64Url(text) {
  return btoa(text).replace(/\+/g, "-").replace(/\//g, "_").replace(/=+$/, "");
}

function fromBase64Url(text) {
  const b64 = text.replace(/-/g, "+").replace(/_/g, "/");
  return atob(b64 + "=".repeat((4 - (b64.length % 4)) % 4));
}

/** A state object as URL-safe text. JSON.stringify writes each double with
 *  the fewest digits that read back exactly, so the state survives the round
 *  trip bit for bit. (The state's strings are ASCII names, as btoa needs.) */
export function encodeState(state) {
  return toBase64Url(JSON.stringify(state));
}

/** The object encodeState wrote; throws on text that is not one. */
export function decodeState(text) {
  return JSON.parse(fromBase64Url(text));
}

/** The fragment (with its "#") for a state object. */
export function stateToHash(state) {
  return "#" + PREFIX + encodeState(state);
}

/**
 * The state object in a fragment ("#s=..."), null when there is none;
 * throws an Error with a readable message when it is there but unreadable.
 * The server checks the state itself (unit quaternions, names, version).
 */
export function stateFromHash(hash) {
  const body = (hash || "").replace(/^#/, "");
  const part = body.split("&").find((p) => p.startsWith(PREFIX));
  if (!part) return null;
  let state;
  try {
    state = decodeState(part.slice(PREFIX.length));
  } catch {
    throw new Error("the link's scene state is not readable (is the link complete?)");
  }
  if (!state || typeof state !== "object" || Array.isArray(state)) {
    throw new Error("the link's scene state is not an object");
  }
  if (state.version !== 1) {
    throw new Error(`the link's scene state has version ${JSON.stringify(state.version)}; this page reads version 1`);
  }
  return state;
}

// The animator's keyframes ride along as "&k=<base64url of JSON>":
// {"frames": [[sky, cube1, cube2] RBTs...], "ms": 2000, "method": "catmull_rom", "play": true}.
// A fragment without it reads as before; a page that does not know it ignores it.
const KEYFRAMES = "k=";

/** The "&k=..." part for an animation (empty without keyframes). */
export function keyframesToHash(anim) {
  if (!anim || !anim.frames || !anim.frames.length) return "";
  return "&" + KEYFRAMES + toBase64Url(JSON.stringify(anim));
}

/** The animation in a fragment, null when there is none; throws a readable Error when unreadable. */
export function keyframesFromHash(hash) {
  const part = (hash || "").replace(/^#/, "").split("&").find((p) => p.startsWith(KEYFRAMES));
  if (!part) return null;
  let anim;
  try {
    anim = JSON.parse(fromBase64Url(part.slice(KEYFRAMES.length)));
  } catch {
    throw new Error("the link's keyframes are not readable (is the link complete?)");
  }
  if (!anim || !Array.isArray(anim.frames)) throw new Error("the link's keyframes are not a list of keyframes");
  return anim;
}

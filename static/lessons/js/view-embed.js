// The live view (mountView from /js/view/view.js) inside a lesson, with its
// scene state kept in the lesson's URL (?scene=<base64url JSON>), so a
// bookmarked lesson shows the same scene.
import { mountView } from "/js/view/view.js";
import { encodeState, decodeState } from "/js/view/urlstate.js";
import { getStr, setState } from "./state.js";

/** Mount the view in `element`; `onState(reply)` gets every state reply
 *  (reply.state, reply.frames: object, eye, a, modelview). */
export function embedView(element, { status, onState, label } = {}) {
  let state;
  const raw = getStr("scene", null);
  if (raw) {
    try { state = decodeState(raw); } catch { state = undefined; }
  }
  const say = (text, error = false) => {
    if (!status) return;
    status.textContent = text;
    status.classList.toggle("error", error);
  };
  return mountView(element, {
    state,
    label: label || "the Hello World 3D scene: drag to move the selected object; keys v, o, m, a",
    onState(reply) {
      setState({ scene: encodeState(reply.state) });
      say(reply.message || reply.mode || "");
      if (onState) onState(reply);
    },
    onError: (e) => say(e.msg || String(e), true),
    onStatus: (text) => say(text),
  });
}


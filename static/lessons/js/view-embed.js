// The live view (mountView from /js/view/view.js) inside a lesson, with its
// scene state kept in the lesson's URL (?scene=<base64url JSON>), so a
// bookmarked lesson shows the same scene.
import { mountView } from "/js/view/view.js";
import { mountPresent, presentOptions } from "/js/view/present.js";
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
  // Present this view to the class (/?follow=ROOM shows it): the controls go after the view.
  const present = { ...presentOptions(), follow: null };
  const view = mountView(element, {
    ...present,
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
  const controls = document.createElement("div");
  controls.className = "present";
  // Under the view's row (before its status line), not inside a grid beside it.
  if (status) status.before(controls);
  else (element.closest(".cols") || element).after(controls);
  mountPresent(view, controls, present, { say: (text, kind) => say(text, kind === "error") });
  return view;
}


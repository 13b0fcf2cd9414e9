// Lesson 2: the motion callback — A = mixed_frame(O, E), O <- A M A^-1 O,
// eye and ego motion — one drag number by number, and the live view's frames.
import { startLesson } from "./lesson.js";
import { get, post, results, latest } from "./api.js";
import { slider, select, reporter } from "./controls.js";
import { tex, texRbt, $ } from "./fmt.js";
import { embedView } from "./view-embed.js";

startLesson();
const VIEWPORT = { width: 640, height: 480 };
const FROM = [320, 240];

const mode = select("mode", () => update());
const dx = slider("dx", () => { update(); compareModes(); }, 0);
const dy = slider("dy", () => { update(); compareModes(); }, 0);

let scene = null; // the live view's state, or the default scene until it answers
let lastMotion = null;

/** The eye is always the sky camera here; object motion moves cube 1, the
 *  two eye motions move the sky camera itself. */
function frames(state, m) {
  return { eye: state.sky, target: m === "arcball_on_object" ? state.cube1 : state.sky };
}

const update = latest(async () => {
  if (!scene) scene = (await get("/scene/default")).state;
  const m = mode();
  const { eye, target } = frames(scene, m);
  // Mouse deltas are in GL window coordinates (y up); pixels in the page go down.
  const to = [FROM[0] + dx(), FROM[1] - dy()];
  const motion = await post("/motion", { viewport: VIEWPORT, eye, target, mode: m, arcball: false, button: "left", from: FROM, to });
  lastMotion = { m, motion };
  const ainv = (await results([["rbt.inverse", { a: motion.a }]]))[0];
  const am = (await results([["rbt.multiply", { a: motion.a, b: motion.m }]]))[0];
  const ama = (await results([["rbt.multiply", { a: am, b: ainv }]]))[0];
  const check = (await results([["rbt.multiply", { a: ama, b: target }]]))[0];
  tex($("#O"), `O = ${texRbt(target)}`, target);
  tex($("#E"), `E = ${texRbt(eye)}`, eye);
  tex($("#A"), `A = ${texRbt(motion.a)}`, motion.a);
  tex($("#M"), `M = ${texRbt(motion.m)}`, motion.m);
  tex($("#result"), `O' = ${texRbt(motion.result)}\\quad\\text{(/motion)}`, motion.result);
  tex($("#check"), `A\\,M\\,A^{-1}\\,O = ${texRbt(check)}\\quad\\text{(rbt.multiply, rbt.inverse)}`, check);
  $("#drag-status").textContent = "";
}, reporter("drag-status"));

// --- the slides' modes and the live view's, side by side ---------------------
// The slides' column applies the slides' code with rbt.* calls; the live
// view's column asks /motion, the live view's own callback.
const button = select("button", () => compareModes());
const I = { t: [0, 0, 0], r: [1, 0, 0, 0] };

const compareModes = latest(async () => {
  if (!scene) scene = (await get("/scene/default")).state;
  const O = scene.cube1;
  const E = scene.sky;
  const left = button() === "left";
  const [rx, ry] = await results([
    ["quat.make_rotation", { axis: "x", angle_deg: -dy() }], ["quat.make_rotation", { axis: "y", angle_deg: dx() }]]);
  const M = left ? { t: [0, 0, 0], r: (await results([["quat.multiply", { a: rx, b: ry }]]))[0] }
    : { t: [0.01 * dx(), 0.01 * dy(), 0], r: [1, 0, 0, 0] };
  const [minv, aObj, aWorld] = await results([
    ["rbt.inverse", { a: M }], ["rbt.mixed_frame", { o: O, e: E }], ["rbt.mixed_frame", { o: I, e: E }]]);
  const slides = await results({
    object: ["rbt.do_m_to_o_wrt_a", { m: M, o: O, a: aObj }],
    "orbit-object": ["rbt.do_m_to_o_wrt_a", { m: minv, o: E, a: aObj }],
    "orbit-world": ["rbt.do_m_to_o_wrt_a", { m: minv, o: E, a: aWorld }],
    ego: ["rbt.do_m_to_o_wrt_a", { m: minv, o: E, a: E }],
  });
  const to = [FROM[0] + dx(), FROM[1] - dy()];
  const motion = (mode, target) => ["motion", { viewport: VIEWPORT, eye: E, target, mode, arcball: false, button: button(), from: FROM, to }];
  const view = await results({
    object: motion("arcball_on_object", O), "orbit-world": motion("arcball_on_world", E), ego: motion("ego", E) });
  const who = { object: "O'", "orbit-object": "E'", "orbit-world": "E'", ego: "E'" };
  for (const [mode, frame] of Object.entries(slides)) {
    const row = $(`#modes-table tr[data-mode="${mode}"]`);
    tex($("td.slides-col", row), `${who[mode]} = ${texRbt(frame)}`, frame);
    if (view[mode]) tex($("td.view-col", row), `${who[mode]} = ${texRbt(view[mode])}`, view[mode]);
  }
  $("#modes-status").textContent = left
    ? "A rotation: the slides and the live view agree wherever both have the mode."
    : "A translation: ego motion differs (the slides invert it, the live view does not).";
}, reporter("modes-status"));

// --- the live view -------------------------------------------------------
let previous = null;
const showLive = latest(async () => {
  const reply = view.reply;
  if (!reply) return;
  const f = reply.frames;
  tex($("#live-O"), `O_{\\text{${f.object.name}}} = ${texRbt(f.object.rbt)}`, f.object.rbt);
  tex($("#live-E"), `E_{\\text{${f.eye.name}}} = ${texRbt(f.eye.rbt)}`, f.eye.rbt);
  if (f.a) tex($("#live-A"), `A = ${texRbt(f.a)}`, f.a);
  else $("#live-A").textContent = "No drag possible now (see the message).";
  const before = previous;
  // Only a reply that moved the object is a drag (stills and key presses repeat the frames).
  if (!previous || JSON.stringify(previous.object) !== JSON.stringify(f.object) || previous.object.name !== f.object.name) previous = f;
  const moved = before && JSON.stringify(before.object) !== JSON.stringify(f.object);
  if (moved && before.a && before.object.name === f.object.name && before.drag_mode === f.drag_mode) {
    // O' = A M A^-1 O  =>  M = A^-1 O' O^-1 A, with the A the drag used.
    const [ainv, oinv] = await results([["rbt.inverse", { a: before.a }], ["rbt.inverse", { a: before.object.rbt }]]);
    const x = (await results([["rbt.multiply", { a: ainv, b: f.object.rbt }]]))[0];
    const y = (await results([["rbt.multiply", { a: x, b: oinv }]]))[0];
    const mm = (await results([["rbt.multiply", { a: y, b: before.a }]]))[0];
    tex($("#live-M"), `M = A^{-1}O'O^{-1}A = ${texRbt(mm)}`, mm);
  }
}, reporter("view-status"));

const view = embedView($("#view"), {
  status: $("#view-status"),
  onState(reply) {
    scene = reply.state;
    showLive();
    update();
    compareModes();
  },
});

$("#apply-drag").addEventListener("click", () => {
  if (!lastMotion || !scene) return;
  const next = structuredClone(scene);
  if (lastMotion.m === "arcball_on_object") {
    next.cube1 = lastMotion.motion.result;
    next.object = "cube1";
  } else {
    next.sky = lastMotion.motion.result;
  }
  view.setState(next);
});

update();
compareModes();

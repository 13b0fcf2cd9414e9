// Lesson 11: the arcball — drag on the sphere, [0,v1][0,-v0], twice the arc,
// closed loops; the live view with the arcball on.
import { startLesson } from "./lesson.js";
import { post, results, latest } from "./api.js";
import { reporter } from "./controls.js";
import { tex, texQuat, texCol, num, $, $$ } from "./fmt.js";
import { svgEl } from "./plot.js";
import { getList, setState } from "./state.js";
import { embedView } from "./view-embed.js";
import { closeTo, readNumbers, verdict } from "./checked.js";

startLesson();
const SIZE = 400;
// The eye 4 units in front of the ball's centre, looking down -z: eye
// coordinates are world coordinates turned by nothing, so the cube's
// orientation can be composed with the arcball steps directly.
const EYE = { t: [0, 0, 4], r: [1, 0, 0, 0] };
const CENTER = [0, 0, 0];
const CUBE = [-1, 1].flatMap((x) => [-1, 1].flatMap((y) => [-1, 1].map((z) => [x * 0.5, y * 0.5, z * 0.5, 0])));
const EDGES = [[0, 1], [2, 3], [4, 5], [6, 7], [0, 2], [1, 3], [4, 6], [5, 7], [0, 4], [1, 5], [2, 6], [3, 7]];

let orientation = getList("q", [1, 0, 0, 0]);
let ball = { center_px: [SIZE / 2 - 0.5, SIZE / 2 - 0.5], radius_px: SIZE / 4 };
let last = null;    // the last pixel whose step was applied
let start = null;   // where this drag began, and the orientation then
let pending = null; // the newest pixel not yet applied
const svg = $("#ball");

function arcballArgs(from, to) {
  return { viewport: { width: SIZE, height: SIZE }, eye: EYE, center: CENTER, from, to };
}

/** Apply the step from `last` to the newest pixel (steps merge exactly, by the cancellation above). */
const step = latest(async () => {
  if (!pending || !last) return;
  const to = pending;
  const from = last;
  const [seg, whole] = await Promise.all([
    post("/arcball", arcballArgs(from, to)),
    post("/arcball", arcballArgs(start.px, to)),
  ]);
  last = to;
  ball = { center_px: seg.center_px, radius_px: seg.radius_px };
  const [q, check] = await results([
    ["quat.multiply", { a: seg.result, b: orientation }],
    ["quat.multiply", { a: [0, ...whole.v1], b: [0, ...whole.v0.map((c) => -c)] }],
  ]);
  orientation = q;
  await showDrag(start.px, to, whole, check);
  await drawCube();
}, reporter("ball-status"));

let dragArc = null; // [v0, v1] of the drag so far, drawn on the ball

async function showDrag(from, to, whole, check) {
  dragArc = [whole.v0, whole.v1];
  const aa = (await results([["quat.to_axis_angle", { q: whole.result }]]))[0];
  const [a, b] = [whole.v0, whole.v1];
  const cross = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const arc = (Math.atan2(Math.hypot(...cross), a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) * 180) / Math.PI;
  tex($("#vs"), `v_0 = ${texCol(whole.v0)},\\quad v_1 = ${texCol(whole.v1)}`, { from, to, v0: whole.v0, v1: whole.v1 });
  tex($("#arc-q"), `\\text{/arcball: } q = ${texQuat(whole.result)}`, whole.result);
  tex($("#product"), `[0, v_1][0, -v_0] = ${texQuat(check)}`, check);
  tex($("#angles"), `\\text{arc } \\varphi = ${num(arc, 2)}^\\circ,\\quad \\text{rotation } ${num(aa.angle_deg, 2)}^\\circ = ${aa.angle_deg > 1e-9 ? num(aa.angle_deg / arc, 3) : "2"}\\,\\varphi`,
    { arc_deg: arc, angle_deg: aa.angle_deg });
}

async function drawCube() {
  const verts = await results(CUBE.map((v) => ["quat.apply", { q: orientation, v }]));
  svg.replaceChildren();
  const [cx, cy] = ball.center_px;
  const r = ball.radius_px;
  svgEl("circle", { cx, cy, r, class: "sphere" }, svg);
  const P = (v) => [cx + v[0] * r, cy - v[1] * r]; // orthographic, y up
  for (const [a, b] of EDGES) {
    const [x1, y1] = P(verts[a]);
    const [x2, y2] = P(verts[b]);
    svgEl("line", { x1, y1, x2, y2, class: "edge" }, svg);
  }
  if (start && dragArc) {
    // The arc from v0 to v1 on the ball, seen from the eye: normalizing the
    // points of the chord puts them on the great circle (drawing only).
    const [v0, v1] = dragArc;
    const pts = Array.from({ length: 21 }, (_, k) => {
      const p = v0.map((c, i) => c + ((v1[i] - c) * k) / 20);
      const n = Math.hypot(...p) || 1;
      return P(p.map((c) => c / n));
    });
    svgEl("path", { d: pts.map(([x, y], k) => `${k ? "L" : "M"}${x.toFixed(1)},${y.toFixed(1)}`).join(""), class: "arc" }, svg);
    svgEl("circle", { cx: P(v0)[0], cy: P(v0)[1], r: 5, class: "dot" }, svg);
    svgEl("circle", { cx: P(v1)[0], cy: P(v1)[1], r: 4, class: "pt c1" }, svg);
  }
  svg.dataset.value = JSON.stringify(orientation);
  setState({ q: orientation.map((c) => +c.toFixed(6)) });
}

function toPx(ev) {
  const box = svg.getBoundingClientRect();
  return [((ev.clientX - box.left) * SIZE) / box.width, ((ev.clientY - box.top) * SIZE) / box.height];
}

svg.addEventListener("pointerdown", (ev) => {
  svg.setPointerCapture(ev.pointerId);
  const px = toPx(ev);
  start = { px, q: orientation };
  last = px;
  pending = null;
  dragArc = null;
});
svg.addEventListener("pointermove", (ev) => {
  if (!start || !svg.hasPointerCapture(ev.pointerId)) return;
  pending = toPx(ev);
  step();
});
svg.addEventListener("pointerup", (ev) => {
  svg.releasePointerCapture(ev.pointerId);
});

// Keyboard: the arrow keys drag a virtual pointer 15 px at a time from the centre.
let keyPx = null;
svg.addEventListener("keydown", (ev) => {
  const d = { ArrowLeft: [-15, 0], ArrowRight: [15, 0], ArrowUp: [0, -15], ArrowDown: [0, 15] }[ev.key];
  if (!d) return;
  ev.preventDefault();
  if (!keyPx) {
    keyPx = [...ball.center_px];
    start = { px: keyPx, q: orientation };
    last = keyPx;
  }
  keyPx = [keyPx[0] + d[0], keyPx[1] + d[1]];
  pending = keyPx;
  step();
});
svg.addEventListener("blur", () => { keyPx = null; });

const reset = latest(async () => {
  orientation = [1, 0, 0, 0];
  start = null;
  await drawCube();
}, reporter("ball-status"));
$("#reset").addEventListener("click", () => reset());

// A closed loop: 24 steps around a circle through the ball, back to the start.
const closedLoop = latest(async () => {
  const [cx, cy] = ball.center_px;
  const pts = Array.from({ length: 25 }, (_, k) => {
    const t = (2 * Math.PI * k) / 24;
    return [cx + 60 * Math.cos(t) - 30, cy + 60 * Math.sin(t)];
  });
  const before = orientation;
  const steps = await results(pts.slice(1).map((p, k) => ["arcball", arcballArgs(pts[k], p)]));
  let q = before;
  for (const s of steps) {
    q = (await results([["quat.multiply", { a: s, b: q }]]))[0];
    orientation = q;
    await drawCube();
  }
  // The same loop under the plain rule, M = Rx(-dy) Ry(dx) at 1° per pixel (y up).
  const rots = await results(pts.slice(1).flatMap((p, k) => [
    ["quat.make_rotation", { axis: "x", angle_deg: p[1] - pts[k][1] }],
    ["quat.make_rotation", { axis: "y", angle_deg: p[0] - pts[k][0] }],
  ]));
  const plainSteps = await results(pts.slice(1).map((_, k) => ["quat.multiply", { a: rots[2 * k], b: rots[2 * k + 1] }]));
  let plain = before;
  for (const s of plainSteps) plain = (await results([["quat.multiply", { a: s, b: plain }]]))[0];
  const inv = (await results([["quat.inverse", { q: before }]]))[0];
  const diffs = await results([["quat.multiply", { a: q, b: inv }], ["quat.multiply", { a: plain, b: inv }]]);
  const aas = await results(diffs.map((d) => ["quat.to_axis_angle", { q: d }]));
  const [deg, plainDeg] = aas.map((aa) => Math.min(aa.angle_deg, 360 - aa.angle_deg));
  tex($("#loop-result"), `\\text{arcball: after 24 steps } ${texQuat(q)},\\ \\text{off by } ${num(deg, 6)}^\\circ`
    + `\\qquad \\text{plain rule: } ${texQuat(plain)},\\ \\text{off by } ${num(plainDeg, 3)}^\\circ`,
    { before, after: q, diff_deg: deg, plain, plain_diff_deg: plainDeg });
}, reporter("loop-status"));
$("#run-loop").addEventListener("click", () => closedLoop());

// --- the exercise in stages: c_gl, v0 and v1 of the question the arcball exercise
// shows (its data-case), each checked against the server's POST /arcball for it;
// stage 4, q itself, is that exercise, graded by the arcball suite.
const stages = $("#arcball-stages");
const STAGES = ["c_gl", "v0", "v1", "q"];
let reference = null; // {c_gl, v0, v1, slips: {stage: [[value, message]]}} of the question shown

function showStage(name) {
  const at = STAGES.indexOf(name);
  for (const el of $$(".stage", stages)) el.hidden = STAGES.indexOf(el.dataset.stage) > at;
  stages.dataset.stage = name;
}

async function loadStages(input) {
  stages.dataset.ready = "0";
  const { width: w, height: h } = input.viewport;
  const flip = ([x, y]) => [x, h - 1 - y];
  // The slip of a mouse y read as GL's: the server's answer for the pixels flipped.
  const [ball, unflipped] = await post("/batch", { ops: [
    { op: "arcball", args: input },
    { op: "arcball", args: { ...input, from: flip(input.from), to: flip(input.to) } },
  ] }).then((r) => r.results);
  const c = ball.center_px;
  reference = c && {
    c_gl: flip(c), v0: ball.v0, v1: ball.v1,
    slips: {
      c_gl: [[c, "that is the pixel counted from the top; GL's y grows upwards: y_gl = h − 1 − y"],
        [[c[0] + 0.5, h - 1 - c[1] + 0.5], "half a pixel off: the window's centre is ((w − 1)/2, (h − 1)/2), not (w/2, h/2)"]],
      v0: [[unflipped.v0, "the mouse pixel's y is not flipped: y_gl = h − 1 − y"]],
      v1: [[unflipped.v1, "the mouse pixel's y is not flipped: y_gl = h − 1 − y"]],
    },
  };
  $(".case-input", stages).innerHTML = [["viewport", `${w} × ${h}`], ["eye", `t = ${list3(input.eye.t)}, r = ${list3(input.eye.r)}`],
    ["center", list3(input.center)], ["from", list3(input.from)], ["to", list3(input.to)]]
    .map(([k, v]) => `<dt>${k}</dt><dd><code>${v}</code></dd>`).join("");
  for (const el of $$(".stage", stages)) {
    const f = $(".feedback", el);
    if (f) { f.textContent = ""; f.className = "feedback"; }
    const i = $("input", el);
    if (i) i.value = "";
    delete el.dataset.passed;
  }
  showStage("c_gl");
  if (!reference) $(".feedback", stages).textContent = "The centre is behind the eye: the rotation is the identity.";
  stages.dataset.reference = JSON.stringify(reference);
  stages.dataset.ready = "1";
}

const list3 = (v) => `[${v.map((x) => +x.toPrecision(6)).join(", ")}]`;
const next = (name) => STAGES[STAGES.indexOf(name) + 1];

for (const el of $$(".stage[data-stage]", stages)) {
  const name = el.dataset.stage;
  const form = $("form", el);
  if (!form) continue;
  const feedback = $(".feedback", el);
  const n = name === "c_gl" ? 2 : 3;
  form.addEventListener("submit", (ev) => {
    ev.preventDefault();
    if (!reference) return;
    const { nums, problem } = readNumbers($("input", el), n, name);
    if (problem) return verdict(el, feedback, false, problem);
    const want = reference[name];
    if (closeTo(nums, want)) {
      verdict(el, feedback, true, name === "v1" ? "On to stage 4, in the next step." : "On to the next stage.");
      return showStage(next(name));
    }
    const slip = reference.slips[name].find(([v]) => closeTo(nums, v));
    const len = Math.hypot(...nums);
    const unnormalized = n === 3 && Math.abs(len - 1) > 1e-3 && len > 0 && closeTo(nums.map((x) => x / len), want);
    verdict(el, feedback, false, slip ? slip[1] : unnormalized ? `its length is ${num(len, 4)}: normalize it`
      : name === "c_gl" ? "check rules 1 to 4: c_e = r⁻¹(c − t), then the projection, then clip to GL pixels"
        : "check rules 5 and 6: d = p_gl − c_gl, then the ball's z = √(ρ² − |d|²) inside it, 0 outside, then normalize");
  });
  $(".show-me", el).addEventListener("click", () => {
    if (!reference) return;
    feedback.className = "feedback";
    feedback.textContent = `The server's ${name}: ${list3(reference[name])}. Go on with it to the next stage.`;
    el.dataset.passed = "0";
    showStage(next(name));
  });
}

// Each new question of the arcball exercise (its data-case) gives the stages theirs.
const qExercise = $('.exercise[data-suite="arcball"]');
const restage = () => {
  const c = qExercise.dataset.case;
  if (c && c !== stages.dataset.case) {
    stages.dataset.case = c;
    loadStages(JSON.parse(c).input).catch((e) => { $(".feedback", stages).textContent = e.message; });
  }
};
new MutationObserver(restage).observe(qExercise, { attributes: true, attributeFilter: ["data-case"] });
restage();

latest(drawCube, reporter("ball-status"))();
embedView($("#view"), { status: $("#view-status") });

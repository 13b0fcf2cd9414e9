// Lesson 13: keyframe animation. The paths of linear and Catmull-Rom playback
// and the angular speeds come from the server's POST /keyframes/sample (the
// animator's own endpoint); the rotations' control points d and e from its
// quaternion operations; a prepared animation opens in the live view (its
// keyframes in the link). Two exercises: a control point d (checked against
// the server's operations) and your own Catmull-Rom (the keyframes suite).
import { startLesson } from "./lesson.js";
import { get, post, latest, results } from "./api.js";
import { slider, reporter } from "./controls.js";
import { $, tex, texRow, texNum, num } from "./fmt.js";
import { svgEl, samples, linePlot, rotationAngleDeg } from "./plot.js";
import { picture } from "./picture.js";
import { getNum, setState } from "./state.js";
import { closeTo, readNumbers, verdict } from "./checked.js";
import { keyframesToHash, stateToHash } from "/js/view/urlstate.js";

startLesson();
const $id = (id) => document.getElementById(id);
const I = [1, 0, 0, 0];
const TIMES = samples(1, 3, 60);

// --- positions: linear against Catmull-Rom, and de Casteljau's construction

const redraw = () => update();
const k2x = slider("k2x", redraw, 1);
const k2z = slider("k2z", redraw, 1);
const t = slider("t", redraw);
const ct = slider("ct", redraw);

function positions() {
  return [[-3, 0, 1.5], [-1.8, 0, -0.4], [k2x(), 0, k2z()], [1.8, 0, 0.4], [3, 0, 2]];
}

async function path(method, times) {
  const keyframes = positions().map((p) => [{ t: p, r: I }]);
  const reply = await post("/keyframes/sample", { keyframes, method, t: times });
  return reply.result.map((row) => row[0].t);
}

let curve = null; // the server's Catmull-Rom at TIMES, kept for the animation

const update = latest(async () => {
  const times = [...TIMES, t(), ct()];
  const [cr, lin] = await Promise.all([path("catmull_rom", times), path("linear", times)]);
  const now = { catmull_rom: cr[TIMES.length], linear: lin[TIMES.length] };
  tex($id("at-t"), `\\begin{aligned}\\text{Catmull-Rom}(${num(t(), 2)}) &= ${texRow(now.catmull_rom)}\\\\ \\text{linear}(${num(t(), 2)}) &= ${texRow(now.linear)}\\end{aligned}`, now);
  // The velocity just before and after k_2 (t = 2): equal for Catmull-Rom, not for linear.
  const h = 1e-5;
  const [crS, linS] = await Promise.all([path("catmull_rom", [2 - h, 2, 2 + h]), path("linear", [2 - h, 2, 2 + h])]);
  const v = (p, a, b) => p[b].map((c, i) => (c - p[a][i]) / h);
  const jump = (p) => Math.hypot(...v(p, 1, 2).map((c, i) => c - v(p, 0, 1)[i]));
  tex($id("speeds"), `\\begin{aligned}|v(2^+) - v(2^-)|_{\\text{Catmull-Rom}} &= ${num(jump(crS), 3)}\\\\ |v(2^+) - v(2^-)|_{\\text{linear}} &= ${num(jump(linS), 3)}\\end{aligned}`,
    { catmull_rom: jump(crS), linear: jump(linS) });
  curve = cr.slice(0, TIMES.length);
  draw(curve, lin.slice(0, TIMES.length), [cr[TIMES.length], lin[TIMES.length]]);
  construction(ct(), cr[TIMES.length + 1]);
  $id("paths-status").textContent = "";
}, reporter("paths-status"));

// Top view: 45 px per unit, the origin at the centre, z down the page.
const S = 45, CX = 200, CY = 120;
const P = (p) => [CX + S * p[0], CY + S * p[2]];
const d3 = (pts) => pts.map((p, i) => `${i ? "L" : "M"}${P(p).map((c) => c.toFixed(1)).join(",")}`).join("");

function grid(svg) {
  svg.replaceChildren();
  for (let g = -5; g <= 5; g++) {
    svgEl("line", { x1: CX + S * g, x2: CX + S * g, y1: 0, y2: 240, class: "grid" }, svg);
    svgEl("line", { y1: CY + S * g, y2: CY + S * g, x1: 0, x2: 400, class: "grid" }, svg);
  }
}

function draw(cr, lin, at) {
  const svg = $id("paths");
  grid(svg);
  svgEl("path", { d: d3(lin), class: "series c1" }, svg);
  svgEl("path", { d: d3(cr), class: "series c0" }, svg);
  for (const p of positions()) svgEl("circle", { cx: P(p)[0], cy: P(p)[1], r: 5, class: "dot" }, svg);
  at.forEach((p, k) => svgEl("circle", { cx: P(p)[0], cy: P(p)[1], r: 4, class: `series ${k ? "c1" : "c0"}` }, svg));
  svg.dataset.value = JSON.stringify({ catmull_rom: cr, linear: lin });
}

const lerp3 = (a, b, s) => a.map((x, i) => (1 - s) * x + s * b[i]);

/** The segment i of time t, its control points c_i, d_i, e_i, c_{i+1} (the lesson's
 *  sums, as a student writes them) and de Casteljau's three levels at alpha. */
function casteljau(time) {
  const c = positions();
  const i = Math.min(2, Math.floor(time));
  const alpha = time - i;
  const d = c[i].map((x, k) => x + (c[i + 1][k] - c[i - 1][k]) / 6);
  const e = c[i + 1].map((x, k) => x - (c[i + 2][k] - c[i][k]) / 6);
  const levels = [[c[i], d, e, c[i + 1]]];
  while (levels[levels.length - 1].length > 1) {
    const prev = levels[levels.length - 1];
    levels.push(prev.slice(1).map((p, k) => lerp3(prev[k], p, alpha)));
  }
  return { i, alpha, d, e, levels };
}

/** Draw the construction at `time`, zoomed on its segment's control polygon; `server`
 *  is the server's Catmull-Rom point there. */
function construction(time, server) {
  const svg = $id("construction");
  svg.replaceChildren();
  const { i, alpha, d, e, levels } = casteljau(time);
  const xs = levels[0].map((p) => p[0]), zs = levels[0].map((p) => p[2]);
  const [x0, x1, z0, z1] = [Math.min(...xs), Math.max(...xs), Math.min(...zs), Math.max(...zs)];
  const k = Math.min(340 / Math.max(x1 - x0, 1e-6), 190 / Math.max(z1 - z0, 1e-6), 160);
  const Z = (p) => [200 + k * (p[0] - (x0 + x1) / 2), 120 + k * (p[2] - (z0 + z1) / 2)];
  const line = (pts, cls) => svgEl("path", {
    d: pts.map((p, n) => `${n ? "L" : "M"}${Z(p).map((c) => c.toFixed(1)).join(",")}`).join(""), class: cls }, svg);
  if (curve) line(curve, "series c0");
  const cls = ["series dashed c3", "series c1", "series c2 thick"];
  levels.slice(0, 3).forEach((pts, n) => {
    line(pts, cls[n]);
    for (const p of pts) svgEl("circle", { cx: Z(p)[0], cy: Z(p)[1], r: n ? 4 : 5, class: n ? `pt ${n === 1 ? "c1" : "c2"}` : "dot" }, svg);
  });
  const [pt] = levels[3];
  svgEl("circle", { cx: Z(pt)[0], cy: Z(pt)[1], r: 7, class: "dot" }, svg);
  const labels = [[levels[0][0], `c${i}`], [d, `d${i}`], [e, `e${i}`], [levels[0][3], `c${i + 1}`]];
  for (const [p, label] of labels) svgEl("text", { x: Z(p)[0] + 8, y: Z(p)[1] - 8, class: "label" }, svg).textContent = label;
  tex($id("controls"), `\\begin{aligned}i &= ${i},\\ \\alpha = ${num(alpha, 2)}\\\\ d_{${i}} &= ${texRow(d, 2)}\\\\ e_{${i}} &= ${texRow(e, 2)}\\end{aligned}`, { i, alpha, d, e });
  tex($id("casteljau-check"), `\\begin{aligned}\\text{de Casteljau} &= ${texRow(pt)}\\\\ \\text{server's Catmull-Rom}(${num(time, 2)}) &= ${texRow(server)}\\end{aligned}`,
    { casteljau: pt, server, levels });
  svg.dataset.value = JSON.stringify({ t: time, levels });
}

// Animate: t sweeps the segment's samples the server already gave (no request a frame).
const animateButton = $id("animate");
let animation = null;
function stopAnimation() {
  clearInterval(animation);
  animation = null;
  animateButton.setAttribute("aria-pressed", "false");
  animateButton.textContent = "Animate";
  $id("construction").dataset.animating = "false";
}
animateButton.addEventListener("click", () => {
  if (animation) return stopAnimation();
  let k = 0;
  animateButton.setAttribute("aria-pressed", "true");
  animateButton.textContent = "Stop";
  $id("construction").dataset.animating = "true";
  animation = setInterval(() => {
    if (!curve || k >= TIMES.length) return stopAnimation();
    const slider = $id("ct");
    slider.value = String(TIMES[k]);
    $(`output[for="ct"]`).textContent = num(TIMES[k], 2);
    construction(TIMES[k], curve[k]);
    k += 1;
  }, 80);
});

// --- rotations: the control points d_1 and e_1, and the angular speed

const q2deg = slider("q2deg", () => rotations(), 0);
const ROT_KEYS = () => [[[0, 1, 0], 0], [[0, 1, 0], 40], [[1, 0, 0], q2deg()], [[0, 0, 1], 90], [[0, 0, 1], 150]];

/** The server's d and e of a segment (q_{i-1}, q_i, q_{i+1}, q_{i+2}), each step shown:
 *  d = cn(q_{i+1} q_{i-1}^-1)^(1/6) q_i, e = (cn(q_{i+2} q_i^-1)^(1/6))^-1 q_{i+1}. */
async function controlPoints(q0, q1, q2, q3) {
  const [inv0, inv1] = await results([["quat.inverse", { q: q0 }], ["quat.inverse", { q: q1 }]]);
  const [tr02, tr13] = await results([["quat.multiply", { a: q2, b: inv0 }], ["quat.multiply", { a: q3, b: inv1 }]]);
  const [cn02, cn13] = await results([["quat.cn", { q: tr02 }], ["quat.cn", { q: tr13 }]]);
  const [p02, p13] = await results([["quat.pow", { q: cn02, alpha: 1 / 6 }], ["quat.pow", { q: cn13, alpha: 1 / 6 }]]);
  const [d, back] = await results([["quat.multiply", { a: p02, b: q1 }], ["quat.inverse", { q: p13 }]]);
  const [e] = await results([["quat.multiply", { a: back, b: q2 }]]);
  return { inv0, tr02, cn02, p02, d, e };
}

const rotView = picture("rot-view", "rot-status");
const rotations = latest(async () => {
  const qs = await results(ROT_KEYS().map(([axis, angle_deg]) => ["quat.from_axis_angle", { axis, angle_deg }]));
  const { d, e, cn02, p02 } = await controlPoints(...qs.slice(0, 4));
  // d_1 q_1^-1 is the sixth p02 itself: its angle is a sixth of the transition's.
  const [sixth, whole] = await results([["quat.to_axis_angle", { q: p02 }], ["quat.to_axis_angle", { q: cn02 }]]);
  tex($id("rot-d"), `d_1 = ${texRow(d)}`, d);
  tex($id("rot-e"), `e_1 = ${texRow(e)}`, e);
  tex($id("rot-sixth"), `\\angle(q_1, d_1) = ${texNum(sixth.angle_deg, 2)}^\\circ = \\tfrac16\\,\\angle\\operatorname{cn}(q_2 q_0^{-1}) = \\tfrac16 \\cdot ${texNum(whole.angle_deg, 2)}^\\circ`,
    { d_angle_deg: sixth.angle_deg, transition_deg: whole.angle_deg });
  rotView([["q1 (keyframe)", qs[1], "keyframe"], ["d1", d, "solid"], ["e1", e, "solid"], ["q2 (keyframe)", qs[2], "keyframe"]]
    .map(([label, r, style]) => ({ label, cubes: [{ r, style }] })));
  rot = { qs, d, e };
  await Promise.all([speeds(qs), rotCasteljau()]);
  $id("rot-status").textContent = "";
  $id("rot-status").classList.remove("error");
}, reporter("rot-status"));

// De Casteljau with slerp on the segment from q_1 to q_2, every slerp the server's,
// beside the server's own Catmull-Rom at t = 1 + alpha.
let rot = null; // {qs, d, e} of the keyframes shown
const ra = slider("ra", () => rotCasteljau(), 2);
const rotCasteljauView = picture("rot-casteljau-view", "rot-casteljau-status");

const rotCasteljau = latest(async () => {
  if (!rot) return;
  const { qs, d, e } = rot;
  const alpha = ra();
  const levels = [[qs[1], d, e, qs[2]]];
  while (levels[levels.length - 1].length > 1) {
    const prev = levels[levels.length - 1];
    levels.push(await results(prev.slice(1).map((q, k) => ["quat.slerp", { q0: prev[k], q1: q, alpha }])));
  }
  const [server] = (await post("/keyframes/sample", { keyframes: qs.map((r) => [{ t: [0, 0, 0], r }]),
    method: "catmull_rom", t: [1 + alpha] })).result[0];
  const [result] = levels[3];
  tex($id("rot-casteljau-value"), `\\begin{aligned}\\text{de Casteljau with slerp} &= ${texRow(result)}\\\\ \\text{server's Catmull-Rom}(${num(1 + alpha, 2)}) &= ${texRow(server.r)}\\end{aligned}`,
    { alpha, levels, result, server: server.r });
  rotCasteljauView([{ label: `t = ${num(1 + alpha, 2)}`, cubes: [
    { t: [-3, 0, 0], r: qs[1], style: "keyframe" }, { t: [-1.5, 0, 0], r: d, style: "ghost" }, { t: [0, 0, 0], r: result },
    { t: [1.5, 0, 0], r: e, style: "ghost" }, { t: [3, 0, 0], r: qs[2], style: "keyframe" }] }]);
}, reporter("rot-casteljau-status"));

const SPEED_TIMES = samples(1, 3, 80);

async function speeds(qs) {
  const keyframes = qs.map((r) => [{ t: [0, 0, 0], r }]);
  const [cr, lin] = await Promise.all(["catmull_rom", "linear"].map(async (method) =>
    (await post("/keyframes/sample", { keyframes, method, t: SPEED_TIMES })).result.map((row) => row[0].r)));
  const dt = SPEED_TIMES[1] - SPEED_TIMES[0];
  const speed = (p) => p.slice(1).map((q, k) => [SPEED_TIMES[k] + dt / 2, rotationAngleDeg(p[k], q) / dt]);
  const [crS, linS] = [speed(cr), speed(lin)];
  const top = Math.max(...crS.map((s) => s[1]), ...linS.map((s) => s[1]));
  linePlot($id("speed-plot"), {
    x: [1, 3], y: [0, Math.ceil(top / 20) * 20 || 20], xlabel: "t", ylabel: "degrees per unit t", legend: true,
    series: [{ points: crS, cls: "c0", label: "Catmull-Rom" }, { points: linS, cls: "c1", label: "linear" }],
    marker: 2,
  });
  // Either side of t = 2: the last step before it and the first after it.
  const mid = (SPEED_TIMES.length - 1) / 2; // the step that starts at t = 2
  const at = (s) => [s[mid - 1][1], s[mid][1]];
  const [c, l] = [at(crS), at(linS)];
  tex($id("speed-jump"), `\\text{at } t = 2:\\quad \\text{linear } ${texNum(l[0], 1)} \\to ${texNum(l[1], 1)},\\qquad \\text{Catmull-Rom } ${texNum(c[0], 1)} \\to ${texNum(c[1], 1)}\\ \\text{(degrees per unit } t)`,
    { linear: l, catmull_rom: c });
  $id("speed-plot").dataset.value = JSON.stringify({ t: SPEED_TIMES, catmull_rom: crS, linear: linS });
}

// --- the live view: matrix lerp's shrink, and the prepared animation

const HALF = Math.SQRT1_2;
const squash = latest(async () => {
  const [quarter, half] = await results([
    ["interpolate", { r0: I, r1: [HALF, 0, HALF, 0], alpha: 0.5, method: "matrix_lerp" }],
    ["interpolate", { r0: I, r1: [0, 0, 1, 0], alpha: 0.5, method: "matrix_lerp" }],
  ]);
  tex($id("squash"), `\\tfrac12 (M_{0^\\circ} + M_{90^\\circ}):\\ \\det = ${texNum(quarter.det, 3)},\\qquad \\tfrac12 (M_{0^\\circ} + M_{180^\\circ}):\\ \\det = ${texNum(half.det, 3)}`,
    { quarter: quarter.det, half: half.det, quarter_matrix: quarter.matrix });
}, reporter("squash-status"));

// The prepared animation: cube 1 goes round, cube 2 turns 90 degrees about y per keyframe.
function prepared() {
  const sky = { t: [0, 0.25, 4], r: I };
  const round = [[-1.5, 0, 0], [-1, 0.8, -1], [0, 0, -1.5], [0.8, -0.5, 0], [-1, 0, 0.5]];
  const frames = round.map((p, i) => {
    const h = (Math.PI / 4) * i; // half-angle of a 90 i degree turn
    return [sky, { t: p, r: I }, { t: [1.2, 0, 0], r: [Math.cos(h), 0, Math.sin(h), 0] }];
  });
  const state = { version: 1, sky, cube1: frames[1][1], cube2: frames[1][2], eye: "sky", object: "cube1",
    sky_frame: "world-sky", arcball: false };
  return "/" + stateToHash(state) + keyframesToHash({ frames, ms: 1500, method: "catmull_rom", play: true });
}
$id("open-live").href = prepared();

// --- exercises on a keyframes case: d_1 of its first object, and the whole playback

/** A question of the keyframes suite, its seed in the URL under `key`. */
function question(host, key, start, show) {
  let seed = getNum(key, start, 0, 2 ** 53);
  const load = async () => {
    host.dataset.ready = "0";
    const feedback = $(".feedback", host);
    feedback.textContent = "";
    feedback.className = "feedback";
    delete host.dataset.passed;
    const data = await get(`/grade/keyframes/cases?seed=${seed}&n=1`);
    host.dataset.seed = String(seed);
    $(".seed", host).textContent = String(seed);
    await show(data.cases[0], seed);
    host.dataset.ready = "1";
  };
  const reload = () => load().catch((e) => { $(".feedback", host).textContent = `Could not load a question: ${e.message}`; });
  $(".new-question", host).addEventListener("click", () => {
    seed = Math.floor(Math.random() * 2 ** 31);
    setState({ [key]: seed });
    reload();
  });
  reload();
}

const dHost = $id("d-exercise");
let dRef = null;
question(dHost, "ex-d", 13, async (c) => {
  const [q0, q1, q2, q3] = c.input.keyframes.slice(0, 4).map((k) => k[0].r);
  $(".case-input", dHost).innerHTML = "";
  for (const [name, q] of [["q₀", q0], ["q₁", q1], ["q₂", q2]]) {
    $(".case-input", dHost).insertAdjacentHTML("beforeend", `<dt>${name}</dt><dd><code>[${q.map((x) => +x.toPrecision(6)).join(", ")}]</code></dd>`);
  }
  const steps = await controlPoints(q0, q1, q2, q3);
  // The slips the tutor names: no cn (the long way), and the sixth on the wrong side of q_1.
  const [noCn] = await results([["quat.pow", { q: steps.tr02, alpha: 1 / 6 }]]);
  const [longWay, rightSide] = await results([["quat.multiply", { a: noCn, b: q1 }], ["quat.multiply", { a: q1, b: steps.p02 }]]);
  dRef = { ...steps, q0, q1, q2, slips: [[longWay, "this is the long way: apply cn to q₂ q₀⁻¹ before the power"],
    [rightSide, "the sixth is on the wrong side: d₁ = (cn(q₂ q₀⁻¹))^(1/6) q₁, the power first (on the left)"],
    [steps.d.map((x) => -x), "that is −d₁: the same rotation, but not the sign the formula gives"]] };
  dHost.dataset.expected = JSON.stringify(steps.d);
  $("input", dHost).value = "";
  const solution = $(".solution", dHost);
  solution.hidden = true;
  solution.replaceChildren();
});

$("form", dHost).addEventListener("submit", (ev) => {
  ev.preventDefault();
  const feedback = $(".feedback", dHost);
  if (!dRef) return;
  const { nums, problem } = readNumbers($("input", dHost), 4, "d₁ = [w, x, y, z]");
  if (problem) return verdict(dHost, feedback, false, problem);
  if (closeTo(nums, dRef.d)) return verdict(dHost, feedback, true);
  const slip = dRef.slips.find(([q]) => closeTo(nums, q));
  verdict(dHost, feedback, false, slip ? slip[1] : "that is not d₁; the order is q₀⁻¹, q₂ q₀⁻¹, cn, the power 1/6, then times q₁");
});

$(".show-me", dHost).addEventListener("click", () => {
  if (!dRef) return;
  const solution = $(".solution", dHost);
  solution.replaceChildren();
  const h = document.createElement("h4");
  h.textContent = "Worked solution";
  solution.append(h);
  for (const [label, v] of [["q_0^{-1}", dRef.inv0], ["q_2 q_0^{-1}", dRef.tr02], ["\\operatorname{cn}(q_2 q_0^{-1})", dRef.cn02],
    ["\\left(\\operatorname{cn}(q_2 q_0^{-1})\\right)^{1/6}", dRef.p02], ["d_1 = \\left(\\operatorname{cn}(q_2 q_0^{-1})\\right)^{1/6} q_1", dRef.d]]) {
    const row = document.createElement("div");
    row.className = "value";
    tex(row, `${label} = ${texRow(v, 4)}`, v);
    solution.append(row);
  }
  solution.hidden = false;
  dHost.dataset.solution = "1";
});

const crHost = $id("cr-exercise");
let crCase = null;
question(crHost, "ex-cr", 2, async (c, seed) => {
  crCase = { ...c, seed };
  $(".case-json code", crHost).textContent = JSON.stringify(c.input);
  $("textarea", crHost).value = "";
});

$("form", crHost).addEventListener("submit", async (ev) => {
  ev.preventDefault();
  const feedback = $(".feedback", crHost);
  if (!crCase) return;
  let output;
  try {
    output = JSON.parse($("textarea", crHost).value);
  } catch {
    return verdict(crHost, feedback, false, "that is not JSON: print json.dumps(keyframes(**case)) and paste what it prints");
  }
  try {
    const res = await post("/grade/keyframes", { seed: crCase.seed, n: 1, compare: "exact", atol: 1e-3, rtol: 0,
      answers: [{ id: crCase.id, output }] });
    const r = res.cases[0];
    verdict(crHost, feedback, r.passed, r.passed ? "" : r.message || "that is not the playback");
  } catch (e) {
    verdict(crHost, feedback, false, `could not grade: ${e.message}`);
  }
});

update();
rotations();
squash();

// Lesson 10: interpolating RBTs (lerp t, slerp r); left- but not right-invariant.
import { startLesson } from "./lesson.js";
import { results, latest } from "./api.js";
import { slider, reporter } from "./controls.js";
import { tex, texRbt, num, $ } from "./fmt.js";
import { svgEl, samples } from "./plot.js";
import { picture } from "./picture.js";

startLesson();
const ALPHAS = samples(0, 1, 20);
const A0 = { t: [-2, 0, 0], r: [1, 0, 0, 0] };

const redraw = () => update();
const tx = slider("tx", redraw, 1);
const tz = slider("tz", redraw, 1);
const turn = slider("turn", redraw, 0);
const alpha = slider("alpha", redraw);
const left = slider("left", redraw, 0);
const lz = slider("lz", redraw, 1);
const rho = slider("rho", redraw, 1);
const sigma = slider("sigma", redraw, 0);
const view = picture("rbt-view", "rbt-status");

const update = latest(async () => {
  const [r1, rl, rs] = await results([
    ["quat.make_rotation", { axis: "y", angle_deg: turn() }],
    ["quat.make_rotation", { axis: "y", angle_deg: left() }],
    ["quat.make_rotation", { axis: "x", angle_deg: sigma() }],
  ]);
  const A1 = { t: [tx(), 0, tz()], r: r1 };
  const L = { t: [0, 0, lz()], r: rl };
  const R = { t: [rho(), 0, 0], r: rs };
  const f = await results({
    LA0: ["rbt.multiply", { a: L, b: A0 }], LA1: ["rbt.multiply", { a: L, b: A1 }],
    A0R: ["rbt.multiply", { a: A0, b: R }], A1R: ["rbt.multiply", { a: A1, b: R }],
    Linv: ["rbt.inverse", { a: L }], Rinv: ["rbt.inverse", { a: R }],
  });
  const as = [...ALPHAS, alpha()];
  const interp = await results(as.flatMap((a) => [
    ["rbt.interpolate", { a0: A0, a1: A1, alpha: a }],
    ["rbt.interpolate", { a0: f.LA0, a1: f.LA1, alpha: a }],
    ["rbt.interpolate", { a0: f.A0R, a1: f.A1R, alpha: a }],
  ]));
  const base = interp.filter((_, i) => i % 3 === 0);
  const back = await results(as.flatMap((_, k) => [
    ["rbt.multiply", { a: f.Linv, b: interp[3 * k + 1] }],
    ["rbt.multiply", { a: interp[3 * k + 2], b: f.Rinv }],
  ]));
  const leftBack = back.filter((_, i) => i % 2 === 0);
  const rightBack = back.filter((_, i) => i % 2 === 1);
  const now = base[base.length - 1];
  const [xEnd, zEnd] = await results([
    ["rbt.apply", { a: now, v: [0.6, 0, 0, 1] }],
    ["rbt.apply", { a: now, v: [0, 0, 0.6, 1] }],
  ]);
  tex($("#a-alpha"), `A_{${num(alpha(), 2)}} = ${texRbt(now)}`, now);
  drawTopView(base, leftBack, rightBack, now, xEnd, zEnd);
  const gap = (path) => Math.max(...path.map((p, k) => Math.hypot(...p.t.map((c, i) => c - base[k].t[i]))));
  const gl = gap(leftBack), gr = gap(rightBack);
  tex($("#gaps"), `\\max_\\alpha |\\text{origin} - \\text{origin}_L| = ${num(gl, 4)},\\qquad \\max_\\alpha |\\text{origin} - \\text{origin}_R| = ${num(gr, 4)}`,
    { left: gl, right: gr });
  $("#top-view").dataset.value = JSON.stringify({ base: base.map((a) => a.t), left: leftBack.map((a) => a.t), right: rightBack.map((a) => a.t) });
  $("#rbt-status").textContent = "";
  // base holds α = 0, 0.05, ... 1 (and the slider's α last): in-betweens at 0.2, 0.4, 0.6, 0.8.
  const turned = (await results([["quat.to_axis_angle", { q: now.r }]]))[0];
  view([{ label: `A at α = ${num(alpha(), 2)}`, cubes: [
    { ...A0, style: "keyframe" }, { ...A1, style: "keyframe" },
    ...[4, 8, 12, 16].map((i) => ({ ...base[i], style: "ghost" })), { t: now.t, r: now.r }],
  axis: turned.axis, angle_deg: turned.angle_deg }]);
}, reporter("rbt-status"));

function drawTopView(base, leftBack, rightBack, now, xEnd, zEnd) {
  const svg = $("#top-view");
  svg.replaceChildren();
  const S = 45, cx = 200, cy = 150; // 45 px per unit, world origin at the centre
  const P = (t) => [cx + S * t[0], cy + S * t[2]];
  for (let g = -4; g <= 4; g++) {
    svgEl("line", { x1: cx + S * g, x2: cx + S * g, y1: 0, y2: 300, class: "grid" }, svg);
    svgEl("line", { y1: cy + S * g, y2: cy + S * g, x1: 0, x2: 400, class: "grid" }, svg);
  }
  const path = (list, cls) => svgEl("path", {
    d: list.slice(0, -1).map((a, i) => `${i ? "L" : "M"}${P(a.t).map((v) => v.toFixed(1)).join(",")}`).join(""),
    class: `series ${cls}`,
  }, svg);
  path(rightBack, "c1");
  path(base, "c0");
  path(leftBack, "c2 dashed");
  const [ox, oy] = P(now.t);
  svgEl("line", { x1: ox, y1: oy, x2: P(xEnd)[0], y2: P(xEnd)[1], class: "axis-x" }, svg);
  svgEl("line", { x1: ox, y1: oy, x2: P(zEnd)[0], y2: P(zEnd)[1], class: "axis-z" }, svg);
  svgEl("circle", { cx: ox, cy: oy, r: 4, class: "dot" }, svg);
}


// --- drift: a non-unit r, with the true inverse and with the conjugate ----------------------
const C = [2, 0, 1];
const drift = slider("drift", () => showDrift());

const showDrift = latest(async () => {
  const u = (await results([["quat.make_rotation", { axis: "y", angle_deg: 70 }]]))[0];
  const r = u.map((x) => x * drift());
  const [trueInv, conj, rc] = await results([
    ["quat.apply", { q: r, v: [...C, 0] }],
    ["quat.conjugate", { q: r }],
    ["quat.multiply", { a: r, b: [0, ...C] }],
  ]);
  const bar = (await results([["quat.multiply", { a: rc, b: conj }]]))[0].slice(1);
  const len = (v) => Math.hypot(...v);
  const svg = $("#drift-plot");
  svg.replaceChildren();
  const c = 130, S = 40; // 40 px per unit; x to the right, z down the page (as the top view above)
  const P = (v) => [c + S * v[0], c + S * v[2]];
  svgEl("circle", { cx: c, cy: c, r: S * len(C), class: "marker", fill: "none" }, svg);
  const arrow = (v, cls, dot) => {
    const [x, y] = P(v);
    svgEl("line", { x1: c, y1: c, x2: x, y2: y, class: cls }, svg);
    svgEl("circle", { cx: x, cy: y, r: 4, class: `pt ${dot}` }, svg);
  };
  arrow(C, "edge", "c3");
  arrow(bar, "axis-x", "c1"); // under the blue one: same direction, longer by |r|²
  arrow(trueInv.slice(0, 3), "axis-z", "c0");
  const t = trueInv.slice(0, 3);
  tex($("#drift-value"), `|\\hat c| = ${num(len(C), 4)},\\quad |r\\,[0,\\hat c]\\,r^{-1}| = ${num(len(t), 4)},`
    + `\\quad |r\\,[0,\\hat c]\\,\\bar r| = ${num(len(bar), 4)} = |r|^2\\,|\\hat c|`,
  { c: C, true_inverse: t, conjugate: bar, norm: drift() });
  $("#drift-status").textContent = "";
}, reporter("drift-status"));

// --- (t, r) applied to a vector and to a point ---------------------------------------------
const applyView = picture("apply-view", "apply-status");

const showApply = latest(async () => {
  const r = (await results([["quat.make_rotation", { axis: "y", angle_deg: 60 }]]))[0];
  const a = { t: [1.5, 0, -1], r };
  const [vector, point] = await results([
    ["rbt.apply", { a, v: [1.2, 0.6, 0, 0] }],
    ["rbt.apply", { a, v: [1.2, 0.6, 0, 1] }],
  ]);
  $("#apply-view").dataset.value = JSON.stringify({ vector, point });
  applyView([{ label: "(t, r) on a vector and a point", cubes: [{ r: [1, 0, 0, 0], style: "ghost" }, { ...a, style: "keyframe" }],
    vectors: [a.t, vector.slice(0, 3), point.slice(0, 3)] }]);
}, reporter("apply-status"));

update();
showDrift();
showApply();

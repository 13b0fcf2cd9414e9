// Lesson 8: slerp — power form, sine formula, components on a great circle,
// constant angular speed.
import { startLesson } from "./lesson.js";
import { results, latest } from "./api.js";
import { slider, reporter } from "./controls.js";
import { tex, texQuat, num, $ } from "./fmt.js";
import { linePlot, samples, angularSpeeds, planeOf, circlePlot, greatCircle, stereoFrom, stereoPlot } from "./plot.js";
import { keyframes } from "./keyframes.js";
import { picture } from "./picture.js";

startLesson();
const ALPHAS = samples(0, 1, 40);

const frames = keyframes(() => update());
const alpha = slider("alpha", () => update());
const view = picture("slerp-view", "slerp-status");

const update = latest(async () => {
  const [q0, q1] = await frames();
  const a = alpha();
  const out = await results([
    ["quat.slerp", { q0, q1, alpha: a, method: "power" }],
    ["quat.slerp", { q0, q1, alpha: a, method: "formula" }],
    ["quat.inverse", { q: q0 }],
    ...ALPHAS.map((s) => ["quat.slerp", { q0, q1, alpha: s }]),
  ]);
  const [pw, fm, inv0] = out;
  const path = out.slice(3);
  const t = (await results([["quat.multiply", { a: q1, b: inv0 }]]))[0];
  const tcn = (await results([["quat.cn", { q: t }]]))[0];
  const [aa, normA] = await results([["quat.to_axis_angle", { q: tcn }], ["quat.norm", { q: pw }]]);
  tex($("#q0"), `q_0 = ${texQuat(q0)}`, q0);
  tex($("#q1"), `q_1 = ${texQuat(q1)}`, q1);
  tex($("#slerp-power"), `\\left(\\operatorname{cn}(q_1 q_0^{-1})\\right)^{${num(a, 2)}} q_0 = ${texQuat(pw)}`, pw);
  tex($("#slerp-formula"), `\\text{sine formula: } ${texQuat(fm)}`, fm);
  tex($("#omega"), `\\Omega = \\tfrac12\\,\\text{angle of } \\operatorname{cn}(q_1 q_0^{-1}) = ${num(aa.angle_deg / 2, 2)}^\\circ,\\quad |q_\\alpha| = ${num(normA, 6)}`,
    { omega_deg: aa.angle_deg / 2, norm: normA });
  linePlot($("#components-plot"), {
    x: [0, 1], y: [-1, 1], ticks: { x: [0, 0.25, 0.5, 0.75, 1], y: [-1, -0.5, 0, 0.5, 1] }, xlabel: "α", marker: a,
    series: [0, 1, 2, 3].map((c) => ({ points: ALPHAS.map((s, i) => [s, path[i][c]]), cls: `c${c}`, label: "wxyz"[c] })),
  });
  const plane = planeOf(q0, q1);
  const tenth = path.filter((_, i) => i % 4 === 0).map(plane);
  circlePlot($("#circle-plot"), [{ points: tenth, cls: "c0" }]);
  $("#circle-plot").dataset.value = JSON.stringify(tenth);
  const speeds = angularSpeeds(ALPHAS, path);
  const top = Math.ceil(Math.max(180, ...speeds.map((s) => s[1])) / 30) * 30;
  linePlot($("#speed-plot"), {
    x: [0, 1], y: [0, top], ticks: { x: [0, 0.5, 1], y: [0, top / 2, top] }, xlabel: "α", ylabel: "degrees per unit α", marker: a,
    series: [{ points: speeds, cls: "c0", label: "slerp" }],
  });
  $("#speed-plot").dataset.value = JSON.stringify(speeds);
  tex($("#speed-value"), `\\text{speed} \\approx ${num(speeds[0][1], 2)}^\\circ \\text{ per unit }\\alpha\\ \\text{everywhere; the transition turns } ${num(aa.angle_deg, 2)}^\\circ`, aa.angle_deg);
  $("#slerp-status").textContent = "";
  // path holds α = 0, 1/40, ... 1: the in-betweens 1/8 ... 7/8 are every fifth sample.
  view([{ label: `slerp at α = ${num(a, 2)}`, cubes: [
    { r: q0, style: "keyframe" }, { r: q1, style: "keyframe" },
    ...path.filter((_, i) => i % 5 === 0 && i % 40 !== 0).map((r) => ({ r, style: "ghost" })), { r: pw }],
  axis: aa.axis, angle_deg: a * aa.angle_deg }]);
  const neg = (q) => q.map((x) => -x);
  stereoPlot($("#s3-plot"), stereoFrom(q0, q1), [
    { quats: greatCircle(q0, q1, 120), line: true, cls: "dashed c3" },
    { quats: path, line: true, cls: "c0 thick" },
    { quats: [q0, q1], r: 5, label: ["q₀", "q₁"] },
    { quats: [neg(q0), neg(q1)], cls: "c1", r: 5, label: ["−q₀", "−q₁"] },
    { quats: [pw], cls: "c2", r: 4, label: ["qα"] },
    { quats: [[1, 0, 0, 0], [-1, 0, 0, 0]], cls: "c3", r: 3, label: ["1", "−1"], below: true },
  ]);
}, reporter("slerp-status"));
update();

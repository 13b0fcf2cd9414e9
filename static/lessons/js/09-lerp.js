// Lesson 9: lerp + normalize against slerp, angular speed, blending n rotations.
import { startLesson } from "./lesson.js";
import { results, latest } from "./api.js";
import { slider, reporter } from "./controls.js";
import { tex, texQuat, num, $ } from "./fmt.js";
import { linePlot, samples, angularSpeeds, rotationAngleDeg, planeOf, circlePlot } from "./plot.js";
import { keyframes } from "./keyframes.js";
import { picture } from "./picture.js";

startLesson();
const ALPHAS = samples(0, 1, 40);

const frames = keyframes(() => update());
const alpha = slider("alpha", () => update());
const view = picture("lerp-view", "lerp-status");

const update = latest(async () => {
  const [q0, q1] = await frames();
  const a = alpha();
  const out = await results([
    ["quat.lerp", { q0, q1, alpha: a }],
    ["quat.slerp", { q0, q1, alpha: a }],
    ...ALPHAS.map((s) => ["quat.lerp", { q0, q1, alpha: s }]),
    ...ALPHAS.map((s) => ["quat.slerp", { q0, q1, alpha: s }]),
  ]);
  const [lq, sq] = out;
  const n = ALPHAS.length;
  const lpath = out.slice(2, 2 + n);
  const spath = out.slice(2 + n);
  tex($("#lerp-q"), `\\operatorname{lerp} = ${texQuat(lq)}`, lq);
  tex($("#slerp-q"), `\\operatorname{slerp} = ${texQuat(sq)}`, sq);
  const gap = rotationAngleDeg(lq, sq);
  tex($("#gap"), `\\text{lerp and slerp differ by a rotation of } ${num(gap, 2)}^\\circ`, gap);
  const plane = planeOf(q0, q1);
  const tenth = (p) => p.filter((_, i) => i % 4 === 0).map(plane);
  circlePlot($("#circle-plot"), [
    { points: tenth(spath), cls: "c0", r: 5 },
    { points: tenth(lpath), cls: "c1", rays: true, chord: true, r: 3.5 },
  ]);
  $("#circle-plot").dataset.value = JSON.stringify({ slerp: tenth(spath), lerp: tenth(lpath) });
  const ls = angularSpeeds(ALPHAS, lpath), ss = angularSpeeds(ALPHAS, spath);
  const top = Math.ceil((Math.max(...ls.map((s) => s[1]), ...ss.map((s) => s[1]), 1) * 1.1) / 30) * 30;
  linePlot($("#speed-plot"), {
    x: [0, 1], y: [0, top], ticks: { x: [0, 0.5, 1], y: [0, top / 2, top] }, xlabel: "α", marker: a, legend: true,
    series: [{ points: ss, cls: "c0", label: "slerp" }, { points: ls, cls: "c1", label: "lerp" }],
  });
  $("#speed-plot").dataset.value = JSON.stringify({ lerp: ls, slerp: ss });
  $("#lerp-status").textContent = "";
  const keys = [{ r: q0, style: "keyframe" }, { r: q1, style: "keyframe" }];
  const ghosts = (path) => path.filter((_, i) => i % 5 === 0 && i % 40 !== 0).map((r) => ({ r, style: "ghost" }));
  view([
    { label: `lerp, normalized, α = ${num(a, 2)}`, cubes: [...keys, ...ghosts(lpath), { r: lq }] },
    { label: `slerp, α = ${num(a, 2)}`, cubes: [...keys, ...ghosts(spath), { r: sq }] },
  ]);
}, reporter("lerp-status"));

const blendView = picture("blend-view", "blend-status");
const AXES = [[1, 0, 0], [0, 1, 0], [0, 0, 1]];
const w1 = slider("w1", () => blend());
const w2 = slider("w2", () => blend());
const w3 = slider("w3", () => blend());

const blend = latest(async () => {
  $("#blend-status").textContent = "";
  const quats = await results([
    ["quat.make_rotation", { axis: "x", angle_deg: 90 }],
    ["quat.make_rotation", { axis: "y", angle_deg: 90 }],
    ["quat.make_rotation", { axis: "z", angle_deg: 90 }],
  ]);
  const weights = [w1(), w2(), w3()];
  const b = (await results([["quat.blend", { quats, weights }]]))[0];
  const aa = (await results([["quat.to_axis_angle", { q: b }]]))[0];
  tex($("#blend-q"), `\\operatorname{blend} = ${texQuat(b)}`, b);
  tex($("#blend-aa"), aa.axis
    ? `${num(aa.angle_deg, 2)}^\\circ \\text{ about } [${aa.axis.map((x) => num(x)).join(", ")}]`
    : "\\text{the identity}", aa);
  const I = [1, 0, 0, 0];
  blendView([
    ...quats.map((q, i) => ({ label: `q${"₁₂₃"[i]}: 90° about ${"xyz"[i]}, w${"₁₂₃"[i]} = ${num(weights[i], 2)}`,
      cubes: [{ r: I, style: "ghost" }, { r: q }], axis: AXES[i], angle_deg: 90 })),
    { label: "the blend", cubes: [{ r: I, style: "ghost" }, { r: b }], ...(aa.axis ? { axis: aa.axis, angle_deg: aa.angle_deg } : {}) },
  ]);
}, reporter("blend-status"));

update();
blend();

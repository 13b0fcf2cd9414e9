// Lesson 5: [cos θ/2, sin θ/2 k̂], antipodes, θ + 2π, unit norm.
import { startLesson } from "./lesson.js";
import { results, latest } from "./api.js";
import { slider, setSlider, reporter } from "./controls.js";
import { tex, texQuat, texCol, texMatrix, num, $ } from "./fmt.js";
import { picture } from "./picture.js";

startLesson();

const kx = slider("kx", () => update());
const ky = slider("ky", () => update());
const kz = slider("kz", () => update());
const theta = slider("theta", () => update(), 0);
const view = picture("rep-view", "rep-status");

const update = latest(async () => {
  const axis = [kx(), ky(), kz()];
  const t = theta();
  const r = await results({
    q: ["quat.from_axis_angle", { axis, angle_deg: t }],
    q360: ["quat.from_axis_angle", { axis, angle_deg: t + 360 }],
    q720: ["quat.from_axis_angle", { axis, angle_deg: t + 720 }],
    khat: ["quat.normalize", { q: [0, ...axis] }],
  });
  const more = await results({
    norm: ["quat.norm", { q: r.q }],
    m: ["quat.to_matrix", { q: r.q }],
    m360: ["quat.to_matrix", { q: r.q360 }],
  });
  const k = r.khat.slice(1);
  tex($("#q"),
    `\\hat k = ${texCol(k)},\\quad q = \\begin{bmatrix}\\cos ${num(t / 2, 1)}^\\circ\\\\ \\sin ${num(t / 2, 1)}^\\circ\\,\\hat k\\end{bmatrix} = ${texQuat(r.q)}`, r.q);
  tex($("#norm"), `|q| = ${num(more.norm, 6)}`, more.norm);
  tex($("#q360"), `${texQuat(r.q360)} = -q`, r.q360);
  tex($("#q720"), `${texQuat(r.q720)} = q`, r.q720);
  const m3 = (m) => m.slice(0, 3).map((row) => row.slice(0, 3));
  tex($("#m"), texMatrix(m3(more.m)), more.m);
  tex($("#m360"), texMatrix(m3(more.m360)), more.m360);
  $("#rep-status").textContent = "";
  view([{ label: `θ = ${num(t, 0)}° about the axis`, cubes: [{ r: [1, 0, 0, 0], style: "keyframe" }, { r: r.q }], axis: k, angle_deg: t }]);
}, reporter("rep-status"));

$("#identity").addEventListener("click", () => setSlider("theta", 0));
$("#flip").addEventListener("click", () => setSlider("theta", 180));
$("#plus360").addEventListener("click", () => {
  const t = theta() + 360;
  setSlider("theta", t > 720 ? t - 720 : t); // t - 360 negates too
});
update();

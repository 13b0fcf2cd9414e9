// Lesson 6: product as composition, the unit inverse, q [0,c] q⁻¹.
import { startLesson } from "./lesson.js";
import { results, latest } from "./api.js";
import { slider, select, checkbox, reporter } from "./controls.js";
import { tex, texQuat, texCol, $ } from "./fmt.js";
import { picture } from "./picture.js";

startLesson();

const C = [1, 2, 3, 0];
const ax1 = select("q1-axis", () => update());
const ax2 = select("q2-axis", () => update());
const deg1 = slider("q1-deg", () => update(), 0);
const deg2 = slider("q2-deg", () => update(), 0);
const cx = slider("cx", () => update(), 1);
const cy = slider("cy", () => update(), 1);
const cz = slider("cz", () => update(), 1);
const isPoint = checkbox("point", () => update());
const productView = picture("product-view", "product-status");
const sandwichView = picture("sandwich-view", "sandwich-status");
const AXES = { x: [1, 0, 0], y: [0, 1, 0], z: [0, 0, 1] };

const update = latest(async () => {
  const { q1, q2 } = await results({
    q1: ["quat.make_rotation", { axis: ax1(), angle_deg: deg1() }],
    q2: ["quat.make_rotation", { axis: ax2(), angle_deg: deg2() }],
  });
  const c = [cx(), cy(), cz()];
  const w = isPoint() ? 1 : 0;
  const r = await results({
    q12: ["quat.multiply", { a: q1, b: q2 }],
    c2: ["quat.apply", { q: q2, v: C }],
    inv: ["quat.inverse", { q: q1 }],
    s1: ["quat.multiply", { a: q1, b: [0, ...c] }],
  });
  const s = await results({
    c21: ["quat.apply", { q: q1, v: r.c2 }],
    c12: ["quat.apply", { q: r.q12, v: C }],
    id: ["quat.multiply", { a: q1, b: r.inv }],
    s2: ["quat.multiply", { a: r.s1, b: r.inv }],
    s3: ["quat.apply", { q: q1, v: [...c, w] }],
  });
  tex($("#q1"), `q_1 = ${texQuat(q1)}`, q1);
  tex($("#q2"), `q_2 = ${texQuat(q2)}`, q2);
  tex($("#q12"), `q_1 q_2 = ${texQuat(r.q12)}`, r.q12);
  tex($("#compose"),
    `q_1 * (q_2 * c) = ${texCol(s.c21.slice(0, 3))} \\qquad (q_1 q_2) * c = ${texCol(s.c12.slice(0, 3))}`,
    { c21: s.c21, c12: s.c12 });
  tex($("#inv"), `q_1^{-1} = ${texQuat(r.inv)},\\qquad q_1 q_1^{-1} = ${texQuat(s.id)}`, r.inv);
  tex($("#s0"), `[0, \\hat c] = ${texQuat([0, ...c])}`, [0, ...c]);
  tex($("#s1"), `q_1\\,[0, \\hat c] = ${texQuat(r.s1)}`, r.s1);
  tex($("#s2"), `q_1\\,[0, \\hat c]\\,q_1^{-1} = ${texQuat(s.s2)} = \\begin{bmatrix}0\\\\ \\hat c'\\end{bmatrix}`, s.s2);
  tex($("#s3"), `q_1 * ${texCol([...c, w])} = ${texCol(s.s3)}\\quad\\text{(the 4th coordinate copied)}`, s.s3);
  $("#product-status").textContent = "";
  const I = [1, 0, 0, 0];
  productView([
    { label: `q2: ${deg2()}° about ${ax2()}`, cubes: [{ r: I, style: "keyframe" }, { r: q2 }], axis: AXES[ax2()], angle_deg: deg2() },
    { label: `then q1: ${deg1()}° about ${ax1()}, q1 q2`, cubes: [{ r: q2, style: "ghost" }, { r: r.q12 }], axis: AXES[ax1()], angle_deg: deg1() },
  ]);
  sandwichView([{ label: "c (blue) and q1 c q1^-1 (purple)", cubes: [{ r: q1 }], axis: AXES[ax1()], angle_deg: deg1(), vectors: [c, s.s2.slice(1)] }]);
}, reporter("product-status"));
update();

// Lesson 6: product as composition (and its order), the conjugate and the
// inverse, q [0,c] q⁻¹, and why the angle is halved.
import { startLesson } from "./lesson.js";
import { results, latest } from "./api.js";
import { slider, select, checkbox, reporter } from "./controls.js";
import { tex, texQuat, texCol, num, $ } from "./fmt.js";
import { planePlot } from "./plane.js";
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
const NONUNIT = [1, 1, 0, 1]; // |q|² = 3: its conjugate is not its inverse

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
    bar: ["quat.conjugate", { q: NONUNIT }],
    nonunitInv: ["quat.inverse", { q: NONUNIT }],
  });
  const s = await results({
    c21: ["quat.apply", { q: q1, v: r.c2 }],
    c12: ["quat.apply", { q: r.q12, v: C }],
    id: ["quat.multiply", { a: q1, b: r.inv }],
    s2: ["quat.multiply", { a: r.s1, b: r.inv }],
    s3: ["quat.apply", { q: q1, v: [...c, w] }],
    qbar: ["quat.multiply", { a: NONUNIT, b: r.bar }],
  });
  tex($("#q1"), `q_1 = ${texQuat(q1)}`, q1);
  tex($("#q2"), `q_2 = ${texQuat(q2)}`, q2);
  tex($("#q12"), `q_1 q_2 = ${texQuat(r.q12)}`, r.q12);
  tex($("#compose"),
    `q_1 * (q_2 * c) = ${texCol(s.c21.slice(0, 3))} \\qquad (q_1 q_2) * c = ${texCol(s.c12.slice(0, 3))}`,
    { c21: s.c21, c12: s.c12 });
  tex($("#inv"), `q_1^{-1} = ${texQuat(r.inv)},\\qquad q_1 q_1^{-1} = ${texQuat(s.id)}`, r.inv);
  tex($("#inv-nonunit"), `q = ${texQuat(NONUNIT)}:\\quad \\bar q = ${texQuat(r.bar)},\\quad q\\,\\bar q = ${texQuat(s.qbar)},` +
    `\\quad q^{-1} = \\frac{\\bar q}{|q|^2} = ${texQuat(r.nonunitInv)}`, { bar: r.bar, qbar: s.qbar, inv: r.nonunitInv });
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

// --- order matters --------------------------------------------------------------
const aAxis = select("a-axis", () => order());
const bAxis = select("b-axis", () => order());
const aDeg = slider("a-angle", () => order(), 0);
const bDeg = slider("b-angle", () => order(), 0);

const order = latest(async () => {
  const { a, b } = await results({
    a: ["quat.make_rotation", { axis: aAxis(), angle_deg: aDeg() }],
    b: ["quat.make_rotation", { axis: bAxis(), angle_deg: bDeg() }],
  });
  const { ab, ba } = await results({
    ab: ["quat.multiply", { a, b }],
    ba: ["quat.multiply", { a: b, b: a }],
  });
  const { vab, vba } = await results({
    vab: ["quat.apply", { q: ab, v: [1, 0, 0, 0] }],
    vba: ["quat.apply", { q: ba, v: [1, 0, 0, 0] }],
  });
  tex($("#q-a"), `A = ${texQuat(a)}`, a);
  tex($("#q-b"), `B = ${texQuat(b)}`, b);
  tex($("#q-ab"), `AB = ${texQuat(ab)}`, ab);
  tex($("#q-ba"), `BA = ${texQuat(ba)}`, ba);
  tex($("#v-ab"), `AB\\,[1,0,0] = ${texCol(vab.slice(0, 3))}`, vab);
  tex($("#v-ba"), `BA\\,[1,0,0] = ${texCol(vba.slice(0, 3))}`, vba);
  $("#order-status").textContent =
    `The two orders ${ab.every((x, i) => num(x) === num(ba[i])) ? "agree here (try two different axes)" : "disagree"}.`;
}, reporter("order-status"));
order();

// --- why the half angle: q[0,c] turns by θ/2 in two planes, q[0,c]q⁻¹ by θ in one -----
const halfTheta = slider("half-theta", () => half(), 0);
const HALF_C = [0, 1, 0, 1]; // [0, ĉ] with ĉ = [1, 0, 1]: a part along the axis z and a part across it

const half = latest(async () => {
  const t = halfTheta();
  const [q] = await results([["quat.make_rotation", { axis: "z", angle_deg: t }]]);
  const [left, qinv] = await results([["quat.multiply", { a: q, b: HALF_C }], ["quat.inverse", { q }]]);
  const [both, cbar] = await results([["quat.multiply", { a: left, b: qinv }], ["quat.conjugate", { q: HALF_C }]]);
  // cos of the 4D angle between [0,ĉ] and q[0,ĉ]: the scalar part of conj([0,ĉ]) (q[0,ĉ]) over |ĉ|².
  const [dot, n2] = await results([["quat.multiply", { a: cbar, b: left }], ["quat.multiply", { a: cbar, b: HALF_C }]]);
  tex($("#half-values"),
    `\\begin{gathered}q = ${texQuat(q)},\\quad q\\,[0,\\hat c] = ${texQuat(left)},\\quad q\\,[0,\\hat c]\\,q^{-1} = ${texQuat(both)}` +
    `\\\\ \\frac{[0,\\hat c]\\cdot q[0,\\hat c]}{|\\hat c|^2} = ${num(dot[0] / n2[0])} = w = \\cos ${num(t / 2, 1)}^\\circ\\end{gathered}`,
    { q, left, both, cos: dot[0] / n2[0] });
  const xy = (v) => [v[1], v[2]];
  const wz = (v) => [v[0], v[3]];
  planePlot($("#half-xy"), [{ xy: xy(HALF_C), cls: "c0" }, { xy: xy(left), cls: "c1" }, { xy: xy(both), cls: "c3" }], 1, 100);
  planePlot($("#half-wz"), [{ xy: wz(HALF_C), cls: "c0" }, { xy: wz(left), cls: "c1" }, { xy: wz(both), cls: "c3" }], 1, 100);
  $("#half-status").textContent = "";
}, reporter("half-status"));
half();

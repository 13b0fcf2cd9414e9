// Worked solutions, one per suite: the formula of the lesson applied to a
// case's input, step by step, with each intermediate value. The operations
// are the server's (the same ops the grader's reference runs), so the last
// row is the answer the grader expects; the few sums and products between
// them are shown as the student would write them.
//
// A solution is a list of rows [texLabel, value]; value is a number, a
// vector, a matrix (list of rows) or an RBT {t, r}.
import { batch, results } from "./api.js";

const dot = (a, b) => a.reduce((s, x, i) => s + x * b[i], 0);
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const add = (a, b) => a.map((x, i) => x + b[i]);
const scale = (s, a) => a.map((x) => s * x);
const vec = (q) => q.slice(1);
const DEG = Math.PI / 180;

async function op(name, args) {
  return (await results([[name, args]]))[0];
}

export const SOLUTIONS = {
  async rbt_inverse({ a }) {
    const rinv = await op("quat.inverse", { q: a.r });
    const rt = (await op("quat.apply", { q: rinv, v: [...a.t, 0] })).slice(0, 3);
    return [
      ["r^{-1} = [w, -x, -y, -z]", rinv],
      ["r^{-1}t = \\big(r^{-1}[0, t]\\,r\\big)_{xyz}", rt],
      ["(t, r)^{-1} = (-r^{-1}t,\\ r^{-1})", { t: scale(-1, rt), r: rinv }],
    ];
  },
  /** Lesson 1, with matrices: E = [R t; 0 1], E⁻¹ = [Rᵗ −Rᵗt; 0 1]. */
  async rbt_inverse_matrix({ a }) {
    const [e, einv] = await results([["rbt.to_matrix", { a }], ["rbt.to_matrix", { a: await op("rbt.inverse", { a }) }]]);
    const rt = einv.slice(0, 3).map((row) => row.slice(0, 3));
    return [
      ["E", e],
      ["R^t\\ (\\text{the rows of } R \\text{ as columns})", rt],
      ["-R^t t", einv.slice(0, 3).map((row) => row[3])],
      ["E^{-1} = \\begin{bmatrix}R^t & -R^t t\\\\ 0 & 1\\end{bmatrix}", einv],
    ];
  },
  async mixed_frame({ o, e }) {
    return [
      ["(O)_T:\\ t = O.t", o.t],
      ["(E)_R:\\ r = E.r", e.r],
      ["A = (O)_T(E)_R = (O.t,\\ E.r)", { t: o.t, r: e.r }],
    ];
  },
  async do_m_to_o_wrt_a({ m, o, a }) {
    const ainv = await op("rbt.inverse", { a });
    const ainvO = await op("rbt.multiply", { a: ainv, b: o });
    const mainvO = await op("rbt.multiply", { a: m, b: ainvO });
    const out = await op("rbt.multiply", { a, b: mainvO });
    return [["A^{-1}", ainv], ["A^{-1}O", ainvO], ["M A^{-1}O", mainvO], ["A M A^{-1} O", out]];
  },
  async rbt_multiply({ a, b }) {
    const [r1t2, r] = await results([
      ["quat.apply", { q: a.r, v: [...b.t, 0] }], ["quat.multiply", { a: a.r, b: b.r }]]);
    const t = add(a.t, r1t2.slice(0, 3));
    return [["r_1 t_2", r1t2.slice(0, 3)], ["t_1 + r_1 t_2", t], ["r_1 r_2", r], ["(t_1 + r_1t_2,\\ r_1r_2)", { t, r }]];
  },
  async rbt_interpolate({ a0, a1, alpha }) {
    const t = add(scale(1 - alpha, a0.t), scale(alpha, a1.t));
    const r = await op("quat.slerp", { q0: a0.r, q1: a1.r, alpha });
    return [["(1-\\alpha)t_0 + \\alpha t_1", t], ["\\mathrm{slerp}(r_0, r_1, \\alpha)", r], ["(t,\\ r)", { t, r }]];
  },
  async rbt_apply({ a, v }) {
    const rc = (await op("quat.apply", { q: a.r, v: [...v.slice(0, 3), 0] })).slice(0, 3);
    const w = v[3];
    return [["r c", rc], ["w\\,t", scale(w, a.t)], ["[\\,r c + w t,\\ w\\,]", [...add(rc, scale(w, a.t)), w]]];
  },
  async multiply({ a, b }) {
    const ab = await op("quat.multiply", { a, b });
    return [
      ["w_1 w_2 - \\hat c_1\\cdot\\hat c_2", a[0] * b[0] - dot(vec(a), vec(b))],
      ["w_1\\hat c_2 + w_2\\hat c_1", add(scale(a[0], vec(b)), scale(b[0], vec(a)))],
      ["\\hat c_1\\times\\hat c_2", cross(vec(a), vec(b))],
      ["ab", ab],
    ];
  },
  async to_matrix({ q }) {
    const [w, x, y, z] = q;
    const m = await op("quat.to_matrix", { q });
    return [
      ["2(y^2+z^2),\\ 2(x^2+z^2),\\ 2(x^2+y^2)", [2 * (y * y + z * z), 2 * (x * x + z * z), 2 * (x * x + y * y)]],
      ["2(xy - wz),\\ 2(xz + wy),\\ 2(xy + wz)", [2 * (x * y - w * z), 2 * (x * z + w * y), 2 * (x * y + w * z)]],
      ["2(yz - wx),\\ 2(xz - wy),\\ 2(yz + wx)", [2 * (y * z - w * x), 2 * (x * z - w * y), 2 * (y * z + w * x)]],
      ["M(q)", m],
    ];
  },
  async make_rotation({ axis, angle_deg }) {
    const q = await op("quat.make_rotation", { axis, angle_deg });
    const h = angle_deg / 2;
    return [
      ["\\theta/2 \\text{ (degrees)}", h],
      ["\\cos\\tfrac{\\theta}{2},\\ \\sin\\tfrac{\\theta}{2}", [Math.cos(h * DEG), Math.sin(h * DEG)]],
      [`[\\cos\\tfrac{\\theta}{2},\\ \\sin\\tfrac{\\theta}{2}\\,\\hat ${axis}]`, q],
    ];
  },
  async apply({ q, v }) {
    const qinv = await op("quat.inverse", { q });
    const right = await op("quat.multiply", { a: [0, ...v.slice(0, 3)], b: qinv });
    const whole = await op("quat.multiply", { a: q, b: right });
    return [
      ["q^{-1}", qinv], ["[0, c]\\,q^{-1}", right], ["q\\,[0, c]\\,q^{-1}", whole],
      ["[\\,c',\\ w\\,] \\text{ (the vector part of the line above, then } w)", [...vec(whole), v[3]]],
    ];
  },
  async inverse({ q }) {
    const [conj, inv] = await results([["quat.conjugate", { q }], ["quat.inverse", { q }]]);
    return [["\\bar q", conj], ["|q|^2", dot(q, q)], ["q^{-1} = \\bar q / |q|^2", inv]];
  },
  async pow({ q, alpha }) {
    const [aa, p] = await results([["quat.to_axis_angle", { q }], ["quat.pow", { q, alpha }]]);
    return [
      ["\\theta = 2\\,\\mathrm{atan2}(|\\hat c|, w) \\text{ (degrees)}", aa.angle_deg],
      ["\\hat k = \\hat c / |\\hat c|", aa.axis || [0, 0, 0]],
      ["\\alpha\\theta", alpha * aa.angle_deg],
      ["q^\\alpha = [\\cos\\tfrac{\\alpha\\theta}{2},\\ \\sin\\tfrac{\\alpha\\theta}{2}\\,\\hat k]", p],
    ];
  },
  async cn({ q }) {
    const out = await op("quat.cn", { q });
    return [["w", q[0]], [q[0] < 0 ? "w < 0:\\ -q" : "w \\ge 0:\\ q", out]];
  },
  async slerp({ q0, q1, alpha }) {
    const q0inv = await op("quat.inverse", { q: q0 });
    const d = await op("quat.multiply", { a: q1, b: q0inv });
    const c = await op("quat.cn", { q: d });
    const p = await op("quat.pow", { q: c, alpha });
    const out = await op("quat.multiply", { a: p, b: q0 });
    return [["q_0^{-1}", q0inv], ["q_1 q_0^{-1}", d], ["\\mathrm{cn}(q_1 q_0^{-1})", c],
      ["\\mathrm{cn}(q_1 q_0^{-1})^\\alpha", p], ["\\mathrm{cn}(q_1 q_0^{-1})^\\alpha\\, q_0", out]];
  },
  async lerp({ q0, q1, alpha }) {
    const d = dot(q0, q1);
    const near = d < 0 ? scale(-1, q1) : q1;
    const mix = add(scale(1 - alpha, q0), scale(alpha, near));
    const out = await op("quat.normalize", { q: mix });
    return [["q_0\\cdot q_1", d], [d < 0 ? "q_1 \\leftarrow -q_1" : "q_1 \\text{ (kept)}", near],
      ["(1-\\alpha)q_0 + \\alpha q_1", mix], ["\\text{normalized}", out]];
  },
  async arcball({ viewport, eye, center, from, to }) {
    const { width: w, height: h } = viewport;
    const fovy = w >= h ? 60 : (2 * Math.atan(Math.tan(30 * DEG) * h / w)) / DEG;
    const einv = await op("rbt.inverse", { a: eye });
    const cEye = (await op("rbt.apply", { a: einv, v: [...center, 1] })).slice(0, 3);
    const [ball] = await batch([["arcball", { viewport, eye, center, from, to }]]); // result, center_px, radius_px, v0, v1
    const cGl = [ball.center_px[0], h - 1 - ball.center_px[1]];
    return [
      ["\\text{fovy (degrees)}", fovy],
      ["c_{eye} = E^{-1}c", cEye],
      ["\\text{centre } (x_{gl}, y_{gl})", cGl],
      ["\\text{radius} = \\tfrac14\\min(w,h)", ball.radius_px],
      ["p_0, p_1 \\text{ in GL } (x,\\ h-1-y)", [[from[0], h - 1 - from[1]], [to[0], h - 1 - to[1]]]],
      ["v_0", ball.v0], ["v_1", ball.v1],
      ["[0,v_1][0,-v_0] = [v_0\\cdot v_1,\\ v_0\\times v_1]", ball.result],
    ];
  },
};

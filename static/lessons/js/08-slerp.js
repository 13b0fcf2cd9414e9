// Lesson 8: slerp — power form, sine formula, components on a great circle,
// S³ built up from a circle on a line and a sphere on a plane, constant angular speed.
import { startLesson } from "./lesson.js";
import { results, latest } from "./api.js";
import { slider, reporter } from "./controls.js";
import { tex, texQuat, num, $ } from "./fmt.js";
import { svgEl, linePlot, samples, angularSpeeds, planeOf, circlePlot, greatCircle, stereoFrom, stereoPlot } from "./plot.js";
import { keyframes } from "./keyframes.js";
import { picture } from "./picture.js";

startLesson();
const neg = (q) => q.map((x) => -x);
const ALPHAS = samples(0, 1, 40);

// The default keyframes turn 120° about [-1, -1, 1]/√3, square to the camera's line of sight,
// so the in-betweens fan out in the picture (the old default turned about an axis 2° from it:
// the ghosts all spun in place on top of each other).
const frames = keyframes(() => update(), { ax0: "x", deg0: 90, ax1: "z", deg1: 90 });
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
  const [aa, normA, ...longPow] = await results([["quat.to_axis_angle", { q: tcn }], ["quat.norm", { q: pw }],
    ...ALPHAS.map((s) => ["quat.pow", { q: neg(tcn), alpha: s }])]);
  // Without cn: the power of the other sign of the transition, the long way (ends at -q1).
  const longPath = await results(longPow.map((p) => ["quat.multiply", { a: p, b: q0 }]));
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
  $("#s3-plot").dataset.value = JSON.stringify({ short: path, long: longPath });
  stereoPlot($("#s3-plot"), stereoFrom(q0, q1), [
    { quats: greatCircle(q0, q1, 120), line: true, cls: "dashed c3" },
    { quats: longPath, line: true, cls: "c1 thick" },
    { quats: path, line: true, cls: "c0 thick" },
    { quats: [q0, q1], r: 5, label: ["q₀", "q₁"] },
    { quats: [neg(q0), neg(q1)], cls: "c1", r: 5, label: ["−q₀", "−q₁"] },
    { quats: [pw], cls: "c2", r: 4, label: ["qα"] },
    { quats: [[1, 0, 0, 0], [-1, 0, 0, 0]], cls: "c3", r: 3, label: ["1", "−1"], below: true },
  ]);
}, reporter("slerp-status"));
// --- S³ one dimension at a time: pure geometry, drawn in the page -----------------------

/** Stereographic projection from the north pole N = (0, …, 0, 1) onto the plane of the other coordinates. */
const stereo = (p) => p.slice(0, -1).map((x) => x / (1 - p[p.length - 1]));
const rad = (deg) => (deg * Math.PI) / 180;

const s1Angle = slider("s1-angle", () => drawCircleToLine());

function drawCircleToLine() {
  const svg = $("#s1-plot");
  svg.replaceChildren();
  const cx = 240, cy = 110, R = 80;
  const X = (x) => cx + R * x, Y = (y) => cy - R * y;
  svgEl("line", { x1: 0, x2: 480, y1: cy, y2: cy, class: "grid" }, svg);
  svgEl("circle", { cx, cy, r: R, class: "sphere" }, svg);
  const a = rad(s1Angle());
  const P = [Math.cos(a), Math.sin(a)], M = [-P[0], -P[1]];
  const fP = stereo(P)[0], fM = stereo(M)[0];
  // The ray from N through the point, to its image (clipped at the plot's edge when far out).
  const ray = (q, f, cls) => {
    const near = Number.isFinite(f) && Math.abs(f) < 2.9;
    const t = near ? 1 : 2.9 / Math.max(Math.abs(q[0]), 1e-9); // N + t (q - N) reaches the plot's edge
    const end = near ? [f, 0] : [t * q[0], 1 + t * (q[1] - 1)];
    svgEl("line", { x1: X(0), y1: Y(1), x2: X(end[0]), y2: Y(end[1]), class: `ray ${cls}` }, svg);
    if (Number.isFinite(f) && Math.abs(f) < 2.9) svgEl("circle", { cx: X(f), cy: cy, r: 6, class: `pt ${cls}` }, svg);
    svgEl("circle", { cx: X(q[0]), cy: Y(q[1]), r: 5, class: `pt ${cls}` }, svg);
  };
  ray(P, fP, "c0");
  ray(M, fM, "c1");
  svgEl("circle", { cx: X(0), cy: Y(1), r: 4, class: "dot" }, svg);
  const text = (x, y, t) => { svgEl("text", { x, y, class: "label", style: "font-size: 17px" }, svg).textContent = t; };
  text(X(0) + 8, Y(1) - 4, "N");
  text(X(P[0]) + 8, Y(P[1]) - 6, "P");
  text(X(M[0]) + 8, Y(M[1]) + 18, "−P");
  tex($("#s1-value"), `f(P) = ${num(fP, 3)},\\quad f(-P) = ${num(fM, 3)},\\quad f(P)\\,f(-P) = ${num(fP * fM, 3)}`, { fP, fM });
}

const s2Lon = slider("s2-lon", () => drawSphereToPlane());
const s2Lat = slider("s2-lat", () => drawSphereToPlane());

function drawSphereToPlane() {
  const svg = $("#s2-plot");
  svg.replaceChildren();
  // Left: the sphere seen from the side and a little above (20°); right: the plane z = 0 from above.
  const el = rad(20), R = 70, sx = 120, sy = 125, px = 360, py = 115, S = 42;
  const side = ([x, y, z]) => [sx + R * x, sy - R * (z * Math.cos(el) + y * Math.sin(el))];
  const top = ([x, y]) => [px + S * x, py - S * y];
  svgEl("circle", { cx: sx, cy: sy, r: R, class: "sphere" }, svg);
  const ring = (f, n = 72) => Array.from({ length: n + 1 }, (_, k) => f((2 * Math.PI * k) / n));
  const poly = (pts, cls) => svgEl("path", { d: pts.map(([x, y], i) => `${i ? "L" : "M"}${x.toFixed(1)},${y.toFixed(1)}`).join(""), class: `series ${cls}` }, svg);
  poly(ring((t) => side([Math.cos(t), Math.sin(t), 0])), "dashed c3");
  poly(ring((t) => top([Math.cos(t), Math.sin(t)])), "dashed c3");
  svgEl("line", { x1: 245, x2: 245, y1: 10, y2: 210, class: "grid" }, svg);
  const lon = rad(s2Lon()), lat = rad(s2Lat());
  const P = [Math.cos(lat) * Math.cos(lon), Math.cos(lat) * Math.sin(lon), Math.sin(lat)];
  const M = P.map((x) => -x);
  const fP = stereo(P), fM = stereo(M);
  const N = side([0, 0, 1]);
  for (const [q, f, cls] of [[P, fP, "c0"], [M, fM, "c1"]]) {
    const [qx, qy] = side(q);
    // The ray from N through the point towards its image on the plane (drawn in the side view up to the left panel's edge).
    const [ix, iy] = side([...f, 0]);
    const t = Math.min(1, ix > 240 ? (240 - N[0]) / (ix - N[0]) : ix < 0 ? (0 - N[0]) / (ix - N[0]) : 1);
    svgEl("line", { x1: N[0], y1: N[1], x2: N[0] + t * (ix - N[0]), y2: N[1] + t * (iy - N[1]), class: `ray ${cls}` }, svg);
    svgEl("circle", { cx: qx, cy: qy, r: 5, class: `pt ${cls}` }, svg);
    const [tx, ty] = top(f);
    if (Math.abs(tx - px) < 118 && Math.abs(ty - py) < 108) svgEl("circle", { cx: tx, cy: ty, r: 5, class: `pt ${cls}` }, svg);
  }
  const [ax, ay] = top(fP), [bx, by] = top(fM);
  svgEl("line", { x1: ax, y1: ay, x2: bx, y2: by, class: "marker" }, svg);
  svgEl("circle", { cx: N[0], cy: N[1], r: 4, class: "dot" }, svg);
  const text = (x, y, t) => { svgEl("text", { x, y, class: "label", style: "font-size: 17px" }, svg).textContent = t; };
  text(N[0] + 8, N[1] - 4, "N");
  text(10, 22, "the sphere");
  text(256, 22, "the plane z = 0");
  const n2 = fP[0] ** 2 + fP[1] ** 2;
  tex($("#s2-value"), `f(P) = (${num(fP[0])}, ${num(fP[1])}),\\quad f(-P) = (${num(fM[0])}, ${num(fM[1])}) = -\\frac{f(P)}{|f(P)|^2}`,
    { fP, fM, check: fP.map((x) => -x / n2) });
}

update();
drawCircleToLine();
drawSphereToPlane();

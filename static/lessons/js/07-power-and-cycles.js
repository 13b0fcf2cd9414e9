// Lesson 7: q^α, the atan2 half angle, and cn (the long way and the short way).
import { startLesson } from "./lesson.js";
import { results, latest } from "./api.js";
import { slider, setSlider, reporter } from "./controls.js";
import { tex, texQuat, num, $ } from "./fmt.js";
import { svgEl, linePlot, samples } from "./plot.js";
import { picture, between } from "./picture.js";

startLesson();
const AXIS = [1, 1, 0];

const theta = slider("theta", () => power(), 0);
const alpha = slider("alpha", () => power());
const powerView = picture("power-view", "power-status");
const cyclesView = picture("cycles-view", "cn-status");
const I = [1, 0, 0, 0];

const power = latest(async () => {
  const q = (await results([["quat.from_axis_angle", { axis: AXIS, angle_deg: theta() }]]))[0];
  const [qa, a] = await results([
    ["quat.pow", { q, alpha: alpha() }],
    ["quat.to_axis_angle", { q }],
  ]);
  const qaAngle = (await results([["quat.to_axis_angle", { q: qa }]]))[0];
  tex($("#q"), `q = ${texQuat(q)}`, q);
  tex($("#qa"), `q^{${num(alpha(), 2)}} = ${texQuat(qa)}`, qa);
  tex($("#qa-angle"), `\\theta = ${num(a.angle_deg, 2)}^\\circ,\\quad q^{\\alpha}\\text{ turns } ${num(qaAngle.angle_deg, 2)}^\\circ`
    + (qaAngle.axis ? `\\text{ about } [${qaAngle.axis.map((x) => num(x, 3)).join(", ")}]` : ""), qaAngle);
  drawCircle(q, a.angle_deg / 2);
  powerView([{ label: `q^${num(alpha(), 2)}: ${num(alpha() * a.angle_deg, 1)}°`,
    cubes: [{ r: I, style: "keyframe" }, { r: q, style: "ghost" }, { r: qa }], axis: AXIS, angle_deg: alpha() * a.angle_deg }]);
}, reporter("power-status"));

function drawCircle(q, phiDeg) {
  const svg = $("#circle");
  svg.replaceChildren();
  const cx = 160, cy = 160, R = 130;
  svgEl("path", { d: `M${cx - R},${cy} A${R},${R} 0 0 1 ${cx + R},${cy}`, class: "edge" }, svg);
  svgEl("line", { x1: cx - R - 10, x2: cx + R + 10, y1: cy, y2: cy, class: "grid" }, svg);
  const phi = (phiDeg * Math.PI) / 180;
  const px = cx + R * Math.cos(phi), py = cy - R * Math.sin(phi);
  svgEl("line", { x1: cx, y1: cy, x2: px, y2: py, class: "arc" }, svg);
  svgEl("circle", { cx: px, cy: py, r: 5, class: "dot" }, svg);
  svgEl("text", { x: cx + R - 10, y: cy + 18, class: "label" }, svg).textContent = "w";
  svgEl("text", { x: cx + 6, y: 18, class: "label" }, svg).textContent = "|ĉ|";
  tex($("#phi"), `(w, |\\hat c|) = (${num(q[0])}, ${num(Math.hypot(q[1], q[2], q[3]))}),\\quad \\varphi = ${num(phiDeg, 2)}^\\circ,\\quad \\theta = 2\\varphi = ${num(2 * phiDeg, 2)}^\\circ`, phiDeg);
}

// --- cn: the long way and the short way --------------------------------
const z0 = slider("z0", () => cycles(), 0);
const z1 = slider("z1", () => cycles(), 0);
const beta = slider("beta", () => cycles());
const ALPHAS = samples(0, 1, 40);

/** Signed angle about +z of a rotation, from the server's axis-angle. */
const aboutZ = (aa) => (aa.axis ? aa.angle_deg * Math.sign(aa.axis[2] || 1) : 0);

const cycles = latest(async () => {
  const { q0, q1 } = await results({
    q0: ["quat.make_rotation", { axis: "z", angle_deg: z0() }],
    q1: ["quat.make_rotation", { axis: "z", angle_deg: z1() }],
  });
  const inv0 = (await results([["quat.inverse", { q: q0 }]]))[0];
  const t = (await results([["quat.multiply", { a: q1, b: inv0 }]]))[0];
  const tcn = (await results([["quat.cn", { q: t }]]))[0];
  // Powers of both transitions at the samples and at the slider's alpha.
  const as = [...ALPHAS, beta()];
  const pows = await results(as.flatMap((a) => [["quat.pow", { q: t, alpha: a }], ["quat.pow", { q: tcn, alpha: a }]]));
  const frames = await results(pows.map((p) => ["quat.multiply", { a: p, b: q0 }]));
  const angles = await results(frames.map((f) => ["quat.to_axis_angle", { q: f }]));
  // Unwrap the angle about z so a long way shows as more than 180°.
  const unwrap = (list) => {
    const out = [];
    list.forEach((a, i) => {
      let v = a;
      if (i) while (v - out[i - 1] > 180) v -= 360;
      if (i) while (v - out[i - 1] < -180) v += 360;
      out.push(v);
    });
    return out;
  };
  const n = ALPHAS.length;
  const longA = unwrap(angles.slice(0, 2 * n).filter((_, i) => i % 2 === 0).map(aboutZ));
  const shortA = unwrap(angles.slice(0, 2 * n).filter((_, i) => i % 2 === 1).map(aboutZ));
  linePlot($("#angle-plot"), {
    x: [0, 1], y: [-360, 360], ticks: { x: [0, 0.5, 1], y: [-360, -180, 0, 180, 360] },
    xlabel: "α", ylabel: "angle about z (°)", marker: beta(), legend: true,
    series: [
      { points: ALPHAS.map((a, i) => [a, longA[i]]), cls: "c1", label: "without cn" },
      { points: ALPHAS.map((a, i) => [a, shortA[i]]), cls: "c0", label: "with cn" },
    ],
  });
  const fLong = frames[2 * n], fShort = frames[2 * n + 1];
  const aLong = aboutZ(angles[2 * n]), aShort = aboutZ(angles[2 * n + 1]);
  drawDial(aLong, aShort);
  // The in-betweens at α = 1/8 ... 7/8 are samples 5, 10, ... 35 of the 41 above.
  const ghosts = (k) => between(8).map((_, i) => ({ r: frames[2 * 5 * (i + 1) + k], style: "ghost" }));
  const keys = [{ r: q0, style: "keyframe" }, { r: q1, style: "keyframe" }];
  // The angle turned at β: β times the transition's signed angle about z (more than 180° the long way).
  // The frame's x axis at α = 1/4, 1/2, 3/4 (samples 10, 20, 30): a fan, wide the long way, narrow the short way.
  const QUARTERS = [10, 20, 30];
  const [aaT, aaCn, ...xs] = await results([["quat.to_axis_angle", { q: t }], ["quat.to_axis_angle", { q: tcn }],
    ...[0, 1].flatMap((k) => QUARTERS.map((i) => ["quat.apply", { q: frames[2 * i + k], v: [1.7, 0, 0, 0] }]))]);
  const fan = (k) => xs.slice(3 * k, 3 * k + 3).map((v) => v.slice(0, 3));
  cyclesView([
    { label: "without cn: the long way", cubes: [...keys, ...ghosts(0), { r: fLong }], axis: [0, 0, 1], angle_deg: beta() * aboutZ(aaT), vectors: fan(0) },
    { label: "with cn: the short way", cubes: [...keys, ...ghosts(1), { r: fShort }], axis: [0, 0, 1], angle_deg: beta() * aboutZ(aaCn), vectors: fan(1) },
  ]);
  tex($("#transition"), `q_1 q_0^{-1} = ${texQuat(t)},\\quad \\operatorname{cn}(q_1 q_0^{-1}) = ${texQuat(tcn)}`, { t, cn: tcn });
  tex($("#long"), `(q_1 q_0^{-1})^{\\alpha} q_0 = ${texQuat(fLong)}`, fLong);
  tex($("#short"), `(\\operatorname{cn}(q_1 q_0^{-1}))^{\\alpha} q_0 = ${texQuat(fShort)}`, fShort);
  $("#cn-status").textContent = t[0] < 0
    ? "The transition has w < 0: without cn the power goes the long way round."
    : "The transition has w ≥ 0: cn changes nothing, both go the short way. Try q₁ more than 180° from q₀.";
}, reporter("cn-status"));

function drawDial(aLong, aShort) {
  const svg = $("#dial");
  svg.replaceChildren();
  const c = 120, R = 95;
  svgEl("circle", { cx: c, cy: c, r: R, class: "sphere" }, svg);
  const hand = (deg, cls) => {
    const r = (deg * Math.PI) / 180;
    svgEl("line", { x1: c, y1: c, x2: c + R * Math.cos(r), y2: c - R * Math.sin(r), class: cls }, svg);
  };
  hand(z0(), "grid");
  hand(aLong, "axis-x");
  hand(aShort, "axis-z");
}

let playing = null;
const play = () => {
  if (playing) return;
  let a = 0;
  playing = setInterval(() => {
    a = Math.min(1, a + 0.02);
    setSlider("beta", a.toFixed(2));
    if (a >= 1) { clearInterval(playing); playing = null; }
  }, 50);
};
$("#play").addEventListener("click", play);
$("#play-3d").addEventListener("click", play);

power();
cycles();

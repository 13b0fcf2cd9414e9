// Lesson 4: matrix lerp, Euler lerp, slerp and lerp side by side, with
// server-rendered panels and frame changes that expose Euler's dependence.
import { startLesson } from "./lesson.js";
import { results, latest } from "./api.js";
import { slider, reporter } from "./controls.js";
import { tex, texQuat, num, $ } from "./fmt.js";
import { keyframes } from "./keyframes.js";

startLesson();
const METHODS = ["matrix_lerp", "euler_xyz", "slerp", "lerp"];
const NAMES = { matrix_lerp: "matrix lerp", euler_xyz: "XYZ Euler", slerp: "slerp", lerp: "lerp" };

const frames = keyframes(() => { update(); invariance(); draw(); }, { ax0: "x", deg0: 0, ax1: "y", deg1: 160 });
const alpha = slider("alpha", () => { update(); invariance(); draw(); });
const left = slider("left", () => invariance(), 0);
const right = slider("right", () => invariance(), 0);

function cellTex(td, source, value) {
  const span = document.createElement("span");
  td.replaceChildren(span);
  tex(span, source, value, false);
}

const update = latest(async () => {
  const [r0, r1] = await frames();
  const res = await results(METHODS.map((method) => ["interpolate", { r0, r1, alpha: alpha(), method }]));
  const body = $("#methods-table").querySelector("tbody");
  body.replaceChildren();
  METHODS.forEach((m, i) => {
    const r = res[i];
    const tr = document.createElement("tr");
    tr.dataset.method = m;
    tr.dataset.value = JSON.stringify(r);
    tr.innerHTML = `<th scope="row">${NAMES[m]}</th><td class="det">${num(r.det, 4)}</td>
      <td class="orth">${num(r.orthogonality_error, 4)}</td>
      <td class="${r.is_rotation ? "good" : "bad"}">${r.is_rotation ? "yes" : "no"}</td><td class="q"></td>`;
    if (r.quat) cellTex(tr.querySelector(".q"), texQuat(r.quat), r.quat);
    else tr.querySelector(".q").textContent = "— (not a rotation)";
    body.appendChild(tr);
  });
  $("#panels-status").textContent = "";
}, reporter("panels-status"));

const draw = latest(async () => {
  const [r0, r1] = await frames();
  const res = await fetch("/api/v1/render/interpolation", {
    method: "POST", headers: { "Content-Type": "application/json" },
    body: JSON.stringify({ r0, r1, alpha: alpha(), methods: METHODS, width: 960, height: 240 }),
  });
  if (!res.ok) throw new Error(`the server could not draw the panels (${res.status})`);
  // Drawn on a canvas from the fetched bytes, so no blob: image URL is
  // needed (the Content-Security-Policy allows images from 'self' only).
  const bitmap = await createImageBitmap(await res.blob());
  const canvas = $("#panels");
  canvas.getContext("2d").drawImage(bitmap, 0, 0, canvas.width, canvas.height);
  canvas.dataset.alpha = String(alpha());
}, reporter("panels-status"));

const invariance = latest(async () => {
  const [r0, r1] = await frames();
  const [L, R] = await results([
    ["quat.make_rotation", { axis: "y", angle_deg: left() }],
    ["quat.make_rotation", { axis: "x", angle_deg: right() }],
  ]);
  const a = alpha();
  const ops = METHODS.filter((m) => m !== "matrix_lerp").flatMap((method) => [
    ["interpolate", { r0, r1, alpha: a, method }],
    ["interpolate", { r0, r1, alpha: a, method, left: L, right: R }],
  ]);
  const res = await results(ops);
  const methods = METHODS.filter((m) => m !== "matrix_lerp");
  const base = methods.map((_, k) => res[2 * k].quat);
  const changed = methods.map((_, k) => res[2 * k + 1].quat);
  // How far the answer moved: the angle of (changed · unchanged⁻¹).
  const invs = await results(base.map((q) => ["quat.inverse", { q }]));
  const rel = await results(changed.map((q, k) => ["quat.multiply", { a: q, b: invs[k] }]));
  const aas = await results(rel.map((q) => ["quat.to_axis_angle", { q }]));
  const body = $("#invariance-table").querySelector("tbody");
  body.replaceChildren();
  methods.forEach((m, k) => {
    const deg = Math.min(aas[k].angle_deg, 360 - aas[k].angle_deg); // q and −q: one rotation
    const tr = document.createElement("tr");
    tr.dataset.method = m;
    tr.dataset.value = JSON.stringify({ base: base[k], changed: changed[k], moved_deg: deg });
    tr.innerHTML = `<th scope="row">${NAMES[m]}</th><td class="q0"></td><td class="q1"></td>
      <td class="moved ${deg > 1e-6 ? "bad" : "good"}">${num(deg, 3)}°</td>`;
    cellTex(tr.querySelector(".q0"), texQuat(base[k]), base[k]);
    cellTex(tr.querySelector(".q1"), texQuat(changed[k]), changed[k]);
    body.appendChild(tr);
  });
  $("#invariance-status").textContent = left() === 0 && right() === 0
    ? "Move a frame-change slider: Euler's answer moves, slerp's and lerp's stay put."
    : "";
}, reporter("invariance-status"));

update();
draw();
invariance();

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
  const [L, S] = await results([
    ["quat.make_rotation", { axis: "y", angle_deg: left() }],
    ["quat.make_rotation", { axis: "x", angle_deg: right() }],
  ]);
  const a = alpha();
  // Each change on its own: none, the world frame by L, the object frame by S.
  const methods = METHODS.filter((m) => m !== "matrix_lerp");
  const res = await results(methods.flatMap((method) => [
    ["interpolate", { r0, r1, alpha: a, method }],
    ["interpolate", { r0, r1, alpha: a, method, left: L }],
    ["interpolate", { r0, r1, alpha: a, method, right: S }],
  ]));
  const base = methods.map((_, k) => res[3 * k].quat);
  const withL = methods.map((_, k) => res[3 * k + 1].quat);
  const withS = methods.map((_, k) => res[3 * k + 2].quat);
  // How far an answer moved: the angle of (changed · unchanged⁻¹), q and −q being one rotation.
  const invs = await results(base.map((q) => ["quat.inverse", { q }]));
  const rel = await results([...withL, ...withS].map((q, k) => ["quat.multiply", { a: q, b: invs[k % methods.length] }]));
  const aas = await results(rel.map((q) => ["quat.to_axis_angle", { q }]));
  const moved = aas.map((aa) => Math.min(aa.angle_deg, 360 - aa.angle_deg));
  const body = $("#invariance-table").querySelector("tbody");
  body.replaceChildren();
  methods.forEach((m, k) => {
    const [dl, ds] = [moved[k], moved[methods.length + k]];
    const tr = document.createElement("tr");
    tr.dataset.method = m;
    tr.dataset.value = JSON.stringify({ base: base[k], left: withL[k], right: withS[k], moved_left_deg: dl, moved_right_deg: ds });
    tr.innerHTML = `<th scope="row">${NAMES[m]}</th><td class="q0"></td><td class="ql"></td>
      <td class="moved-left ${dl > 1e-6 ? "bad" : "good"}">${num(dl, 3)}°</td><td class="qs"></td>
      <td class="moved-right ${ds > 1e-6 ? "bad" : "good"}">${num(ds, 3)}°</td>`;
    cellTex(tr.querySelector(".q0"), texQuat(base[k]), base[k]);
    cellTex(tr.querySelector(".ql"), texQuat(withL[k]), withL[k]);
    cellTex(tr.querySelector(".qs"), texQuat(withS[k]), withS[k]);
    body.appendChild(tr);
  });
  $("#invariance-status").textContent = left() === 0 && right() === 0
    ? "Move a frame-change slider: Euler's answer moves, slerp's and lerp's stay put."
    : "";
}, reporter("invariance-status"));

update();
draw();
invariance();

// Lesson 3: complex numbers turn the plane, the unit table, and each unit as a
// quarter turn of 4D space in two planes at once.
import { startLesson } from "./lesson.js";
import { results, latest } from "./api.js";
import { slider, select, setSlider, reporter } from "./controls.js";
import { tex, texQuat, num, $ } from "./fmt.js";
import { planePlot } from "./plane.js";
import { getStr, setState } from "./state.js";

startLesson();

const UNITS = { 1: [1, 0, 0, 0], i: [0, 1, 0, 0], j: [0, 0, 1, 0], k: [0, 0, 0, 1] };
const NAMES = Object.keys(UNITS);

/** Name a product of units ("−k") from the server's numbers. */
function unitName(q) {
  const idx = q.findIndex((x) => Math.abs(x) > 0.5);
  return `${q[idx] < 0 ? "−" : ""}${NAMES[idx]}`;
}

async function buildTable() {
  const ops = [];
  for (const r of NAMES) for (const c of NAMES) ops.push(["quat.multiply", { a: UNITS[r], b: UNITS[c] }]);
  const products = await results(ops);
  const body = document.querySelector("#units-table tbody");
  NAMES.forEach((r, ri) => {
    const tr = document.createElement("tr");
    tr.innerHTML = `<th scope="row">${r}</th>`;
    NAMES.forEach((c, ci) => {
      const q = products[ri * 4 + ci];
      const td = document.createElement("td");
      const b = document.createElement("button");
      b.type = "button";
      b.textContent = unitName(q);
      b.dataset.row = r;
      b.dataset.col = c;
      b.dataset.value = JSON.stringify(q);
      b.setAttribute("aria-label", `${r} times ${c} is ${unitName(q)}`);
      b.addEventListener("click", () => pick(r, c));
      td.appendChild(b);
      tr.appendChild(td);
    });
    body.appendChild(tr);
  });
  const [r, c] = getStr("cell", "i,j").split(",");
  pick(NAMES.includes(r) ? r : "i", NAMES.includes(c) ? c : "j", false);
}

function pick(r, c, write = true) {
  for (const td of document.querySelectorAll("#units-table td")) {
    const b = td.firstChild;
    td.classList.toggle("picked", b.dataset.row === r && b.dataset.col === c);
  }
  const b = document.querySelector(`#units-table button[data-row="${r}"][data-col="${c}"]`);
  const q = JSON.parse(b.dataset.value);
  const other = document.querySelector(`#units-table button[data-row="${c}"][data-col="${r}"]`);
  tex($("#cell-formula"),
    `${r}\\,${c} = ${texQuat(UNITS[r], 0)}${texQuat(UNITS[c], 0)} = ${texQuat(q, 0)} = ${unitName(q).replace("−", "-")}` +
    `\\qquad ${c}\\,${r} = ${other.textContent.replace("−", "-")}`, q);
  if (write) setState({ cell: `${r},${c}` });
}

latest(buildTable, reporter("table-status"))();

// --- complex numbers turn the plane -----------------------------------------
// a + bi is the quaternion [a, b, 0, 0]: the server's quat.multiply is complex multiplication there.
const P = [2, 1, 0, 0];
const phi = slider("phi", () => turnPlane(), 0);
$("#phi-i").addEventListener("click", () => setSlider("phi", 90));

const complexFmt = (q) => `${num(q[0], 3)} ${q[1] < 0 ? "-" : "+"} ${num(Math.abs(q[1]), 3)}\\,i`;

const turnPlane = latest(async () => {
  const f = phi();
  // z = cos φ + i sin φ, as [cos φ, sin φ, 0, 0]: the half-angle form of a turn by 2φ about x.
  const [zq] = await results([["quat.make_rotation", { axis: "x", angle_deg: 2 * f }]]);
  const [zp, np] = await results([["quat.multiply", { a: zq, b: P }], ["quat.norm", { q: P }]]);
  tex($("#complex-values"), `z = ${complexFmt(zq)},\\quad p = ${complexFmt(P)},\\quad z\\,p = ${complexFmt(zp)}`, { z: zq, zp });
  planePlot($("#complex-plot"), [{ xy: P, cls: "c0" }, { xy: zp, cls: "c1" }], np);
  $("#complex-status").textContent = "";
}, reporter("complex-status"));
turnPlane();

// --- each unit a quarter turn of 4D space ----------------------------------------
const Q = [1, 0.5, -1, 1.5];
const unit = select("unit", () => quarter());
// The two planes a unit turns: (1, u) and the other two units, in the order u maps the first to the second.
const PLANES = { i: [[0, 1], [2, 3]], j: [[0, 2], [3, 1]], k: [[0, 3], [1, 2]] };
const LABEL = ["1", "i", "j", "k"];

const quarter = latest(async () => {
  const u = unit();
  const uq = UNITS[u];
  const [up] = await results([["quat.multiply", { a: uq, b: Q }]]);
  const [uup, pbar] = await results([["quat.multiply", { a: uq, b: up }], ["quat.conjugate", { q: Q }]]);
  const [u4p, nq, nup, dot] = await results([
    ["quat.multiply", { a: uq, b: (await results([["quat.multiply", { a: uq, b: uup }]]))[0] }],
    ["quat.norm", { q: Q }], ["quat.norm", { q: up }], ["quat.multiply", { a: pbar, b: up }]]);
  // p·(up) is the scalar part of p̄ (up).
  tex($("#quarter-values"),
    `\\begin{gathered}p = ${texQuat(Q)},\\  ${u}\\,p = ${texQuat(up)},\\  ${u}^2 p = ${texQuat(uup)},\\  ${u}^4 p = ${texQuat(u4p)}` +
    `\\\\ |p| = ${num(nq)},\\quad |${u}\\,p| = ${num(nup)},\\quad p\\cdot(${u}\\,p) = ${num(dot[0])}\\end{gathered}`,
    { up, uup, u4p, norm: [nq, nup], dot: dot[0] });
  const [a, b] = PLANES[u];
  const pick = (q, [m, n]) => [q[m], q[n]];
  planePlot($("#plane-1u"), [{ xy: pick(Q, a), cls: "c0" }, { xy: pick(up, a), cls: "c1" }], Math.hypot(...pick(Q, a)));
  planePlot($("#plane-rest"), [{ xy: pick(Q, b), cls: "c0" }, { xy: pick(up, b), cls: "c1" }], Math.hypot(...pick(Q, b)));
  $("#plane-caption").textContent = `Left: the plane of 1 and ${u} (${LABEL[a[0]]} across, ${LABEL[a[1]]} up). ` +
    `Right: the plane of ${LABEL[b[0]]} and ${LABEL[b[1]]} (${LABEL[b[0]]} across, ${LABEL[b[1]]} up). ` +
    `Blue is p, orange ${u} p: a quarter turn counter-clockwise in both.`;
  $("#quarter-status").textContent = "";
}, reporter("quarter-status"));
quarter();

// Lesson 3: the unit table and composing two rotations in both orders.
import { startLesson } from "./lesson.js";
import { results, latest } from "./api.js";
import { slider, select, reporter } from "./controls.js";
import { tex, texQuat, texCol, num, $ } from "./fmt.js";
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

// Lesson 12: the book's operations as Python calls and REST calls, with the
// server's results beside them and copyable examples.
import { startLesson } from "./lesson.js";
import { post, latest } from "./api.js";
import { parseNumbers } from "./exercise.js";
import { getStr, setState } from "./state.js";
import { list, tex, texRow, $ } from "./fmt.js";

startLesson();

// One row per operation: the course's C++, quat_core's Python, the REST op and its body.
const ROWS = [
  { cpp: "q1 * q2", py: "quat.multiply(q1, q2)", op: "quat.multiply", args: (v) => ({ a: v.q1, b: v.q2 }) },
  { cpp: "inv(q1)", py: "quat.inverse(q1)", op: "quat.inverse", args: (v) => ({ q: v.q1 }) },
  { cpp: "q1 * c", py: "quat.apply(q1, c)", op: "quat.apply", args: (v) => ({ q: v.q1, v: v.c }) },
  { cpp: "Quat::makeXRotation(90)", py: "quat.make_x_rotation(90)", op: "quat.make_rotation", args: () => ({ axis: "x", angle_deg: 90 }) },
  { cpp: "cn(q1)", py: "quat.cn(q1)", op: "quat.cn", args: (v) => ({ q: v.q1 }) },
  { cpp: "pow(q1, alpha)", py: "quat.pow(q1, alpha)", op: "quat.pow", args: (v) => ({ q: v.q1, alpha: v.alpha }) },
  { cpp: "slerp(q1, q2, alpha)", py: "quat.slerp(q1, q2, alpha)", op: "quat.slerp", args: (v) => ({ q0: v.q1, q1: v.q2, alpha: v.alpha }) },
];

const FIELDS = { q1: 4, q2: 4, c: 4, alpha: 1 };
const CURL_ROWS = ["quat.multiply", "quat.slerp"];

function readInputs() {
  const v = {};
  const problems = [];
  for (const [k, n] of Object.entries(FIELDS)) {
    const el = $(`#in-${k}`);
    const nums = parseNumbers(el.value);
    if (nums.length !== n) problems.push(`${k} needs ${n} number${n > 1 ? "s" : ""}`);
    v[k] = n === 1 ? nums[0] : nums;
  }
  return { v, problems };
}

const fmtPy = (x) => (Array.isArray(x) ? `(${x.join(", ")})` : String(x));

const run = latest(async () => {
  const { v, problems } = readInputs();
  const status = $("#code-status");
  status.classList.remove("error");
  if (problems.length) {
    status.textContent = problems.join("; ");
    status.classList.add("error");
    return;
  }
  setState(Object.fromEntries(Object.keys(FIELDS).map((k) => [k, $(`#in-${k}`).value])));
  // Raw /batch: one bad op (pow of a non-unit q1, say) must not hide the others.
  const reply = await post("/batch", { ops: ROWS.map((r) => ({ op: r.op, args: r.args(v) })) });
  const body = $("#code-table").querySelector("tbody");
  body.replaceChildren();
  ROWS.forEach((r, i) => {
    const res = reply.results[i];
    const tr = document.createElement("tr");
    tr.dataset.op = r.op;
    tr.innerHTML = `<td><code></code></td><td><code></code></td><td class="result"></td>`;
    tr.children[0].firstChild.textContent = r.cpp;
    tr.children[1].firstChild.textContent = r.py;
    const cell = tr.children[2];
    if (res.error) {
      cell.textContent = `${res.error.type}: ${res.error.msg}`;
      cell.classList.add("bad");
    } else {
      cell.textContent = list(res.result, 6);
      cell.dataset.value = JSON.stringify(res.result);
    }
    body.appendChild(tr);
  });
  status.textContent = "";
  const host = location.origin;
  $("#python-code").firstChild.textContent = [
    "from quat_core import quat",
    "",
    `q1 = ${fmtPy(v.q1)}`,
    `q2 = ${fmtPy(v.q2)}`,
    `c = ${fmtPy(v.c)}      # a point: the last coordinate is 1`,
    `alpha = ${v.alpha}`,
    "",
    ...ROWS.map((r) => `print(${r.py})`),
  ].join("\n");
  // Two single calls (the product, and slerp built on it), then every row in one request.
  $("#curl-code").firstChild.textContent = ROWS.filter((r) => CURL_ROWS.includes(r.op)).map((r) =>
    `curl -s -X POST ${host}/api/v1/${r.op.replace(".", "/")} \\\n  -H 'Content-Type: application/json' \\\n  -d '${JSON.stringify(r.args(v))}'`,
  ).join("\n\n") + "\n\n# all of them in one request\n" +
    `curl -s -X POST ${host}/api/v1/batch \\\n  -H 'Content-Type: application/json' \\\n  -d '${JSON.stringify({ ops: ROWS.map((r) => ({ op: r.op, args: r.args(v) })) })}'`;
  await ends(v);
}, (e) => { $("#code-status").textContent = e.message; });

/** slerp's start and finish, by the server, for the inputs of step 1: q1 at 0, ±q2 at 1. */
async function ends(v) {
  const reply = await post("/batch", { ops: [0, 1].map((alpha) => ({ op: "quat.slerp", args: { q0: v.q1, q1: v.q2, alpha } })) });
  const el = $("#ends-value");
  const bad = reply.results.find((r) => r.error);
  if (bad) {
    el.textContent = `slerp: ${bad.error.type}: ${bad.error.msg}`;
    delete el.dataset.value;
    return;
  }
  const [start, finish] = reply.results.map((r) => r.result);
  const negated = finish.some((x, i) => Math.abs(x + v.q2[i]) < Math.abs(x - v.q2[i]) - 1e-12);
  tex(el, `\\begin{aligned}\\operatorname{slerp}(q_1, q_2, 0) &= ${texRow(start)} = q_1\\\\ \\operatorname{slerp}(q_1, q_2, 1) &= ${texRow(finish)} = ${negated ? "-" : ""}q_2\\end{aligned}`,
    { start, finish, negated });
}

// The student's own pow and slerp, graded by the server: the functions are named
// and called as the suites' inputs name them, as quatlab check calls them too.
$("#grade-code").firstChild.textContent = `import json, urllib.request

import quaternion  # your quaternion.py: pow(q, alpha), slerp(q0, q1, alpha)

BASE = "${location.origin}/api/v1"
SEED, N = 2024, 10


def call(path, body=None):  # GET, or POST with a JSON body
    data = None if body is None else json.dumps(body).encode()
    request = urllib.request.Request(BASE + path, data=data,
                                     headers={"Content-Type": "application/json"})
    return json.load(urllib.request.urlopen(request))


for suite in ("pow", "slerp"):
    mine = getattr(quaternion, suite)
    cases = call(f"/grade/{suite}/cases?seed={SEED}&n={N}")["cases"]
    answers = [{"id": c["id"], "output": list(mine(**c["input"]))} for c in cases]
    report = call(f"/grade/{suite}", {"seed": SEED, "n": N, "answers": answers})
    print(suite, report["score"], "/", report["max_score"])
    for case in report["cases"]:
        if not case["passed"]:
            print("  ", case["id"], case["message"])`;

for (const b of document.querySelectorAll("button.copy")) {
  b.addEventListener("click", async () => {
    const text = $(`#${b.dataset.copy}`).textContent;
    const say = $("#copy-status");
    try {
      await navigator.clipboard.writeText(text);
      say.textContent = "Copied.";
    } catch {
      // No clipboard permission (a plain http page, or a locked-down browser):
      // select the text so Ctrl+C copies it.
      const range = document.createRange();
      range.selectNodeContents($(`#${b.dataset.copy}`));
      const sel = getSelection();
      sel.removeAllRanges();
      sel.addRange(range);
      say.textContent = "Selected: press Ctrl+C (⌘C) to copy.";
    }
  });
}

for (const k of Object.keys(FIELDS)) {
  const el = $(`#in-${k}`);
  el.value = getStr(k, el.value);
  el.addEventListener("change", () => run());
}
$("#run").addEventListener("click", () => run());
run();

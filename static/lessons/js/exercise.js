// Graded exercises, each with a tutor. Each <div class="exercise"
// data-suite="pow" data-shape="quat" data-formula="power"> gets one seeded
// case from the grading API, a field for the answer, and the grader's own
// feedback. After a wrong answer the grader's hint for that mistake comes
// with a link to the step that holds the formula (data-formula: its id);
// after three wrong tries, or on "Show me", the worked solution with its
// intermediate values. The seed lives in the URL (ex-<suite>=S), so "new
// question" is bookmarkable too; progress is kept in localStorage.
import { get, post, results } from "./api.js";
import { getNum, setState } from "./state.js";
import { $, $$, tex, texNum, texRow, texRbt, texMatrix } from "./fmt.js";
import { SOLUTIONS } from "./solutions.js";

export const PROGRESS_KEY = "quatlab.lessons.progress";

/** {slug: {suite: {solved: [seed, ...], tried: n}}}: each question (seed)
 *  counts once however often its right answer is checked. */
export function loadProgress() {
  try {
    const p = JSON.parse(localStorage.getItem(PROGRESS_KEY) || "{}");
    return p && typeof p === "object" ? p : {};
  } catch {
    return {};
  }
}

function suiteProgress(p, slug, suite) {
  const s = (p[slug] || {})[suite] || {};
  return { solved: Array.isArray(s.solved) ? s.solved : [], tried: Number(s.tried) || 0 };
}

/** The keys a lesson's status counts: its suites, and each concept check
 *  ("concept:<id>") the lesson page registered when it was opened. */
function items(progress, slug, suites) {
  const concepts = Object.keys(progress[slug] || {}).filter((k) => k.startsWith("concept:"));
  return [...suites, ...concepts];
}

/** "done" (every exercise and concept check solved once), "tried" or "not started", for a lesson. */
export function lessonStatus(progress, slug, suites) {
  const each = items(progress, slug, suites).map((key) => suiteProgress(progress, slug, key));
  if (each.length && each.every((s) => s.solved.length)) return "done";
  return each.some((s) => s.tried) ? "tried" : "not started";
}

function store(slug, key, change) {
  const p = loadProgress();
  const s = suiteProgress(p, slug, key);
  change(s);
  p[slug] = { ...(p[slug] || {}), [key]: s };
  localStorage.setItem(PROGRESS_KEY, JSON.stringify(p));
  return s;
}

/** One try at an item (an exercise's suite, or "concept:<id>"): `token` (the
 *  question's seed, the concept's choice) is counted solved once when passed. */
export function recordTry(slug, key, token, passed) {
  return store(slug, key, (s) => {
    if (passed && !s.solved.includes(token)) s.solved.push(token);
    s.tried += 1;
  });
}

/** An item the lesson holds, known to the index before it is tried. */
export function registerItem(slug, key) {
  if (!((loadProgress()[slug] || {})[key])) store(slug, key, () => {});
}

const ROWS = ["row 1", "row 2", "row 3", "row 4"];

// What an answer looks like, per shape: the fields to fill and how to
// turn their text into the JSON output the grader reads.
const SHAPES = {
  number: { fields: [["value", 1]], build: (f) => f.value[0] },
  vec3: { fields: [["vector", 3]], build: (f) => f.vector },
  vec4: { fields: [["[x, y, z, w]", 4]], build: (f) => f["[x, y, z, w]"] },
  quat: { fields: [["[w, x, y, z]", 4]], build: (f) => f["[w, x, y, z]"] },
  rbt: { fields: [["t = [x, y, z]", 3], ["r = [w, x, y, z]", 4]],
    build: (f) => ({ t: f["t = [x, y, z]"], r: f["r = [w, x, y, z]"] }) },
  // Sixteen numbers are graded in stages, a row at a time (see checkRows).
  matrix4: { fields: ROWS.map((r) => [r, 4]), build: (f) => ROWS.map((r) => f[r]), rows: true },
};

const NUMBER = /[-+]?(?:\d+\.?\d*|\.\d+)(?:e[-+]?\d+)?/gi;

export function parseNumbers(s) {
  return (s.match(NUMBER) || []).map(Number);
}

const isVector = (v) => Array.isArray(v) && v.every((x) => typeof x === "number");

// A case's input as a student reads it: [a, b, c] for a vector, [[..], [..]]
// for a matrix, "t = [..], r = [..]" for a rigid body transform (the same
// names as the answer fields), "width = 640, height = 480" for a viewport,
// a bare word for a string (the axis z, not "z"); JSON only for anything else.
function show(value) {
  if (typeof value === "string") return value;
  if (typeof value === "number") return String(+value.toPrecision(6));
  if (isVector(value)) return `[${value.map((x) => +x.toPrecision(6)).join(", ")}]`;
  if (Array.isArray(value) && value.length && value.every(isVector)) {
    return `[${value.map(show).join(", ")}]`;
  }
  if (value && typeof value === "object" && !Array.isArray(value)
      && Object.values(value).every((v) => isVector(v) || typeof v === "number")) {
    return Object.entries(value).map(([k, v]) => `${k} = ${show(v)}`).join(", ");
  }
  return JSON.stringify(value, (k, v) => (typeof v === "number" ? +v.toPrecision(6) : v));
}

function randomSeed() {
  return Math.floor(Math.random() * 2 ** 31);
}

function mountOne(el, slug, idx) {
  const suite = el.dataset.suite;
  const shape = SHAPES[el.dataset.shape || "quat"];
  const compare = el.dataset.compare || "exact";
  // Hand-typed answers carry a few decimals, so the grader's 1e-6 default is too strict.
  const atol = Number(el.dataset.atol || "1e-3");
  // An RBT suite asked and answered as 4×4 matrices (lesson 1 comes before quaternions).
  const asMatrix = el.dataset.as === "matrix";
  // The names the lesson uses for the case's inputs ("a:E" shows the input a as E).
  const names = Object.fromEntries((el.dataset.names || "").split(",").filter(Boolean).map((p) => p.split(":")));
  const key = `ex-${suite}`;
  el.insertAdjacentHTML("beforeend", `
    <dl class="case-input"></dl>
    <form class="answer" novalidate>
      ${shape.fields.map(([label, n], k) => `
        <label>${label} <input type="text" name="f${k}" autocomplete="off" spellcheck="false"
          inputmode="decimal" aria-label="answer ${label}" placeholder="${n} number${n > 1 ? "s" : ""}"></label>`).join("")}
      <button type="submit" class="check">Check</button>
      <button type="button" class="show-me">Show me</button>
      <button type="button" class="new-question">New question</button>
    </form>
    <p class="feedback" role="status" aria-live="polite"></p>
    <p class="tutor-link" hidden></p>
    <div class="solution" data-testid="solution" role="region" aria-label="worked solution" tabindex="0" hidden></div>
    <p class="meta">graded by the suite <code>${suite}</code> (compare <code>${asMatrix ? "each entry of the matrix" : compare}</code>); each number may be off by up to <code>${atol}</code>;
      question <code class="seed"></code> — <span class="progress"></span></p>`);
  const form = $("form", el);
  const feedback = $(".feedback", el);
  let current = null;
  let seed = getNum(key, null, 0, 2 ** 53);
  if (seed === null) seed = (hashSlug(slug) + idx) % 1000;

  const tutorLink = $(".tutor-link", el);
  const solution = $(".solution", el);
  let wrongTries = 0; // on this question
  let shown = false; // the worked solution of this question is on screen
  let reference = null; // the grader's expected answer to this question, as the fields hold it

  const progress = () => {
    const p = suiteProgress(loadProgress(), slug, suite);
    $(".progress", el).textContent = p.tried
      ? `solved ${p.solved.length} question${p.solved.length === 1 ? "" : "s"} in ${p.tried} tr${p.tried === 1 ? "y" : "ies"}`
      : "not tried yet";
  };

  async function load() {
    el.dataset.ready = "0";
    feedback.textContent = "";
    feedback.className = "feedback";
    tutorLink.hidden = true;
    solution.hidden = true;
    solution.replaceChildren();
    wrongTries = 0;
    shown = false;
    reference = null;
    try {
      const data = await get(`/grade/${suite}/cases?seed=${seed}&n=1`);
      current = data.cases[0];
      let input = current.input;
      if (asMatrix) {
        const ms = await results(Object.values(input).map((a) => ["rbt.to_matrix", { a }]));
        input = Object.fromEntries(Object.keys(input).map((k, i) => [k, ms[i]]));
      }
      el.dataset.case = JSON.stringify(current);
      el.dataset.shown = JSON.stringify(input);
      el.dataset.seed = String(seed);
      $(".seed", el).textContent = String(seed);
      $(".case-input", el).innerHTML = Object.entries(input)
        .map(([k, v]) => `<dt>${escapeHtml(names[k] || k)}</dt><dd>${showHtml(v)}</dd>`).join("");
      for (const input of $$("input", form)) input.value = "";
      el.dataset.ready = "1";
    } catch (e) {
      feedback.textContent = `Could not load a question: ${e.message}`;
      feedback.className = "feedback error";
    }
  }

  async function showSolution(why) {
    if (shown || !current) return;
    shown = true;
    let rows;
    try {
      const recipe = SOLUTIONS[asMatrix ? `${suite}_matrix` : suite];
      rows = recipe ? await recipe(current.input) : await answerOnly();
    } catch (e) {
      shown = false;
      feedback.textContent = `Could not work out the solution: ${e.message}`;
      feedback.className = "feedback error";
      return;
    }
    solution.replaceChildren();
    const h = document.createElement("h4");
    h.textContent = `Worked solution (${why})`;
    solution.append(h);
    for (const [label, v] of rows) {
      const row = document.createElement("div");
      row.className = "value";
      tex(row, `${label} = ${texValue(v)}`, v);
      solution.append(row);
    }
    const last = rows[rows.length - 1][1];
    const copy = document.createElement("p");
    copy.className = "caption";
    copy.textContent = `As an answer: ${answerText(last)} (a question whose solution you saw is not counted as solved; try a new one).`;
    solution.append(copy);
    solution.hidden = false;
    el.dataset.solution = "1";
  }

  /** A suite without a worked recipe still gets the grader's expected answer. */
  async function answerOnly() {
    return [["\\text{the answer}", await expectedAnswer()]];
  }

  /** The grader's reference answer (an unanswered case tells it), as a matrix where the exercise asks one. */
  async function expectedAnswer() {
    if (reference) return reference;
    const res = await post(`/grade/${suite}`, { seed, n: 1, answers: [{ id: current.id, output: null }] });
    const e = res.cases[0].expected;
    reference = asMatrix ? (await results([["rbt.to_matrix", { a: e }]]))[0] : e;
    return reference;
  }

  /** A matrix answer, a row at a time: the rows typed so far against the reference. Returns
   *  null when all four rows are right, else the verdict on the first row that is not (or
   *  on what is still missing). The numbers compared are the server's. */
  async function checkRows(rows) {
    const typed = rows.findIndex((r) => r.length === 0);
    const upto = typed < 0 ? 4 : typed;
    if (upto === 0) return { stage: true, text: "Type row 1 (four numbers) and check it; then row 2, and so on." };
    const ref = await expectedAnswer();
    for (let k = 0; k < upto; k++) {
      const off = Math.max(...rows[k].map((x, j) => Math.abs(x - ref[k][j])));
      if (off <= atol) continue;
      const before = k ? `${k === 1 ? "Row 1 is" : `Rows 1–${k} are`} right, but row` : "Row";
      return { stage: false, text: `${before} ${k + 1} is not right (a number is off by up to ${+off.toPrecision(3)}).${rowHint(rows[k], k, ref)}` };
    }
    if (upto < 4) {
      return { stage: true, text: `${upto === 1 ? "Row 1 is" : `Rows 1–${upto} are`} right. Now row ${upto + 1}.` };
    }
    return null;
  }

  /** The usual slips in a row, found by comparing it with other parts of the reference. */
  function rowHint(row, k, ref) {
    const near = (a, b) => a.every((x, j) => Math.abs(x - b[j]) <= atol);
    const column = [0, 1, 2].map((j) => ref[j][k]);
    if (k < 3 && near(row.slice(0, 3), column) && !near(column, ref[k].slice(0, 3))) {
      return asMatrix
        ? " Its first three numbers are a row of R: the inverse rotation is the transpose Rᵗ (rows and columns swapped)."
        : " These are the numbers of column " + (k + 1) + ": rows and columns are swapped (QuatLab matrices are row-major, m[row][col], for column vectors).";
    }
    if (asMatrix && k < 3 && near(row.slice(0, 3), ref[k].slice(0, 3))) {
      const e = JSON.parse(el.dataset.shown);
      const t = Object.values(e)[0].map((r) => r[3]);
      if (Math.abs(row[3] + t[k]) <= atol) return " The rotation part is right; the translation is not −t but −Rᵗt.";
    }
    return "";
  }

  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    const values = {};
    let problem = null;
    shape.fields.forEach(([label, n], k) => {
      const nums = parseNumbers(form.elements[`f${k}`].value);
      const later = shape.rows && nums.length === 0; // a row not typed yet: checked in stages
      if (nums.length !== n && !later) problem = `“${label}” needs ${n} number${n > 1 ? "s" : ""}, you gave ${nums.length}.`;
      values[label] = nums;
    });
    if (problem) {
      feedback.textContent = problem;
      feedback.className = "feedback wrong";
      return;
    }
    const output = shape.build(values);
    try {
      if (shape.rows) {
        const stage = await checkRows(output);
        if (stage && stage.stage) {
          feedback.textContent = stage.text;
          feedback.className = "feedback";
          return;
        }
        if (stage || asMatrix) { // a wrong row; or all four right where the reference is the grade
          await verdict(!stage, stage ? `Not yet: ${stage.text}` : "Right! All four rows match the grader's answer.");
          return;
        }
      }
      const res = await post(`/grade/${suite}`, { seed, n: 1, compare, atol, rtol: 0, answers: [{ id: current.id, output }] });
      const c = res.cases[0];
      // The grader says "correct" on a pass: "Right!" already says it.
      const extra = c.message && c.message.toLowerCase() !== "correct" ? ` ${c.message}` : "";
      await verdict(c.passed, c.passed ? `Right!${extra}` : `Not yet: ${c.message || "that is not the answer"}`);
    } catch (e) {
      feedback.textContent = `Could not grade: ${e.message}`;
      feedback.className = "feedback error";
    }
  });
  /** Show a verdict, count the try, and after a third wrong one the worked solution. */
  async function verdict(passed, text) {
    feedback.textContent = text;
    feedback.className = `feedback ${passed ? "right" : "wrong"}`;
    el.dataset.passed = passed ? "1" : "0";
    recordTry(slug, suite, seed, passed && !shown);
    progress();
    tutorLink.hidden = passed;
    if (!passed) {
      wrongTries += 1;
      el.dataset.wrongTries = String(wrongTries);
      if (wrongTries >= 3) await showSolution("after three tries");
    }
  }

  $(".show-me", el).addEventListener("click", () => showSolution("you asked"));
  $(".new-question", el).addEventListener("click", () => {
    seed = randomSeed();
    setState({ [key]: seed });
    delete el.dataset.passed;
    delete el.dataset.solution;
    load();
  });
  // The step that holds the formula, as a link the lesson's pager follows.
  const steps = $$("main section.step");
  const at = steps.findIndex((sec) => sec.id === el.dataset.formula);
  if (at >= 0) {
    tutorLink.innerHTML = `The formula is in <a href="#step-${at + 1}">step ${at + 1}: </a>.`;
    $("a", tutorLink).insertAdjacentHTML("beforeend", steps[at].querySelector("h2").innerHTML);
  }
  progress();
  load();
}

/** A case's input value in the question: a matrix a row per line, anything else as text. */
function showHtml(v) {
  if (Array.isArray(v) && v.length > 1 && v.every(isVector) && v[0].length > 2) {
    return `<code class="matrix">${v.map((r) => escapeHtml(show(r))).join("<br>")}</code>`;
  }
  return `<code>${escapeHtml(show(v))}</code>`;
}

function texValue(v) {
  if (typeof v === "number") return texNum(v, 4);
  if (isVector(v)) return texRow(v, 4);
  if (Array.isArray(v) && v.every(isVector)) return v[0].length > 2 ? texMatrix(v, 4) : v.map((p) => texRow(p, 4)).join(",\ ");
  return texRbt(v, 4);
}

/** The answer as it is typed into the fields. */
function answerText(v) {
  const r = (x) => +x.toPrecision(6);
  if (v && v.t) return `t = [${v.t.map(r).join(", ")}], r = [${v.r.map(r).join(", ")}]`;
  return `[${v.flat().map(r).join(", ")}]`;
}

function hashSlug(s) {
  let h = 7;
  for (const ch of s) h = (h * 31 + ch.charCodeAt(0)) % 100003;
  return h;
}

function escapeHtml(s) {
  return s.replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" })[c]);
}

export function mountExercises(slug) {
  $$(".exercise[data-suite]").forEach((el, i) => mountOne(el, slug, i));
}

// Graded exercises. Each <div class="exercise" data-suite="pow"
// data-shape="quat"> gets one seeded case from the grading API, a field
// for the answer, and the grader's own feedback. The seed lives in the
// URL (ex-<suite>=S), so "new question" is bookmarkable too; progress is
// kept in localStorage.
import { get, post } from "./api.js";
import { getNum, setState } from "./state.js";
import { $, $$ } from "./fmt.js";

export const PROGRESS_KEY = "quatlab.lessons.progress";

export function loadProgress() {
  try {
    return JSON.parse(localStorage.getItem(PROGRESS_KEY) || "{}") || {};
  } catch {
    return {};
  }
}

function saveProgress(slug, suite, passed) {
  const p = loadProgress();
  p[slug] = p[slug] || {};
  const prev = p[slug][suite] || { solved: 0, tried: 0 };
  p[slug][suite] = { solved: prev.solved + (passed ? 1 : 0), tried: prev.tried + 1 };
  localStorage.setItem(PROGRESS_KEY, JSON.stringify(p));
  return p[slug][suite];
}

// What an answer looks like, per shape: the fields to fill and how to
// turn their text into the JSON output the grader reads.
const SHAPES = {
  number: { fields: [["value", 1]], build: (f) => f.value[0] },
  vec3: { fields: [["vector", 3]], build: (f) => f.vector },
  vec4: { fields: [["[x, y, z, w]", 4]], build: (f) => f["[x, y, z, w]"] },
  quat: { fields: [["[w, x, y, z]", 4]], build: (f) => f["[w, x, y, z]"] },
  rbt: { fields: [["t = [x, y, z]", 3], ["r = [w, x, y, z]", 4]],
    build: (f) => ({ t: f["t = [x, y, z]"], r: f["r = [w, x, y, z]"] }) },
  matrix4: { fields: [["4×4, row by row", 16]],
    build: (f) => [0, 1, 2, 3].map((r) => f["4×4, row by row"].slice(4 * r, 4 * r + 4)) },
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
  const key = `ex-${suite}`;
  el.insertAdjacentHTML("beforeend", `
    <dl class="case-input"></dl>
    <form class="answer" novalidate>
      ${shape.fields.map(([label, n], k) => `
        <label>${label} <input type="text" name="f${k}" autocomplete="off" spellcheck="false"
          inputmode="decimal" aria-label="answer ${label}" placeholder="${n} number${n > 1 ? "s" : ""}"></label>`).join("")}
      <button type="submit" class="check">Check</button>
      <button type="button" class="new-question">New question</button>
    </form>
    <p class="feedback" role="status" aria-live="polite"></p>
    <p class="meta">suite <code>${suite}</code>, compare <code>${compare}</code>, tolerance <code>${atol}</code>,
      seed <code class="seed"></code> — <span class="progress"></span></p>`);
  const form = $("form", el);
  const feedback = $(".feedback", el);
  let current = null;
  let seed = getNum(key, null, 0, 2 ** 53);
  if (seed === null) seed = (hashSlug(slug) + idx) % 1000;

  const progress = () => {
    const p = (loadProgress()[slug] || {})[suite];
    $(".progress", el).textContent = p ? `solved ${p.solved} of ${p.tried} tries` : "not tried yet";
  };

  async function load() {
    el.dataset.ready = "0";
    feedback.textContent = "";
    feedback.className = "feedback";
    try {
      const data = await get(`/grade/${suite}/cases?seed=${seed}&n=1`);
      current = data.cases[0];
      el.dataset.case = JSON.stringify(current);
      el.dataset.seed = String(seed);
      $(".seed", el).textContent = String(seed);
      $(".case-input", el).innerHTML = Object.entries(current.input)
        .map(([k, v]) => `<dt>${k}</dt><dd><code>${escapeHtml(show(v))}</code></dd>`).join("");
      for (const input of $$("input", form)) input.value = "";
      el.dataset.ready = "1";
    } catch (e) {
      feedback.textContent = `Could not load a question: ${e.message}`;
      feedback.className = "feedback error";
    }
  }

  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    const values = {};
    let problem = null;
    shape.fields.forEach(([label, n], k) => {
      const nums = parseNumbers(form.elements[`f${k}`].value);
      if (nums.length !== n) problem = `“${label}” needs ${n} number${n > 1 ? "s" : ""}, you gave ${nums.length}.`;
      values[label] = nums;
    });
    if (problem) {
      feedback.textContent = problem;
      feedback.className = "feedback wrong";
      return;
    }
    const output = shape.build(values);
    try {
      const res = await post(`/grade/${suite}`, { seed, n: 1, compare, atol, rtol: 0, answers: [{ id: current.id, output }] });
      const c = res.cases[0];
      // The grader says "correct" on a pass: "Right!" already says it.
      const extra = c.message && c.message.toLowerCase() !== "correct" ? ` ${c.message}` : "";
      feedback.textContent = c.passed ? `Right!${extra}` : `Not yet: ${c.message || "that is not the answer"}`;
      feedback.className = `feedback ${c.passed ? "right" : "wrong"}`;
      el.dataset.passed = c.passed ? "1" : "0";
      saveProgress(slug, suite, c.passed);
      progress();
    } catch (e) {
      feedback.textContent = `Could not grade: ${e.message}`;
      feedback.className = "feedback error";
    }
  });
  $(".new-question", el).addEventListener("click", () => {
    seed = randomSeed();
    setState({ [key]: seed });
    delete el.dataset.passed;
    load();
  });
  progress();
  load();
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

// The frame every lesson page shares: typeset formulas, previous/next
// links, steps a presentation clicker walks through, projector mode, and
// the graded exercises. A lesson's own module calls startLesson() and then
// wires its widgets.
import { LESSONS, lessonIndex, lessonUrl } from "./catalog.js";
import { carriedQuery, getStr } from "./state.js";
import { typesetAll, scrollableByKeyboard, $$ } from "./fmt.js";
import { mountExercises } from "./exercise.js";
import { mountChecks } from "./checks.js";

function steps() {
  return $$("main section.step");
}

function currentStep() {
  const m = /^#step-(\d+)$/.exec(location.hash);
  const all = steps();
  if (location.hash === "#step-last") return all.length - 1;
  return m ? Math.min(all.length - 1, Math.max(0, Number(m[1]) - 1)) : 0;
}

function showStep(i, scroll = true) {
  const all = steps();
  if (!all.length) return; // the glossary: one page, no steps
  all.forEach((s, k) => {
    s.classList.toggle("current", k === i);
    s.setAttribute("aria-current", k === i ? "step" : "false");
  });
  const marker = document.getElementById("step-marker");
  if (marker) marker.textContent = `step ${i + 1} of ${all.length} · PageDown / PageUp (or → / ←) for the next / previous step`;
  document.body.dataset.step = String(i + 1);
  // Formulas typeset while their step was hidden (projector mode) get their width now.
  if (all[i]) for (const el of all[i].querySelectorAll(".value, .tex.display")) scrollableByKeyboard(el);
  history.replaceState(history.state, "", `${location.pathname}${location.search}#step-${i + 1}`);
  if (document.body.classList.contains("projector")) {
    refit.disconnect();
    refit.observe(all[i]);
  }
  fitStep();
  if (scroll && all[i]) all[i].scrollIntoView({ block: "start" });
}

/** Projector mode: a clicker cannot scroll, so a step taller than the screen is set in two
 *  columns and, if it still is, scaled down (CSS zoom) until it fits; back when it shrinks. Its text stays at least as
 *  large as a laptop's (tests/test_lesson_checks.py checks both). */
function fitStep() {
  const s = document.querySelector("main section.step.current");
  if (!s || !document.body.classList.contains("projector")) return;
  fitTo(s);
  // Two columns or a zoom can make a formula wider than its box: then it scrolls, and takes the focus.
  for (const el of s.querySelectorAll(".value, .tex.display")) scrollableByKeyboard(el);
}

function fitTo(s) {
  const room = window.innerHeight - 16; // the step's scroll margin
  // Text reflows under zoom (a zoomed step is wider), so the height is no straight line of
  // it: find the largest zoom that fits by bisection.
  const fits = (z) => {
    s.style.zoom = z === 1 ? "" : String(z);
    return s.getBoundingClientRect().height <= room;
  };
  s.classList.remove("two-col");
  if (fits(1)) return;
  // First lay it out in two columns (the screen is wide), then scale down what is still too tall.
  s.classList.add("two-col");
  if (fits(1)) return;
  let lo = 0.3, hi = 1;
  for (let k = 0; k < 7; k++) {
    const mid = (lo + hi) / 2;
    if (fits(mid)) lo = mid;
    else hi = mid;
  }
  fits(lo);
}

// A step grows and shrinks as its widgets answer (a picture arrives, a solution opens):
// refit the step shown once its sizes have settled for 100 ms (fitting inside the
// ResizeObserver callback would loop, and a burst of answers needs one fit, not ten).
// <body data-fitting> says a fit is due (tests wait for it to go, as for data-pending).
let fitTimer = null;
const refit = new ResizeObserver(() => {
  clearTimeout(fitTimer);
  document.body.dataset.fitting = "1";
  fitTimer = setTimeout(() => {
    fitStep();
    delete document.body.dataset.fitting;
  }, 100);
});

function pagerHtml(i) {
  const q = carriedQuery();
  if (i < 0) return `<span></span><a href="/lessons/${q}">All lessons</a><span></span>`; // the glossary
  const prev = LESSONS[i - 1];
  const next = LESSONS[i + 1];
  const a = (l, rel, label) =>
    l ? `<a rel="${rel}" href="${lessonUrl(l, q)}">${label}: ${l.title}</a>` : `<span></span>`;
  return `${a(prev, "prev", "← Previous")}<a href="/lessons/${q}">All lessons</a>${a(next, "next", "Next →")}`;
}

/** Where PageUp before the first step / PageDown after the last one go. */
function neighbour(i, delta) {
  const l = LESSONS[i + delta];
  if (!l) return null;
  return lessonUrl(l, carriedQuery() + (delta < 0 ? "#step-last" : ""));
}

function typingInto(target) {
  return target && (target.isContentEditable || /^(INPUT|TEXTAREA|SELECT)$/.test(target.tagName)
    && !(target.tagName === "INPUT" && /^(range|checkbox|radio|button)$/.test(target.type)));
}

export function startLesson() {
  const slug = document.body.dataset.lesson;
  const i = lessonIndex(slug);
  if (getStr("mode", "") === "projector") {
    document.documentElement.classList.add("projector");
    document.body.classList.add("projector");
  }
  for (const nav of $$("nav.pager")) nav.innerHTML = pagerHtml(i);
  const n = document.getElementById("lesson-number");
  if (n) n.textContent = i < 0 ? "QuatLab lessons" : `Lesson ${i + 1} of ${LESSONS.length}`;
  for (const a of $$("a.glossary-link")) a.href = `/lessons/glossary.html${carriedQuery()}`;
  typesetAll();
  showStep(currentStep(), location.hash !== "");
  window.addEventListener("resize", () => {
    for (const el of $$(".value, .tex.display")) scrollableByKeyboard(el);
    fitStep();
  });
  // A link to a step (the tutor's "the formula is in step N") shows that step.
  window.addEventListener("hashchange", () => showStep(currentStep()));
  steps().forEach((s, k) => s.addEventListener("focusin", () => {
    if (currentStep() !== k) showStep(k, false);
  }));

  document.addEventListener("keydown", (ev) => {
    if (ev.altKey || ev.ctrlKey || ev.metaKey || typingInto(ev.target)) return;
    // Clickers send PageDown/PageUp; the arrow keys do the same when no
    // control has the focus (a slider or the arcball uses them itself).
    const arrows = !ev.defaultPrevented && (ev.target === document.body || ev.target === document.documentElement);
    const fwd = ev.key === "PageDown" || (arrows && ev.key === "ArrowRight");
    const back = ev.key === "PageUp" || (arrows && ev.key === "ArrowLeft");
    if (!fwd && !back) return;
    ev.preventDefault();
    const k = currentStep();
    const last = steps().length - 1;
    if (fwd && k < last) showStep(k + 1);
    else if (back && k > 0) showStep(k - 1);
    else {
      const url = neighbour(i, fwd ? 1 : -1);
      if (url && i >= 0) location.assign(url);
    }
  });
  mountExercises(slug);
  mountChecks(slug);
}

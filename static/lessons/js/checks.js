// The lessons' thinking widgets (markup: LESSON-WIDGETS.md):
// - a prediction (.predict): the student commits to a guess before an
//   experiment; the answer (.reveal) shows only after a choice. The guess is
//   kept in localStorage, so a reload does not ask again.
// - a concept check (.concept): choices, each with its own feedback (the
//   n-th <template data-feedback> belongs to the n-th button). It counts in
//   the lesson's progress like an exercise, as "concept:<data-id>".
// Both are plain buttons with aria-pressed; the feedback is a polite live
// region, so a screen reader hears it. The markup:
//   <div class="predict" data-testid="predict" data-id="l05-which-way">
//     <p class="question"><strong>Predict:</strong> …</p>
//     <div class="choices" role="group" aria-label="your prediction">
//       <button type="button" data-choice="a">…</button> …</div>
//     <p class="reveal" hidden>Now try it below. (Answer: … .)</p></div>
//   <div class="concept" data-testid="concept" data-id="l05-minus-q">
//     <p class="question"><strong>Check:</strong> …</p>
//     <div class="choices" role="group" aria-label="answers">
//       <button type="button" data-correct>…</button> <button type="button">…</button></div>
//     <template data-feedback>Right: …</template> <template data-feedback>Not quite: …</template>
//     <p class="feedback" role="status" aria-live="polite"></p></div>
// A lesson's first step opens with <p class="goal" data-testid="goal">, its last is
// <section class="step" id="summary" data-testid="summary"> (ul, p.keep, p.next).
import { typesetAll, $, $$ } from "./fmt.js";
import { recordTry, registerItem } from "./exercise.js";

export const PREDICT_KEY = "quatlab.lessons.predict";

function loadPredictions() {
  try {
    const p = JSON.parse(localStorage.getItem(PREDICT_KEY) || "{}");
    return p && typeof p === "object" ? p : {};
  } catch {
    return {};
  }
}

/** TeX as plain words for a screen reader: "\\cos 60^\\circ" reads "cos 60°". */
function spoken(tex) {
  return tex.replace(/\\circ/g, "°").replace(/\\approx/g, "≈").replace(/\\[,;:! ]/g, " ")
    .replace(/\\([a-zA-Z]+)/g, "$1").replace(/[{}^_]/g, "").replace(/\s+/g, " ").trim();
}

/** A choice's formulas get spoken words beside them: KaTeX's glyphs are hidden from screen
 *  readers, and Chromium takes no button name from its MathML. Hidden spans, not an
 *  aria-label, so the name still holds the words that are seen (WCAG 2.5.3). */
function nameFormulas(buttons) {
  for (const b of buttons) {
    for (const k of b.querySelectorAll(".katex")) {
      const src = k.querySelector('annotation[encoding="application/x-tex"]');
      if (!src) continue;
      const span = document.createElement("span");
      span.className = "visually-hidden";
      span.textContent = ` ${spoken(src.textContent)} `;
      k.after(span);
    }
  }
}

function press(buttons, chosen) {
  for (const b of buttons) b.setAttribute("aria-pressed", b === chosen ? "true" : "false");
}

function mountPredict(el) {
  const buttons = $$(".choices button", el);
  const reveal = $(".reveal", el);
  const choose = (b, save) => {
    press(buttons, b);
    el.dataset.predicted = b.dataset.choice;
    if (reveal) reveal.hidden = false;
    if (save && el.dataset.id) {
      const p = loadPredictions();
      p[el.dataset.id] = b.dataset.choice;
      localStorage.setItem(PREDICT_KEY, JSON.stringify(p));
    }
  };
  press(buttons, null);
  for (const b of buttons) b.addEventListener("click", () => choose(b, true));
  const kept = buttons.find((b) => b.dataset.choice === loadPredictions()[el.dataset.id]);
  if (kept) choose(kept, false);
}

function mountConcept(el, slug) {
  const buttons = $$(".choices button", el);
  const notes = $$("template[data-feedback]", el);
  const feedback = $(".feedback", el);
  const key = `concept:${el.dataset.id}`;
  registerItem(slug, key);
  press(buttons, null);
  buttons.forEach((b, n) => b.addEventListener("click", () => {
    const right = b.hasAttribute("data-correct");
    press(buttons, b);
    el.dataset.answered = right ? "right" : "wrong";
    feedback.className = `feedback ${right ? "right" : "wrong"}`;
    feedback.replaceChildren(notes[n] ? notes[n].content.cloneNode(true) : (right ? "Right." : "Not quite."));
    typesetAll(feedback);
    recordTry(slug, key, n, right);
  }));
}

/** Wire every prediction and concept check of the page. */
export function mountChecks(slug) {
  nameFormulas($$(".predict .choices button, .concept .choices button"));
  for (const el of $$(".predict")) mountPredict(el);
  for (const el of $$(".concept")) mountConcept(el, slug);
}

// Display-only helpers: numbers to text and TeX. No quaternion math here —
// the numbers come from the server.
import katex from "/vendor/katex/katex.mjs";
import { fmt } from "/js/view/panel.js";

/** A number as text: the live view's formatter (fixed decimals, no "-0.000"),
 *  without its alignment padding and with an ASCII minus (TeX reads it). */
export function num(x, digits = 3) {
  if (x === null || x === undefined) return "—";
  return fmt(Number(x), digits).trim().replace("\u2212", "-");
}

export function list(v, digits = 3) {
  return `[${v.map((x) => num(x, digits)).join(", ")}]`;
}

export const texNum = num;

/** A column vector in TeX: [w; x; y; z]. */
export function texCol(v, d = 3) {
  return `\\begin{bmatrix}${v.map((x) => texNum(x, d)).join("\\\\")}\\end{bmatrix}`;
}

/** A quaternion as the book writes it: [w; ĉ], here as a 4-row column. */
export const texQuat = texCol;

export function texMatrix(m, d = 3) {
  return `\\begin{bmatrix}${m.map((row) => row.map((x) => texNum(x, d)).join("&")).join("\\\\")}\\end{bmatrix}`;
}

/** A rigid body transform (t, r): two rows, one above the other, to keep it compact. */
export function texRbt(a, d = 3) {
  return `\\left(\\begin{aligned} t &= ${texRow(a.t, d)}\\\\ r &= ${texRow(a.r, d)}\\end{aligned}\\right)`;
}

export function texRow(v, d = 3) {
  return `[${v.map((x) => texNum(x, d)).join(",\\,")}]`;
}

/** Typeset TeX into an element. `value`, when given, is kept in
 *  data-value as JSON, so tests read the exact numbers shown. */
export function tex(el, source, value, display = true) {
  katex.render(source, el, { displayMode: display, throwOnError: false });
  if (value !== undefined) el.dataset.value = JSON.stringify(value);
  scrollableByKeyboard(el);
}

/** A box whose formula is wider than the box scrolls; then it takes the focus
 *  too, so a keyboard can scroll it (WCAG 2.1.1). */
export function scrollableByKeyboard(el) {
  if (el.scrollWidth > el.clientWidth + 1) el.tabIndex = 0;
  else el.removeAttribute("tabindex");
}

/** Plain text with the exact value alongside. */
export function text(el, s, value) {
  el.textContent = s;
  if (value !== undefined) el.dataset.value = JSON.stringify(value);
}

export function typesetAll(root = document) {
  for (const el of root.querySelectorAll(".tex:not([data-typeset])")) {
    const src = el.textContent;
    katex.render(src, el, { displayMode: el.classList.contains("display"), throwOnError: false });
    el.dataset.typeset = "1";
    if (el.classList.contains("display")) scrollableByKeyboard(el);
  }
}

export const $ = (sel, root = document) => root.querySelector(sel);
export const $$ = (sel, root = document) => [...root.querySelectorAll(sel)];

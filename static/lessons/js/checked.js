// An answer checked in the page against numbers the server computed, for the
// staged exercises no grading suite covers (the arcball's c_gl, v0 and v1; a
// Catmull-Rom control point). The reference always comes from the server's
// own endpoints; this module only compares and says so.
import { parseNumbers } from "./exercise.js";

/** The tolerance of hand-typed answers, as the exercises' (1e-3, absolute). */
export const TOL = 1e-3;

export const closeTo = (got, want, tol = TOL) =>
  Array.isArray(want) && got.length === want.length && got.every((x, i) => Math.abs(x - want[i]) <= tol);

/** The numbers typed into an input, or a problem when there are not `n` of them. */
export function readNumbers(input, n, label) {
  const nums = parseNumbers(input.value);
  return nums.length === n ? { nums } : { problem: `“${label}” needs ${n} number${n > 1 ? "s" : ""}, you gave ${nums.length}.` };
}

/** Show a verdict in a feedback paragraph (and on the host, for tests and styles). */
export function verdict(host, feedback, passed, message = "") {
  feedback.textContent = passed ? `Right!${message ? ` ${message}` : ""}` : `Not yet: ${message}`;
  feedback.className = `feedback ${passed ? "right" : "wrong"}`;
  host.dataset.passed = passed ? "1" : "0";
}

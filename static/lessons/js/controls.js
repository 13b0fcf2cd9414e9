// Sliders, selects and checkboxes bound to the URL: each control's value
// is read from the query string on load and written back when it moves.
import { getNum, getStr, setState } from "./state.js";
import { num } from "./fmt.js";

/** <input type=range data-key="alpha"> with a sibling <output>.
 *  Returns a getter; calls onChange on every input event. */
export function slider(id, onChange, digits = 2) {
  const el = document.getElementById(id);
  const key = el.dataset.key || id;
  el.value = String(getNum(key, Number(el.value), Number(el.min), Number(el.max)));
  const out = document.querySelector(`output[for="${id}"]`);
  const show = () => { if (out) out.textContent = num(Number(el.value), digits); };
  show();
  el.addEventListener("input", () => {
    show();
    setState({ [key]: el.value });
    onChange();
  });
  return () => Number(el.value);
}

export function select(id, onChange) {
  const el = document.getElementById(id);
  const key = el.dataset.key || id;
  const want = getStr(key, el.value);
  if ([...el.options].some((o) => o.value === want)) el.value = want;
  el.addEventListener("change", () => {
    setState({ [key]: el.value });
    onChange();
  });
  return () => el.value;
}

export function checkbox(id, onChange) {
  const el = document.getElementById(id);
  const key = el.dataset.key || id;
  el.checked = getStr(key, el.checked ? "1" : "0") === "1";
  el.addEventListener("change", () => {
    setState({ [key]: el.checked ? "1" : "0" });
    onChange();
  });
  return () => el.checked;
}

/** Set a slider from code (a preset button) and fire its listeners. */
export function setSlider(id, value) {
  const el = document.getElementById(id);
  el.value = String(value);
  el.dispatchEvent(new Event("input"));
}

/** Show an error from the server in the widget's status line. */
export function reporter(statusId) {
  const el = document.getElementById(statusId);
  return (e) => {
    if (el) { el.textContent = e.message; el.classList.add("error"); }
  };
}


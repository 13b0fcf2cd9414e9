// The numbers beside the view: the object's RBT, the eye, the auxiliary frame
// A and the modelview matrix E^-1 O, as the server computed them (quat_core
// does all the math; this module only formats).
//
//   import { mountFramesPanel } from "/js/view/panel.js";
//   const panel = mountFramesPanel(document.querySelector("#numbers"));
//   panel.update(reply.frames);   // the "frames" of a state reply
//
// It fills the element with a small definition list and a 4x4 table, styled
// by the .numbers and .matrix classes of /css/app.css.

import { el } from "../dom.js";

const LABELS = { sky: "sky", cube1: "cube 1", cube2: "cube 2" };

/** A number as the panel shows it: fixed decimals, a real minus sign, no "-0.000". */
export function fmt(x, digits = 3) {
  const s = Math.abs(x) < 0.5 * 10 ** -digits ? (0).toFixed(digits) : x.toFixed(digits);
  return s.startsWith("-") ? "\u2212" + s.slice(1) : "\u2007" + s;
}

export function fmtVector(v, digits = 3) {
  return "[" + v.map((x) => fmt(x, digits)).join(", ") + "]";
}

export function mountFramesPanel(element) {
  const dl = el("dl", { class: "numbers" });
  const rows = {};
  const add = (key, term) => {
    dl.append(el("dt", {}, term));
    const dd = el("dd");
    dd.dataset.testid = `frame-${key}`;
    dl.append(dd);
    rows[key] = dd;
  };
  add("object", "Object O");
  add("eye", "Eye E");
  add("a", "Auxiliary frame A");
  element.append(dl);

  const caption = el("p", { class: "matrix-caption" }, "Modelview matrix E\u207b\u00b9 O");
  const table = el("table", { class: "matrix" });
  table.dataset.testid = "modelview";
  const cells = [];
  const body = el("tbody");
  for (let i = 0; i < 4; i++) {
    const tr = el("tr");
    cells.push([]);
    for (let j = 0; j < 4; j++) {
      const td = el("td");
      tr.append(td);
      cells[i].push(td);
    }
    body.append(tr);
  }
  table.append(body);
  element.append(caption, table);

  const rbtText = (rbt) => `q = ${fmtVector(rbt.r)}\nt = ${fmtVector(rbt.t)}`;
  const set = (node, text) => { if (node.textContent !== text) node.textContent = text; };

  return {
    update(frames) {
      if (!frames) return;
      set(rows.object, `${LABELS[frames.object.name]}\n${rbtText(frames.object.rbt)}`);
      set(rows.eye, `${LABELS[frames.eye.name]}\n${rbtText(frames.eye.rbt)}`);
      set(rows.a, frames.a ? rbtText(frames.a) : "none: this drag is refused");
      frames.modelview.forEach((row, i) => row.forEach((x, j) => set(cells[i][j], fmt(x))));
    },
  };
}

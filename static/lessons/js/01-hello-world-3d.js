// Lesson 1: the modelview matrix E^-1 O (from the live view's state), the
// normal matrix, and the diffuse + specular terms.
import { startLesson } from "./lesson.js";
import { results, latest } from "./api.js";
import { slider, select, reporter } from "./controls.js";
import { tex, texRbt, texMatrix, num, $ } from "./fmt.js";
import { linePlot, samples } from "./plot.js";
import { embedView } from "./view-embed.js";

startLesson();
const which = select("which", () => matrices());

const matrices = latest(async () => {
  const reply = view.reply;
  if (!reply) return;
  const s = reply.state;
  const E = s[s.eye];
  const O = s[which()];
  const einv = (await results([["rbt.inverse", { a: E }]]))[0];
  const mvm = (await results([["rbt.multiply", { a: einv, b: O }]]))[0];
  const [m, n] = await results([["rbt.to_matrix", { a: mvm }], ["quat.to_matrix", { q: mvm.r }]]);
  tex($("#E"), `E_{\\text{${s.eye}}} = ${texRbt(E)}`, E);
  tex($("#O"), `O_{\\text{${which()}}} = ${texRbt(O)}`, O);
  tex($("#mvm"), `E^{-1}O = ${texMatrix(m)}`, m);
  const n3 = n.slice(0, 3).map((row) => row.slice(0, 3));
  tex($("#nmvm"), `\\text{normal matrix} = \\left(L^{-1}\\right)^t = L = ${texMatrix(n3)}`, n3);
}, reporter("view-status"));

const view = embedView($("#view"), { status: $("#view-status"), onState: () => matrices() });

// --- lighting: plain trigonometry, no quaternions, so it is computed here --
const light = slider("light", () => shade(), 0);
const viewer = slider("viewer", () => shade(), 0);
const shine = slider("shine", () => shade(), 0);
const rad = (d) => (d * Math.PI) / 180;

/** Diffuse and specular for a light at angle `l` and a viewer at `v` (degrees from the normal, in one plane). */
export function shadeTerms(l, v, s) {
  const diffuse = Math.max(0, Math.cos(rad(l)));
  // The mirror direction of the light is at angle -l; r·v = cos(v + l).
  const specular = Math.cos(rad(l)) > 0 ? Math.max(0, Math.cos(rad(v + l))) ** s : 0;
  return { diffuse, specular };
}

function shade() {
  const l = light(), v = viewer(), s = shine();
  const vs = samples(-90, 90, 90);
  const curve = vs.map((x) => shadeTerms(l, x, s));
  linePlot($("#light-plot"), {
    x: [-90, 90], y: [0, 1], ticks: { x: [-90, -45, 0, 45, 90], y: [0, 0.5, 1] }, xlabel: "viewer angle (°)", marker: v, legend: true,
    series: [
      { points: vs.map((x, i) => [x, curve[i].diffuse]), cls: "c0", label: "diffuse" },
      { points: vs.map((x, i) => [x, curve[i].specular]), cls: "c1", label: "specular" },
      { points: vs.map((x, i) => [x, Math.min(1, curve[i].diffuse * 0.7 + curve[i].specular * 0.3)]), cls: "c2 dashed", label: "0.7 d + 0.3 s" },
    ],
  });
  const t = shadeTerms(l, v, s);
  tex($("#light-values"), `\\cos\\theta = ${num(t.diffuse)},\\qquad \\max(0, \\vec r\\cdot\\vec v)^{${s}} = ${num(t.specular)}`, t);
}
shade();

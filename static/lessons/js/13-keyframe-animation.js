// Lesson 13: keyframe animation. The paths of linear and Catmull-Rom playback
// come from the server's POST /keyframes/sample (the animator's own endpoint),
// and a prepared animation opens in the live view (its keyframes in the link).
import { startLesson } from "./lesson.js";
import { post, latest } from "./api.js";
import { slider, reporter } from "./controls.js";
import { tex, texRow, num } from "./fmt.js";
import { svgEl, samples } from "./plot.js";
import { keyframesToHash, stateToHash } from "/js/view/urlstate.js";

startLesson();
const $id = (id) => document.getElementById(id);
const I = [1, 0, 0, 0];
const TIMES = samples(1, 3, 60);

const redraw = () => update();
const k2x = slider("k2x", redraw, 1);
const k2z = slider("k2z", redraw, 1);
const t = slider("t", redraw);

function positions() {
  return [[-3, 0, 1.5], [-1.8, 0, -0.4], [k2x(), 0, k2z()], [1.8, 0, 0.4], [3, 0, 2]];
}

async function path(method, times) {
  const keyframes = positions().map((p) => [{ t: p, r: I }]);
  const reply = await post("/keyframes/sample", { keyframes, method, t: times });
  return reply.result.map((row) => row[0].t);
}

const update = latest(async () => {
  const times = [...TIMES, t()];
  const [cr, lin] = await Promise.all([path("catmull_rom", times), path("linear", times)]);
  const now = { catmull_rom: cr[cr.length - 1], linear: lin[lin.length - 1] };
  tex($id("at-t"), `\\begin{aligned}\\text{Catmull-Rom}(${num(t(), 2)}) &= ${texRow(now.catmull_rom)}\\\\ \\text{linear}(${num(t(), 2)}) &= ${texRow(now.linear)}\\end{aligned}`, now);
  // The speed just before and after k_2 (t = 2): equal for Catmull-Rom, not for linear.
  const h = 1e-3;
  const [crS, linS] = await Promise.all([path("catmull_rom", [2 - h, 2, 2 + h]), path("linear", [2 - h, 2, 2 + h])]);
  const v = (p, a, b) => p[b].map((c, i) => (c - p[a][i]) / h);
  const jump = (p) => Math.hypot(...v(p, 1, 2).map((c, i) => c - v(p, 0, 1)[i]));
  tex($id("speeds"), `\\begin{aligned}|v(2^+) - v(2^-)|_{\\text{Catmull-Rom}} &= ${num(jump(crS), 3)}\\\\ |v(2^+) - v(2^-)|_{\\text{linear}} &= ${num(jump(linS), 3)}\\end{aligned}`,
    { catmull_rom: jump(crS), linear: jump(linS) });
  draw(cr, lin);
  $id("paths-status").textContent = "";
}, reporter("paths-status"));

function draw(cr, lin) {
  const svg = $id("paths");
  svg.replaceChildren();
  const S = 55, cx = 200, cy = 150; // 55 px per unit, the origin at the centre; z down the page
  const P = (p) => [cx + S * p[0], cy + S * p[2]];
  for (let g = -4; g <= 4; g++) {
    svgEl("line", { x1: cx + S * g, x2: cx + S * g, y1: 0, y2: 300, class: "grid" }, svg);
    svgEl("line", { y1: cy + S * g, y2: cy + S * g, x1: 0, x2: 400, class: "grid" }, svg);
  }
  const line = (pts, cls) => svgEl("path", {
    d: pts.slice(0, -1).map((p, i) => `${i ? "L" : "M"}${P(p).map((c) => c.toFixed(1)).join(",")}`).join(""),
    class: `series ${cls}`,
  }, svg);
  line(lin, "c1");
  line(cr, "c0");
  for (const p of positions()) svgEl("circle", { cx: P(p)[0], cy: P(p)[1], r: 5, class: "dot" }, svg);
  for (const [pts, cls] of [[cr, "c0"], [lin, "c1"]]) {
    const [x, y] = P(pts[pts.length - 1]);
    svgEl("circle", { cx: x, cy: y, r: 4, class: `series ${cls}` }, svg);
  }
  svg.dataset.value = JSON.stringify({ catmull_rom: cr, linear: lin });
}

// The prepared animation: cube 1 goes round, cube 2 turns 90 degrees about y per keyframe.
function prepared() {
  const sky = { t: [0, 0.25, 4], r: I };
  const round = [[-1.5, 0, 0], [-1, 0.8, -1], [0, 0, -1.5], [0.8, -0.5, 0], [-1, 0, 0.5]];
  const frames = round.map((p, i) => {
    const h = (Math.PI / 4) * i; // half-angle of a 90 i degree turn
    return [sky, { t: p, r: I }, { t: [1.2, 0, 0], r: [Math.cos(h), 0, Math.sin(h), 0] }];
  });
  const state = { version: 1, sky, cube1: frames[1][1], cube2: frames[1][2], eye: "sky", object: "cube1",
    sky_frame: "world-sky", arcball: false };
  return "/" + stateToHash(state) + keyframesToHash({ frames, ms: 1500, method: "catmull_rom", play: true });
}
$id("open-live").href = prepared();

update();

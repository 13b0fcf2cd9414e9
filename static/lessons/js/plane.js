// One plane of R² or of R⁴ drawn as a 260×260 SVG: the axes, a circle about the
// origin, and points as arrows from it. Lessons 3 and 6 use it to show a
// multiplication as a turn (a complex number turning the plane, a quaternion
// turning two planes of 4D space). Display only: the points come from the server.
import { svgEl } from "./plot.js";

/** points: [{xy: [x, y], cls}]; radius: the circle's, in the plot's units (1 = `scale` px). */
export function planePlot(svg, points, radius, scale = 50) {
  svg.replaceChildren();
  const c = 130;
  const at = ([x, y]) => [c + scale * x, c - scale * y];
  svgEl("line", { x1: 8, x2: 252, y1: c, y2: c, class: "grid" }, svg);
  svgEl("line", { y1: 8, y2: 252, x1: c, x2: c, class: "grid" }, svg);
  svgEl("circle", { cx: c, cy: c, r: scale * radius, class: "grid" }, svg);
  for (const { xy, cls } of points) {
    const [x, y] = at(xy);
    svgEl("line", { x1: c, y1: c, x2: x, y2: y, class: `series ${cls}` }, svg);
    svgEl("circle", { cx: x, cy: y, r: 5, class: `pt ${cls}` }, svg);
  }
}

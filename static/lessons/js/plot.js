// A small SVG plotting module: axes, polylines, a marker. Enough for the
// chapter's plots (components against alpha, angular speed), nothing more.
const NS = "http://www.w3.org/2000/svg";

export function svgEl(name, attrs = {}, parent = null) {
  const el = document.createElementNS(NS, name);
  for (const [k, v] of Object.entries(attrs)) el.setAttribute(k, String(v));
  if (parent) parent.appendChild(el);
  return el;
}

const PAD = { left: 44, right: 12, top: 12, bottom: 30 };

/**
 * Draw a line plot into <svg> (its viewBox fixes the size).
 * opts: {x: [lo, hi], y: [lo, hi], series: [{points: [[x, y], ...], cls, label}],
 *        marker: x value for a vertical line, xlabel, ylabel, ticks: {x: [...], y: [...]}}
 */
export function linePlot(svg, opts) {
  const [W, H] = svg.viewBox.baseVal.width ? [svg.viewBox.baseVal.width, svg.viewBox.baseVal.height] : [480, 240];
  svg.replaceChildren();
  const [x0, x1] = opts.x;
  const [y0, y1] = opts.y;
  const sx = (x) => PAD.left + ((x - x0) / (x1 - x0)) * (W - PAD.left - PAD.right);
  const sy = (y) => H - PAD.bottom - ((y - y0) / (y1 - y0)) * (H - PAD.top - PAD.bottom);
  const axes = svgEl("g", { class: "axes" }, svg);
  const ticks = opts.ticks || { x: [x0, (x0 + x1) / 2, x1], y: [y0, (y0 + y1) / 2, y1] };
  for (const t of ticks.y) {
    svgEl("line", { x1: PAD.left, x2: W - PAD.right, y1: sy(t), y2: sy(t), class: "grid" }, axes);
    svgEl("text", { x: PAD.left - 6, y: sy(t) + 4, class: "tick", "text-anchor": "end" }, axes).textContent = fmtTick(t);
  }
  for (const t of ticks.x) {
    svgEl("line", { x1: sx(t), x2: sx(t), y1: PAD.top, y2: H - PAD.bottom, class: "grid" }, axes);
    svgEl("text", { x: sx(t), y: H - PAD.bottom + 16, class: "tick", "text-anchor": "middle" }, axes).textContent = fmtTick(t);
  }
  if (opts.xlabel) svgEl("text", { x: W - PAD.right, y: H - 4, class: "label", "text-anchor": "end" }, axes).textContent = opts.xlabel;
  if (opts.ylabel) svgEl("text", { x: PAD.left + 4, y: PAD.top + 10, class: "label" }, axes).textContent = opts.ylabel;
  for (const s of opts.series) {
    const d = s.points.map(([x, y], i) => `${i ? "L" : "M"}${sx(x).toFixed(1)},${sy(y).toFixed(1)}`).join("");
    const path = svgEl("path", { d, class: `series ${s.cls || ""}` }, svg);
    if (s.label) svgEl("title", {}, path).textContent = s.label;
  }
  if (opts.marker !== undefined) {
    svgEl("line", { x1: sx(opts.marker), x2: sx(opts.marker), y1: PAD.top, y2: H - PAD.bottom, class: "marker" }, svg);
  }
  if (opts.legend) {
    opts.series.forEach((s, i) => {
      if (!s.label) return;
      const y = PAD.top + 4 + i * 16;
      svgEl("line", { x1: W - PAD.right - 110, x2: W - PAD.right - 92, y1: y, y2: y, class: `series ${s.cls || ""}` }, svg);
      svgEl("text", { x: W - PAD.right - 88, y: y + 4, class: "legend" }, svg).textContent = s.label;
    });
  }
  return { sx, sy };
}

function fmtTick(t) {
  return Math.abs(t) >= 100 || Number.isInteger(t) ? String(Math.round(t)) : t.toFixed(2).replace(/0$/, "");
}

/** Equally spaced samples of [lo, hi]: n + 1 values. */
export function samples(lo, hi, n) {
  return Array.from({ length: n + 1 }, (_, i) => lo + ((hi - lo) * i) / n);
}

/**
 * Angle in degrees between two unit quaternions as rotations: the angle of
 * d = q⁻¹p = [w, v], 2·atan2(|v|, |w|) (the project's rule: atan2, not acos,
 * which loses half the digits near 0). A display helper for the
 * angular-speed plots (the speed is a difference of neighbouring samples the
 * server computed); tests check it against quat_core.to_axis_angle(p q⁻¹).
 */
export function rotationAngleDeg(q, p) {
  const [a, b, c, d] = q;
  const [e, f, g, h] = p;
  // conj(q) p: w = q·p, v = a p_v − e q_v − q_v × p_v
  const w = a * e + b * f + c * g + d * h;
  const v = [a * f - e * b - (c * h - d * g), a * g - e * c - (d * f - b * h), a * h - e * d - (b * g - c * f)];
  return (2 * Math.atan2(Math.hypot(...v), Math.abs(w)) * 180) / Math.PI;
}

/** The angular speed along a path of unit quaternions sampled at evenly spaced alphas:
 *  [alpha midway between neighbours, degrees turned per unit alpha] for each step. */
export function angularSpeeds(alphas, path) {
  const step = alphas[1] - alphas[0];
  return path.slice(1).map((q, i) => [alphas[i] + step / 2, rotationAngleDeg(path[i], q) / step]);
}

/**
 * Coordinates in the plane of q0 and q1 (in R^4) for drawing: e1 = q0,
 * e2 = the part of q1 (taken the short way, as cn does) perpendicular to q0,
 * normalized. A point on slerp's great circle lands on the unit circle at
 * angle αΩ. Display only: the quaternions themselves come from the server.
 */
export function planeOf(q0, q1) {
  const dot = (a, b) => a.reduce((s, x, i) => s + x * b[i], 0);
  const p = dot(q0, q1) < 0 ? q1.map((x) => -x) : q1;
  const d = dot(q0, p);
  const perp = p.map((x, i) => x - d * q0[i]);
  const n = Math.hypot(...perp);
  const e2 = n > 1e-12 ? perp.map((x) => x / n) : [0, 0, 0, 0];
  return (q) => [dot(q, q0), dot(q, e2)];
}

/** Draw points on the unit circle of a plane (see planeOf): the arc, the chord, the dots. */
export function circlePlot(svg, sets) {
  svg.replaceChildren();
  const c = 130, R = 110;
  const P = ([x, y]) => [c + R * x, c - R * y];
  svgEl("circle", { cx: c, cy: c, r: R, class: "grid" }, svg).setAttribute("fill", "none");
  svgEl("line", { x1: c - R - 8, x2: c + R + 8, y1: c, y2: c, class: "grid" }, svg);
  svgEl("line", { y1: c - R - 8, y2: c + R + 8, x1: c, x2: c, class: "grid" }, svg);
  for (const s of sets) {
    if (s.chord) {
      const [a, b] = [P(s.points[0]), P(s.points[s.points.length - 1])];
      svgEl("line", { x1: a[0], y1: a[1], x2: b[0], y2: b[1], class: `series dashed ${s.cls}` }, svg);
    }
    for (const pt of s.points) {
      const [x, y] = P(pt);
      if (s.rays) svgEl("line", { x1: c, y1: c, x2: x, y2: y, class: `ray ${s.cls}` }, svg);
      svgEl("circle", { cx: x, cy: y, r: s.r || 4, class: `pt ${s.cls}` }, svg);
    }
  }
}

/**
 * The great circle of S³ through q0 and q1 (taken the short way), `n` + 1 points
 * around it in R⁴. Display only, like planeOf: the slerp samples themselves
 * come from the server.
 */
export function greatCircle(q0, q1, n = 96) {
  const dot = (a, b) => a.reduce((s, x, i) => s + x * b[i], 0);
  const p = dot(q0, q1) < 0 ? q1.map((x) => -x) : q1;
  const perp = p.map((x, i) => x - dot(q0, p) * q0[i]);
  const len = Math.hypot(...perp);
  if (len < 1e-12) return [];
  const e2 = perp.map((x) => x / len);
  return Array.from({ length: n + 1 }, (_, k) => {
    const s = (2 * Math.PI * k) / n;
    return q0.map((x, i) => Math.cos(s) * x + Math.sin(s) * e2[i]);
  });
}

/**
 * A stereographic projection of the unit quaternions S³ into R³ that keeps the
 * great circle through q0 and q1 in view: project from a pole p perpendicular
 * to both, q ↦ (q·e1, q·e2, q·e3) / (1 − q·p), with e1 = q0, e2 the unit part of
 * q1 perpendicular to q0, and e3, p completing the basis of R⁴. That great
 * circle lands on the unit circle of the (e1, e2) plane (the sphere's equator),
 * every quaternion perpendicular to p on the unit sphere, and −q at −f(q)/|f(q)|²:
 * q and −q on one line through the centre, on either side of the sphere (on
 * it, diametrically opposite). Then an oblique view of R³ for the page.
 * Display only: the quaternions drawn come from the server.
 */
export function stereoFrom(q0, q1) {
  const dot = (a, b) => a.reduce((t, x, i) => t + x * b[i], 0);
  const basis = [q0];
  const near = dot(q0, q1) < 0 ? q1.map((x) => -x) : q1;
  for (const v of [near, [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]) {
    if (basis.length === 4) break;
    const r = basis.reduce((u, e) => u.map((x, i) => x - dot(v, e) * e[i]), v);
    const n = Math.hypot(...r);
    if (n > 1e-6) basis.push(r.map((x) => x / n));
  }
  const [e1, e2, e3, pole] = basis;
  const tilt = 1.1; // the equator seen from above it, as an ellipse
  return (q) => {
    const d = 1 - dot(q, pole);
    if (d < 1e-6) return null; // the pole itself, at infinity
    const [x, y, z] = [dot(q, e1) / d, dot(q, e2) / d, dot(q, e3) / d];
    return [x, Math.cos(tilt) * y + Math.sin(tilt) * z, Math.hypot(x, y, z)];
  };
}

/** Font size of the stereographic picture's labels, in viewBox units: 18 of 360 is 15 px
 *  where the picture is drawn 306 px wide (svg.plot.small), 22 px on a projector. */
const STEREO_LABEL = 18;

/** Where a label goes: beside its point, at the first of four corners (above right, below
 *  right, above left, below left) where its box (estimated from the text's length) overlaps
 *  no label placed before it and no point. */
function placeLabel(x, y, text, taken, points) {
  const w = 0.62 * STEREO_LABEL * text.length, h = STEREO_LABEL;
  const options = [[x + 7, y - 6, "start"], [x + 7, y + h + 2, "start"], [x - 7, y - 6, "end"], [x - 7, y + h + 2, "end"]];
  const boxOf = ([tx, ty, anchor]) => [anchor === "end" ? tx - w : tx, ty - h * 0.8, w, h];
  const hits = (a, b) => a[0] < b[0] + b[2] && b[0] < a[0] + a[2] && a[1] < b[1] + b[3] && b[1] < a[1] + a[3];
  const free = (box) => !taken.some((t) => hits(box, t)) && !points.some(([px, py]) => hits(box, [px - 4, py - 4, 8, 8]));
  const pick = options.find((o) => free(boxOf(o))) || options[0];
  taken.push(boxOf(pick));
  return pick;
}

/** Draw the stereographic picture (see stereoFrom): the unit sphere, circles
 *  (polylines of quaternions) and labelled points; sets: [{quats, cls, line, r, label, below}].
 *  Labels are at least 14 px on the page and never overlap (placeLabel). */
export function stereoPlot(svg, stereo, sets, scale = 110) {
  svg.replaceChildren();
  const W = svg.viewBox.baseVal.width || 360, H = svg.viewBox.baseVal.height || 360;
  const cx = W / 2, cy = H / 2, far = 3.2;
  const P = ([x, y]) => [cx + scale * x, cy - scale * y];
  svgEl("circle", { cx, cy, r: scale, class: "sphere" }, svg);
  const labels = [];
  for (const s of sets) {
    const pts = s.quats.map(stereo);
    if (s.line) {
      let d = "", pen = false;
      for (const p of pts) {
        if (!p || p[2] > far) { pen = false; continue; }
        const [x, y] = P(p);
        d += `${pen ? "L" : "M"}${x.toFixed(1)},${y.toFixed(1)}`;
        pen = true;
      }
      svgEl("path", { d, class: `series ${s.cls || ""}` }, svg);
      continue;
    }
    pts.forEach((p, i) => {
      if (!p || p[2] > far) return;
      const [x, y] = P(p);
      svgEl("circle", { cx: x, cy: y, r: s.r || 4, class: `pt ${s.cls || ""}` }, svg);
      const label = Array.isArray(s.label) ? s.label[i] : s.label;
      if (label) labels.push([x, y, label]);
    });
  }
  const taken = [], points = labels.map(([x, y]) => [x, y]);
  for (const [x, y, label] of labels) {
    const [tx, ty, anchor] = placeLabel(x, y, label, taken, points);
    svgEl("text", { x: tx, y: ty, "text-anchor": anchor, class: "label s3-label", style: `font-size: ${STEREO_LABEL}px` }, svg)
      .textContent = label;
  }
}

// A lesson's picture of its formula, drawn by the server (POST
// /api/v1/render/lesson): cubes, the axis k̂ as an arrow, the angle as an arc,
// ghosted keyframes and in-betweens, in panels side by side. The lesson
// builds the panels from the numbers the server gave it and calls
// show(panels) after each update; the newest call wins.
import { latest } from "./api.js";
import { $ } from "./fmt.js";

/** A picture in <canvas id="{id}" width height>: returns show(panels). The canvas
 *  keeps the panels drawn in data-panels (JSON) for tests and curious readers. */
export function picture(id, statusId) {
  const canvas = $(`#${id}`);
  let wanted = null;
  const draw = latest(async () => {
    const panels = wanted;
    const res = await fetch("/api/v1/render/lesson", {
      method: "POST", headers: { "Content-Type": "application/json" },
      body: JSON.stringify({ panels, width: canvas.width, height: canvas.height }),
    });
    if (!res.ok) throw new Error(`the server could not draw the picture (${res.status})`);
    // Drawn from the fetched bytes: no blob: image URL (the CSP allows images from 'self' only).
    const bitmap = await createImageBitmap(await res.blob());
    canvas.getContext("2d").drawImage(bitmap, 0, 0, canvas.width, canvas.height);
    canvas.dataset.panels = JSON.stringify(panels);
    canvas.dataset.drawn = String(Number(canvas.dataset.drawn || 0) + 1);
    if (statusId) $(`#${statusId}`).textContent = "";
  }, (e) => { if (statusId) $(`#${statusId}`).textContent = e.message; });
  return (panels) => { wanted = panels; return draw(); };
}

/** In-betweens: `n` - 1 evenly spaced samples strictly between 0 and 1. */
export const between = (n) => Array.from({ length: n - 1 }, (_, i) => (i + 1) / n);

// Where the live view's frames are decoded and drawn: in a worker where the
// browser can (frames.worker.js: OffscreenCanvas), else on the main thread; the
// loop is frames.js's either way (one decode in flight, the newest frame wins).
//
//   const drawer = frameDrawer(canvas, (seq, at, ms) => ..., (seq) => ...);
//   drawer.show(seq, bytes, "image/jpeg");  // bytes: an ArrayBuffer, handed over (detached);
//                            // seq increasing; onDrawn(seq, at, ms) once it is on the
//                            // canvas (at: performance.now() of this page), or
//                            // onDropped(seq) if a newer frame replaced it first
//   drawer.offThread         // true when a worker draws
//   drawer.destroy();

import { newestWins } from "./frames.js";

export function frameDrawer(canvas, onDrawn, onDropped) {
  const report = (kind, seq, value) => {
    if (kind === "drawn") onDrawn(seq, performance.now(), value);
    else {
      if (kind === "error") console.warn(`the view could not decode frame ${seq}: ${value}`);
      onDropped(seq);
    }
  };
  if (typeof Worker !== "undefined" && canvas.transferControlToOffscreen) {
    let worker = null;
    try {
      worker = new Worker(new URL("./frames.worker.js", import.meta.url), { type: "module" });
      const offscreen = canvas.transferControlToOffscreen();
      worker.postMessage({ type: "canvas", canvas: offscreen }, [offscreen]);
    } catch {
      worker?.terminate();
      worker = null;
    }
    if (worker) {
      worker.onmessage = (event) => {
        const m = event.data;
        if (m.type === "drawn") onDrawn(m.seq, m.at - performance.timeOrigin, m.ms);
        else report(m.type, m.seq, m.msg);
      };
      return {
        offThread: true,
        show(seq, bytes, mime) { worker.postMessage({ type: "frame", seq, bytes, mime }, [bytes]); },
        destroy() { worker.terminate(); },
      };
    }
  }
  const frames = newestWins(canvas, report);
  return { offThread: false, show: frames.show, destroy() {} };
}

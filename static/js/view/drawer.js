// Where the live view's frames are decoded and drawn: in a worker where the
// browser can (frames.worker.js: OffscreenCanvas), else on the main thread.
// Either way one decode is in flight and the newest frame wins, so frames never
// queue up, and the canvas takes each frame's size (the page's CSS scales it to
// the view: a moving frame smaller than the view fills it too).
//
//   const drawer = frameDrawer(canvas, (seq, at, ms) => ..., (seq) => ...);
//   drawer.show(seq, blob);   // seq increasing; onDrawn(seq, at, ms) once it is on the
//                             // canvas (at: performance.now() of this page), or
//                             // onDropped(seq) if a newer frame replaced it first
//   drawer.offThread          // true when a worker draws
//   drawer.destroy();

export function frameDrawer(canvas, onDrawn, onDropped) {
  if (typeof Worker !== "undefined" && canvas.transferControlToOffscreen) {
    let worker = null;
    try {
      worker = new Worker(new URL("./frames.worker.js", import.meta.url));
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
        else if (m.type === "dropped") onDropped(m.seq);
        else if (m.type === "error") { console.warn(`the view could not decode frame ${m.seq}: ${m.msg}`); onDropped(m.seq); }
      };
      return {
        offThread: true,
        show(seq, blob) { worker.postMessage({ type: "frame", seq, blob }); },
        destroy() { worker.terminate(); },
      };
    }
  }
  return mainThreadDrawer(canvas, onDrawn, onDropped);
}

function mainThreadDrawer(canvas, onDrawn, onDropped) {
  const ctx = canvas.getContext("2d", { alpha: false });
  let waiting = null;
  let busy = false;
  async function drawWaiting() {
    busy = true;
    while (waiting) {
      const { seq, blob } = waiting;
      waiting = null;
      const started = performance.now();
      let bitmap;
      try {
        bitmap = await createImageBitmap(blob);
      } catch {
        onDropped(seq);
        continue;
      }
      if (canvas.width !== bitmap.width || canvas.height !== bitmap.height) {
        canvas.width = bitmap.width;
        canvas.height = bitmap.height;
      }
      ctx.drawImage(bitmap, 0, 0);
      bitmap.close();
      const now = performance.now();
      onDrawn(seq, now, now - started);
    }
    busy = false;
  }
  return {
    offThread: false,
    show(seq, blob) {
      if (waiting) onDropped(waiting.seq);
      waiting = { seq, blob };
      if (!busy) drawWaiting();
    },
    destroy() {},
  };
}

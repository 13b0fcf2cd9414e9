// Decoding and drawing the live view's frames, newest first: the one loop that
// both the worker (frames.worker.js, with an OffscreenCanvas) and the main-thread
// fallback (drawer.js) run.
//
// One decode in flight, newest wins: a frame that arrives while another is being
// decoded waits, and a newer one replaces it (the older is reported dropped), so a
// burst of frames never builds a queue. The canvas takes each frame's size: a
// moving frame smaller than the view is scaled up by the page's CSS.
//
// Frames come as ArrayBuffers (the WebSocket's binaryType "arraybuffer"): kept in
// this renderer process, where a Blob would go through the browser process's blob
// store and back (measured: bench/view.py, docs/rendering.md). WebCodecs'
// ImageDecoder decodes the bytes where the browser has it, else createImageBitmap.
//
//   const frames = newestWins(canvas, (kind, seq, ms) => ...);
//   frames.show(seq, bytes, "image/jpeg");  // kind: "drawn" (ms: decode + draw),
//                                           // "dropped", or "error" (ms: the message)

/** An ImageBitmap or VideoFrame of the encoded image (close() it when drawn). */
export async function decodeImage(bytes, type) {
  if (typeof ImageDecoder === "function") {
    const decoder = new ImageDecoder({ data: bytes, type });
    try {
      return (await decoder.decode()).image;
    } finally {
      decoder.close();
    }
  }
  return createImageBitmap(new Blob([bytes], { type }));
}

export function newestWins(canvas, report) {
  const ctx = canvas.getContext("2d", { alpha: false });
  let waiting = null; // the newest frame not yet decoded
  let busy = false;

  async function drawWaiting() {
    busy = true;
    while (waiting) {
      const { seq, bytes, type } = waiting;
      waiting = null;
      const started = performance.now();
      let image;
      try {
        image = await decodeImage(bytes, type);
      } catch (err) {
        report("error", seq, String(err));
        continue;
      }
      const width = image.displayWidth ?? image.width;
      const height = image.displayHeight ?? image.height;
      if (canvas.width !== width || canvas.height !== height) {
        canvas.width = width;
        canvas.height = height;
      }
      ctx.drawImage(image, 0, 0);
      image.close();
      report("drawn", seq, performance.now() - started);
    }
    busy = false;
  }

  return {
    show(seq, bytes, type) {
      if (waiting) report("dropped", waiting.seq);
      waiting = { seq, bytes, type };
      if (!busy) drawWaiting();
    },
  };
}

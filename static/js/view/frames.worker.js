// The live view's frames, decoded and drawn off the page's main thread.
//
// view.js hands this worker the view's canvas (transferControlToOffscreen) and
// then each frame's image as a Blob (posting a Blob copies nothing). Decoding a
// JPEG or PNG and drawing it take milliseconds per frame at projector sizes;
// done on the main thread they delay the pointer events the page must send, so
// the browser delivers fewer of them. Here the main thread only forwards bytes.
//
// One decode in flight, newest wins: a frame that arrives while another is being
// decoded waits, and a newer one replaces it (the older is reported "dropped"),
// so a burst of frames never builds a queue. The canvas takes each frame's size:
// a moving frame smaller than the view is scaled up by the page's CSS.
//
// Messages in:  {type: "canvas", canvas}            the OffscreenCanvas, once
//               {type: "frame", seq, blob}          a frame to show
// Messages out: {type: "drawn", seq, at, ms}        at: the time it was drawn, on the
//                                                   performance.timeOrigin + now() clock
//               {type: "dropped", seq}              replaced by a newer frame undrawn
//               {type: "error", seq, msg}           the image could not be decoded

let canvas = null;
let ctx = null;
let waiting = null; // the newest frame not yet decoded
let busy = false;

self.onmessage = (event) => {
  const m = event.data;
  if (m.type === "canvas") {
    canvas = m.canvas;
    ctx = canvas.getContext("2d", { alpha: false });
  } else if (m.type === "frame") {
    if (waiting) self.postMessage({ type: "dropped", seq: waiting.seq });
    waiting = m;
    if (!busy) drawWaiting();
  }
};

async function drawWaiting() {
  busy = true;
  while (waiting) {
    const { seq, blob } = waiting;
    waiting = null;
    const started = performance.now();
    let bitmap;
    try {
      bitmap = await createImageBitmap(blob);
    } catch (err) {
      self.postMessage({ type: "error", seq, msg: String(err) });
      continue;
    }
    if (canvas.width !== bitmap.width || canvas.height !== bitmap.height) {
      canvas.width = bitmap.width;
      canvas.height = bitmap.height;
    }
    ctx.drawImage(bitmap, 0, 0);
    bitmap.close();
    const now = performance.now();
    self.postMessage({ type: "drawn", seq, at: performance.timeOrigin + now, ms: now - started });
  }
  busy = false;
}

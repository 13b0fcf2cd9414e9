// The live view's frames, decoded and drawn off the page's main thread (a module
// worker running frames.js's loop on the view's OffscreenCanvas).
//
// Decoding a JPEG or PNG and drawing it take milliseconds per frame at projector
// sizes; done on the main thread they delay the pointer events the page must send,
// so the browser delivers fewer of them. Here the main thread only forwards bytes
// (transferred, not copied).
//
// Messages in:  {type: "canvas", canvas}              the OffscreenCanvas, once
//               {type: "frame", seq, bytes, mime}     a frame to show (bytes: ArrayBuffer)
// Messages out: {type: "drawn", seq, at, ms}          at: when it was drawn, on the
//                                                     performance.timeOrigin + now() clock
//               {type: "dropped", seq}                replaced by a newer frame undrawn
//               {type: "error", seq, msg}             the image could not be decoded
import { newestWins } from "./frames.js";

let frames = null;

function report(type, seq, value) {
  if (type === "drawn") self.postMessage({ type, seq, at: performance.timeOrigin + performance.now(), ms: value });
  else if (type === "error") self.postMessage({ type, seq, msg: value });
  else self.postMessage({ type, seq });
}

self.onmessage = (event) => {
  const m = event.data;
  if (m.type === "canvas") frames = newestWins(m.canvas, report);
  else if (m.type === "frame") frames?.show(m.seq, m.bytes, m.mime);
};

// mountView: the live 3D view of the "Hello World 3D" scene, as a reusable component.
//
// The picture is rendered by the server; this component only sends input
// and draws what comes back (docs/view-protocol.md). Embed it anywhere:
//
//   import { mountView } from "/js/view/view.js";
//   const view = mountView(document.querySelector("#here"), {
//     state,                        // optional: a scene state object to start from
//     onState(reply) { ... },       // every state reply: reply.state, .mode, .message, .frames
//   });
//   view.key("v"); view.reset(); view.setState(s); view.state; view.destroy();
//
// Options (all optional):
//   state       the contract's scene state {"version": 1, ...} to show first
//               (default: the server's initial scene)
//   url         the WebSocket URL (default: /api/v1/view on this page's server)
//   onState     (reply) => void, for each state reply (see the protocol doc)
//   onError     (error) => void, for each {type, msg} the server refused
//   onStatus    (text, kind) => void, connection status: "connected" (kind "ok"),
//               "disconnected (code: reason); reconnecting in 2.0 s" (kind "error")
//   keys        true (default): v, o, m, a and r work while the view has focus
//               (the lecture page binds them to the whole document instead);
//               on the focused view, arrows rotate, shift+arrows translate x/y
//               and PageUp/PageDown translate z (10 px drags), for keyboard users
//   follow      a room to follow (docs/presenting.md): the view shows the
//               room's frames and sends no input until detach(); present.js
//   onMessage   (reply) => void, for every server message (presenting, presenter_left...);
//               returning true says it was handled: no onError or onState for it
//   onOpen      (hello) => void, after each (re)connection's own messages are sent
//   onFollowInput (message) => void, input not sent because the view follows a room
//   testid      the canvas's data-testid (default "view")
//   label       the canvas's accessible name
//
// The element gets a <canvas> filling it. Stills are drawn at device pixels (CSS
// size x devicePixelRatio, at most the server's max side, 2048); moving frames
// may be smaller (the server's frame budget picks their size) and are scaled up
// to fill the view. Frames are decoded and drawn off the main thread where the
// browser can (drawer.js), so pointer input never waits for pixels. The element
// needs a size of its own (CSS); the class "view" of /css/app.css gives it one.
//
// The pieces, each a module of its own: the connection (connection.js), the
// outgoing messages and their flow control (dragwindow.js), pointer input
// (input.js), the drawing of frames (drawer.js) and the figures (stats.js).
//
// The returned controller:
//   key(k)            press a key: "v" eye, "o" object, "m" sky frame, "a" arcball
//   reset()           the initial scene
//   setState(state, extra)  show this state (the server checks it; onError if refused);
//                     extra: optional fields of the state message ({moving, matrices}: a
//                     playback frame of the animator, see docs/view-protocol.md)
//   still()           ask for a still (lossless, anti-aliased) frame now
//   handleKey(event)  apply a KeyboardEvent if it is one of the view's keys (or an
//                     arrow on the focused view); true if it was
//   state             the last state the server sent (null before the first)
//   reply             the last state reply
//   size              {width, height} of the last still in device pixels (the view's
//                     full size; moving frames may be smaller)
//   stats             timing figures (stats.js), for bench/view.py
//   canvas            the <canvas>
//   send(message)     send any protocol message (e.g. {type: "present"}); its id
//   detach()          stop following: an own view from the room's current state
//   following         the room followed, or null
//   destroy(why)      close the connection and remove the canvas; `why`, if given, is
//                     the connection's status from now on (onStatus, kind "error")

import { ViewSocket, defaultViewUrl } from "./connection.js";
import { frameDrawer } from "./drawer.js";
import { DragWindow } from "./dragwindow.js";
import { attachPointerInput } from "./input.js";
import { ViewStats } from "./stats.js";
import { decodesVideo, videoPlayer } from "./video.js";

export { MAX_OUTSTANDING } from "./dragwindow.js";

export const VIEW_KEYS = {
  v: "Cycle the eye: sky, cube 1, cube 2",
  o: "Cycle the object to move: sky, cube 1, cube 2",
  m: "Toggle the sky camera's frame: world-sky / sky-sky",
  a: "Arcball on / off",
  r: "Reset the scene",
};

// Keyboard drags on the focused view, for those who cannot drag: arrows rotate (a
// 10-pixel left drag at the centre), shift+arrows translate x/y, PageUp / PageDown z.
const ARROWS = { ArrowLeft: [-1, 0], ArrowRight: [1, 0], ArrowUp: [0, -1], ArrowDown: [0, 1], PageUp: [0, -1], PageDown: [0, 1] };
const KEY_STEP_PX = 10;

/** The down, drag and up of a keyboard drag for `event` on a view of `viewport`, or null. */
export function keyDrag(event, viewport) {
  const d = ARROWS[event.key];
  if (!d || !viewport) return null;
  const button = event.key.startsWith("Page") ? "middle" : event.shiftKey ? "right" : "left";
  const from = [viewport.width / 2, viewport.height / 2];
  const to = [from[0] + d[0] * KEY_STEP_PX, from[1] + d[1] * KEY_STEP_PX];
  return [{ type: "down", button, at: from }, { type: "drag", button, from, to }, { type: "up" }];
}

function makeCanvas(element, opts) {
  const canvas = document.createElement("canvas");
  canvas.className = "view-canvas";
  canvas.tabIndex = 0;
  canvas.setAttribute("role", "img");
  canvas.setAttribute("aria-label", opts.label);
  canvas.dataset.testid = opts.testid;
  canvas.width = 16;
  canvas.height = 16;
  element.appendChild(canvas);
  return canvas;
}

export function mountView(element, options = {}) {
  const opts = { keys: true, testid: "view", label: "3D view of the scene: drag to move the selected object", ...options };
  const canvas = makeCanvas(element, opts);
  const stats = new ViewStats();
  let initial = opts.state || null; // sent on (re)connection until the server has shown a state
  let lastState = null;
  let lastReply = null;
  let viewport = null;
  let frameSeq = 0;
  const showing = new Map(); // seq -> {reply, arrived} of the frames handed to the drawer
  let size = { width: 0, height: 0 };
  let following = opts.follow || null; // a follower sends nothing but detach (presenting: present.js)
  const ownUrl = opts.url || defaultViewUrl();

  const out = new DragWindow({
    transmit: (message) => socket.send(message),
    refuse(message) {
      if (!following || message.type === "detach") return false;
      opts.onFollowInput?.(message);
      return true;
    },
    onDragSent: (id, stamps) => stats.dragSent(id, stamps),
  });
  const send = (message) => out.send(message);

  // A follower that can decode H.264 gets the room's video while the presenter drags (video.js).
  const codecs = following && decodesVideo() ? "&codecs=h264,jpeg,png" : "";
  const socket = new ViewSocket(following ? `${ownUrl}?follow=${encodeURIComponent(following)}${codecs}` : ownUrl, {
    onOpen(hello) {
      // The state first: the server draws nothing until it has the viewport,
      // so the first frame is this state at this size.
      const state = lastState || initial;
      if (!following && state) send({ type: "state", state });
      if (!following) sendViewport(true);
      opts.onOpen?.(hello);
    },
    onMessage(reply, bytes) {
      const handled = opts.onMessage?.(reply) === true;
      out.acked(reply.input);
      if (handled) return;
      if (reply.type === "error") {
        opts.onError?.(reply.error);
        return;
      }
      if (reply.type !== "state") return;
      lastState = reply.state;
      lastReply = reply;
      initial = null;
      if (bytes) draw(reply, bytes);
      opts.onState?.(reply);
    },
    onStatus: (text, kind) => opts.onStatus?.(text, kind),
  });

  function draw(reply, bytes) {
    const seq = ++frameSeq;
    showing.set(seq, { reply, arrived: performance.now() });
    stats.arrived(reply, bytes);
    if (reply.image.format === "h264") video.push(reply.image, bytes, seq);
    else drawer.show(seq, bytes, `image/${reply.image.format}`);
  }

  // Video frames show over the canvas while they come; any picture the canvas draws (the
  // still after a drag, a JPEG while the video waits for a keyframe) hides them.
  const video = codecs ? videoPlayer(element, ({ seq, shownAt }) => {
    const frame = showing.get(seq);
    for (const [s, f] of showing) { // video frames up to this one: shown, or skipped by the player
      if (s > seq) break;
      if (f.reply.image.format === "h264") showing.delete(s);
    }
    if (frame) stats.drawn(frame.reply, frame.arrived, shownAt);
  }) : { push() {}, hide() {}, destroy() {}, stats: null };
  stats.video = video.stats;

  const drawer = frameDrawer(canvas, (seq, now) => {
    const frame = showing.get(seq);
    if (!frame) return;
    showing.delete(seq);
    if (frame.reply.image.still) size = { width: frame.reply.image.width, height: frame.reply.image.height };
    video.hide();
    stats.drawn(frame.reply, frame.arrived, now);
  }, (seq) => {
    showing.delete(seq);
    stats.dropped++;
  });
  stats.offThread = drawer.offThread;

  function sendViewport(force = false) {
    const width = Math.max(1, Math.round(element.clientWidth));
    const height = Math.max(1, Math.round(element.clientHeight));
    const dpr = Math.min(8, Math.max(0.25, window.devicePixelRatio || 1));
    if (following) return;
    // Without a connection, nothing is queued: onOpen sends the size the element has then,
    // and a size queued now would reach the server after that one, stale (the outbox goes
    // out after onOpen's messages), and stay (the next resize to the same size is skipped).
    if (!socket.ready) return;
    if (!force && viewport && viewport.width === width && viewport.height === height && viewport.dpr === dpr) return;
    viewport = { width, height, dpr };
    send({ type: "viewport", width, height, dpr });
  }

  const resize = new ResizeObserver(() => sendViewport());
  resize.observe(element);
  // A zoom or a move to another screen changes devicePixelRatio without a resize.
  const dprWatch = () => sendViewport();
  window.addEventListener("resize", dprWatch);

  const detachInput = attachPointerInput(canvas, {
    down(button, at) { send({ type: "down", button, at }); },
    drag(button, from, to, timeStamp) {
      stats.events++;
      out.drag(button, from, to, timeStamp);
    },
    up(timeStamp) {
      send({ type: "up" });
      stats.released(timeStamp);
    },
  });

  const controller = {
    key(k) {
      if (k === "r") return controller.reset();
      send({ type: "key", key: k });
    },
    reset() { send({ type: "reset" }); },
    setState(state, extra = {}) {
      send({ type: "state", state, ...extra }); // waits for the connection if there is none yet
    },
    still() { send({ type: "still" }); },
    send,
    detach() {
      if (!following) return;
      following = null;
      socket.url = ownUrl; // a reconnection from now on is an own view
      send({ type: "detach" }); // the server answers with a new hello: onOpen sends state and viewport
    },
    get following() { return following; },
    handleKey(event) {
      if (event.ctrlKey || event.metaKey || event.altKey) return false;
      const drag = event.target === canvas ? keyDrag(event, viewport) : null;
      if (drag) {
        event.preventDefault();
        drag.forEach(send);
        return true;
      }
      const k = event.key.length === 1 ? event.key.toLowerCase() : "";
      if (!(k in VIEW_KEYS)) return false;
      event.preventDefault();
      controller.key(k);
      return true;
    },
    get state() { return lastState; },
    get reply() { return lastReply; },
    get size() { return size; },
    stats,
    canvas,
    destroy(why) {
      socket.close();
      out.destroy();
      drawer.destroy();
      video.destroy();
      resize.disconnect();
      window.removeEventListener("resize", dprWatch);
      detachInput();
      canvas.remove();
      if (why) opts.onStatus?.(why, "error");
    },
  };
  if (opts.keys) canvas.addEventListener("keydown", (e) => controller.handleKey(e));
  return controller;
}

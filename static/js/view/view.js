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
//   onMessage   (reply) => void, for every server message (presenting, presenter_left...)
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
//   stats             timing figures (see ViewStats below), for bench/view.py
//   canvas            the <canvas>
//   send(message)     send any protocol message (e.g. {type: "present"}); its id
//   detach()          stop following: an own view from the room's current state
//   following         the room followed, or null
//   destroy()         close the connection and remove the canvas

import { ViewSocket, defaultViewUrl } from "./connection.js";
import { frameDrawer } from "./drawer.js";
import { attachPointerInput } from "./input.js";

// Client-side flow control (docs/view-protocol.md): at most this many messages
// sent and not yet included in a reply. Drags beyond it wait here and merge
// (from the last sent position to the newest), so a slow or busy server never
// has a backlog of input to read: the next frame shows the newest position.
export const MAX_OUTSTANDING = 8;

export const VIEW_KEYS = {
  v: "Cycle the eye: sky, cube 1, cube 2",
  o: "Cycle the object to move: sky, cube 1, cube 2",
  m: "Toggle the sky camera's frame: world-sky / sky-sky",
  a: "Arcball on / off",
  r: "Reset the scene",
};

/**
 * Timing figures of one view, measured in the page (performance.now() clock).
 *   events        drag messages sent (pointer events, after merging)
 *   frames        moving (JPEG) frames drawn
 *   stills        still (PNG) frames drawn
 *   dropped       frames replaced by a newer one before they could be drawn
 *   bytes         image bytes received (all frames)
 *   movingBytes   image bytes of the moving frames received
 *   latencies     ms from each drag's pointer event timeStamp to the frame that showed it
 *   stillDelays   ms from each pointer release (its timeStamp) to the still drawn after it
 *   drawMs        ms from each frame's bytes arriving to it being drawn (decode + draw)
 *   arrivals      ms from each drag's pointer event timeStamp to its frame's bytes arriving
 *                 (the page's send, the network and the server: latencies minus drawing)
 *   serverMs      each moving frame's time in the server, from reading its newest input to
 *                 sending it (image.server_ms; image.render_ms of it is queue + draw + encode)
 *   renderMs      each moving frame's image.render_ms
 *   scales        each moving frame's linear scale of the view (image.scale)
 *   offThread     true when a worker decodes and draws the frames
 */
class ViewStats {
  constructor() { this.clear(); }
  clear() {
    this.events = 0;
    this.frames = 0;
    this.stills = 0;
    this.dropped = 0;
    this.bytes = 0;
    this.movingBytes = 0;
    this.latencies = [];
    this.stillDelays = [];
    this.drawMs = [];
    this.arrivals = [];
    this.serverMs = [];
    this.renderMs = [];
    this.scales = [];
  }
  keep(list, value) {
    list.push(value);
    if (list.length > 10000) list.splice(0, list.length - 10000);
  }
}

export function mountView(element, options = {}) {
  const opts = { keys: true, testid: "view", label: "3D view of the scene: drag to move the selected object", ...options };
  const canvas = document.createElement("canvas");
  canvas.className = "view-canvas";
  canvas.tabIndex = 0;
  canvas.setAttribute("role", "img");
  canvas.setAttribute("aria-label", opts.label);
  canvas.dataset.testid = opts.testid;
  canvas.width = 16;
  canvas.height = 16;
  element.appendChild(canvas);

  const stats = new ViewStats();
  let nextId = 1;
  let initial = opts.state || null; // sent on (re)connection until the server has shown a state
  let lastState = null;
  let lastReply = null;
  let viewport = null;
  const sent = new Map(); // id -> the pointer events' timeStamps of a drag not yet shown
  let acked = 0; // the newest "input" of a reply: every message up to it is applied
  let held = null; // a drag waiting for the window: {button, from, to, stamps}
  let release = null; // {id, lastDrag, timeStamp} of the last pointer release awaiting its still
  let frameSeq = 0;
  const showing = new Map(); // seq -> {reply, arrived} of the frames handed to the drawer
  let size = { width: 0, height: 0 };
  let lastDragId = 0;
  let stillInput = -1; // the input of the last still drawn
  let following = opts.follow || null; // a follower sends nothing but detach (presenting: present.js)
  const ownUrl = opts.url || defaultViewUrl();

  const socket = new ViewSocket(following ? `${ownUrl}?follow=${encodeURIComponent(following)}` : ownUrl, {
    onOpen(hello) {
      // The state first: the server draws nothing until it has the viewport,
      // so the first frame is this state at this size.
      const state = lastState || initial;
      if (!following && state) send({ type: "state", state });
      if (!following) sendViewport(true);
      opts.onOpen?.(hello);
    },
    onMessage(reply, bytes) {
      opts.onMessage?.(reply);
      if (reply.input != null && reply.input > acked) acked = reply.input;
      if (held && nextId - 1 - acked < MAX_OUTSTANDING) flushHeld();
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

  function send(message) {
    if (held) flushHeld(); // keep the order: a held drag goes before anything newer
    return sendNow(message);
  }

  function sendNow(message) {
    if (following && message.type !== "detach") {
      opts.onFollowInput?.(message);
      return 0;
    }
    message.id = nextId++;
    socket.send(message);
    return message.id;
  }

  function flushHeld() {
    const h = held;
    held = null;
    const id = sendNow({ type: "drag", button: h.button, from: h.from, to: h.to });
    lastDragId = id;
    sent.set(id, h.stamps);
    if (sent.size > 1000) sent.delete(sent.keys().next().value);
  }

  function draw(reply, bytes) {
    const seq = ++frameSeq;
    showing.set(seq, { reply, arrived: performance.now() });
    stats.bytes += bytes.byteLength;
    if (!reply.image.still) stats.movingBytes += bytes.byteLength;
    drawer.show(seq, bytes, `image/${reply.image.format}`);
  }

  function dropped(seq) {
    showing.delete(seq);
    stats.dropped++;
  }

  // A frame is on the canvas: account for the input it shows.
  function drawn(seq, now) {
    const frame = showing.get(seq);
    if (!frame) return;
    showing.delete(seq);
    const reply = frame.reply;
    if (reply.image.still) size = { width: reply.image.width, height: reply.image.height };
    stats.keep(stats.drawMs, now - frame.arrived);
    const shown = reply.input ?? -1;
    for (const [id, stamps] of sent) {
      if (id > shown) break; // Map keeps insertion (= id) order
      for (const t of stamps) {
        stats.keep(stats.latencies, now - t);
        stats.keep(stats.arrivals, frame.arrived - t);
      }
      sent.delete(id);
    }
    if (reply.image.still) {
      stats.stills++;
      stillInput = shown;
      if (release && shown >= release.lastDrag) { // a still showing every drag before the release
        stats.keep(stats.stillDelays, now - release.timeStamp);
        release = null;
      }
    } else {
      stats.frames++;
      stats.keep(stats.serverMs, reply.image.server_ms ?? NaN);
      stats.keep(stats.renderMs, reply.image.render_ms ?? NaN);
      stats.keep(stats.scales, reply.image.scale ?? 1);
    }
  }

  const drawer = frameDrawer(canvas, drawn, dropped);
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
      if (held && held.button === button) {
        held.to = to; // merged: from the last position sent to the newest
        held.stamps.push(timeStamp);
      } else {
        if (held) flushHeld();
        held = { button, from, to, stamps: [timeStamp] };
      }
      if (nextId - 1 - acked < MAX_OUTSTANDING) flushHeld();
    },
    up(timeStamp) {
      const id = send({ type: "up" });
      // The pointer rested before the release: its still is on screen already.
      if (stillInput >= lastDragId) stats.keep(stats.stillDelays, 0);
      else release = { id, lastDrag: lastDragId, timeStamp };
    },
  });

  // Keyboard drags on the focused view, for those who cannot drag: arrows
  // rotate (a 10-pixel left drag at the centre), shift+arrows translate x/y,
  // PageUp / PageDown translate z.
  const ARROWS = { ArrowLeft: [-1, 0], ArrowRight: [1, 0], ArrowUp: [0, -1], ArrowDown: [0, 1], PageUp: [0, -1], PageDown: [0, 1] };
  const KEY_STEP_PX = 10;
  function keyDrag(event) {
    const d = ARROWS[event.key];
    if (!d || !viewport) return false;
    event.preventDefault();
    const button = event.key.startsWith("Page") ? "middle" : event.shiftKey ? "right" : "left";
    const from = [viewport.width / 2, viewport.height / 2];
    const to = [from[0] + d[0] * KEY_STEP_PX, from[1] + d[1] * KEY_STEP_PX];
    send({ type: "down", button, at: from });
    send({ type: "drag", button, from, to });
    send({ type: "up" });
    return true;
  }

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
      if (event.target === canvas && keyDrag(event)) return true;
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
    destroy() {
      socket.close();
      drawer.destroy();
      resize.disconnect();
      window.removeEventListener("resize", dprWatch);
      detachInput();
      canvas.remove();
    },
  };
  if (opts.keys) canvas.addEventListener("keydown", (e) => controller.handleKey(e));
  return controller;
}

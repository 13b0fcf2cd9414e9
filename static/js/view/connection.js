// The WebSocket of the live view (docs/view-protocol.md), with reconnection.
//
// ViewSocket knows the protocol's framing and nothing about pixels: it sends
// JSON messages, and hands each reply to onMessage(reply, imageBytes). It asks
// for packed frames (?frames=packed): each frame comes as one binary message,
// its state reply first (unpackFrame). A server that does not pack sends a
// state reply whose "image" is not null and then the image as a binary
// message; the two are delivered together either way. If the connection drops, it
// reconnects and calls onOpen again, so the owner can resend its viewport and
// state (the server keeps nothing between connections: the state lives in the
// page and in the URL). Messages sent while there is no connection wait, and
// go out after onOpen's (a key pressed during a reconnection is not lost).
//
// Reconnecting backs off exponentially (0.5 s, 1 s, 2 s ... up to 30 s, each
// +-25% at random so that a lecture hall does not reconnect in step after a
// restart), and the status says when the next try is. The count of failures
// is forgotten only once a connection has stayed up for HEALTHY_MS: a server
// that accepts and then closes at once (a state it refuses, a full server) is
// not hammered every 250 ms.

const OUTBOX_LIMIT = 256;
export const FIRST_RETRY_MS = 500;
export const MAX_RETRY_MS = 30000;
const HEALTHY_MS = 10000;
// Close codes by which the server says no (docs/view-protocol.md): trying again
// soon would only be refused again, so the first retry waits longer.
const REFUSED = [1008, 1009, 1013];
const REFUSED_RETRY_MS = 3000;

/** The delay before reconnection attempt number `failures` (1, 2, ...), before jitter. */
export function retryDelay(failures, code) {
  const delay = Math.min(MAX_RETRY_MS, FIRST_RETRY_MS * 2 ** (failures - 1));
  return REFUSED.includes(code) ? Math.max(delay, REFUSED_RETRY_MS) : delay;
}

/** The URL with ?frames=packed added (docs/view-protocol.md: "Packed frames"). */
export function packedUrl(url) {
  const u = new URL(url, location.href);
  u.searchParams.set("frames", "packed");
  return u.href;
}

/** A packed frame's {reply, image}: the reply's length (4 bytes, big-endian), the reply
 * (JSON, UTF-8), the image's bytes (an ArrayBuffer of their own). */
export function unpackFrame(buffer) {
  const length = new DataView(buffer).getUint32(0);
  const reply = JSON.parse(new TextDecoder().decode(new Uint8Array(buffer, 4, length)));
  return { reply, image: buffer.slice(4 + length) };
}

export class ViewSocket {
  /**
   * @param {string} url        ws:// or wss:// URL of /api/v1/view
   * @param {object} handlers   {onOpen(hello), onMessage(reply, bytes: ArrayBuffer|null), onClose(event),
   *                            onStatus(text, kind): kind "ok" or "error"}
   */
  constructor(url, handlers) {
    this.url = url;
    this.handlers = handlers;
    this.ws = null;
    this.closed = false; // closed by the owner: no reconnection
    this.failures = 0; // connections in a row that did not stay up for HEALTHY_MS
    this.openedAt = null;
    this.waitingImage = null; // the state reply whose image comes next
    this.outbox = []; // messages sent while not connected
    this.open();
  }

  open() {
    const ws = new WebSocket(packedUrl(this.url));
    this.ws = ws;
    this.waitingHello = true; // until the hello, messages wait (onOpen's go first)
    // ArrayBuffers stay in this process (a Blob goes through the browser's blob store):
    // the drawer hands them to its worker without a copy (frames.js).
    ws.binaryType = "arraybuffer";
    ws.onmessage = (event) => this.receive(event.data);
    ws.onclose = (event) => {
      this.waitingImage = null;
      if (this.ws !== ws) return;
      this.ws = null;
      this.handlers.onClose?.(event);
      if (this.closed) return;
      if (this.openedAt !== null && performance.now() - this.openedAt >= HEALTHY_MS) this.failures = 0;
      this.openedAt = null;
      this.failures++;
      const delay = retryDelay(this.failures, event.code) * (0.75 + 0.5 * Math.random());
      const why = `${event.code}${event.reason ? ": " + event.reason : ""}`;
      this.handlers.onStatus?.(`disconnected (${why}); reconnecting in ${(delay / 1000).toFixed(1)} s`, "error");
      this.timer = setTimeout(() => this.open(), delay);
    };
  }

  receive(data) {
    if (typeof data !== "string") {
      const reply = this.waitingImage;
      this.waitingImage = null;
      if (reply) { // the image of the state reply before it (a server that does not pack)
        this.handlers.onMessage?.(reply, data);
      } else { // a packed frame: its state reply and its image
        const frame = unpackFrame(data);
        this.handlers.onMessage?.(frame.reply, frame.image);
      }
      return;
    }
    const reply = JSON.parse(data);
    if (reply.type === "hello") {
      this.waitingHello = false;
      this.openedAt = performance.now();
      this.handlers.onStatus?.("connected", "ok");
      this.handlers.onOpen?.(reply);
      const waiting = this.outbox;
      this.outbox = [];
      for (const message of waiting) this.send(message);
    } else if (reply.type === "state" && reply.image) {
      this.waitingImage = reply;
    } else {
      this.handlers.onMessage?.(reply, null);
    }
  }

  /** Send one message (an object with "type"); it waits if there is no connection now. */
  send(message) {
    if (!this.ready) {
      this.outbox.push(message);
      if (this.outbox.length > OUTBOX_LIMIT) this.outbox.shift();
      return;
    }
    this.ws.send(JSON.stringify(message));
  }

  get connected() {
    return !!this.ws && this.ws.readyState === WebSocket.OPEN;
  }

  /** True when send() goes out at once (connected, hello received); else it waits in the outbox. */
  get ready() {
    return this.connected && !this.waitingHello;
  }

  close() {
    this.closed = true;
    clearTimeout(this.timer);
    if (this.ws) this.ws.close(1000, "page closed the view");
    this.ws = null;
  }
}

/** The view's WebSocket URL on the server that served this page. */
export function defaultViewUrl(path = "/api/v1/view") {
  const scheme = location.protocol === "https:" ? "wss:" : "ws:";
  return `${scheme}//${location.host}${path}`;
}

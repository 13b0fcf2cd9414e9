// The WebSocket of the live view (docs/view-protocol.md), with reconnection.
//
// ViewSocket knows the protocol's framing and nothing about pixels: it sends
// JSON messages, and hands each reply to onMessage(reply, imageBlob). A state
// reply whose "image" is not null is followed by one binary message, the
// image; the two are delivered together. If the connection drops, it
// reconnects with a growing delay and calls onOpen again, so the owner can
// resend its viewport and state (the server keeps nothing between
// connections: the state lives in the page and in the URL). Messages sent
// while there is no connection wait, and go out after onOpen's (a key pressed
// during a reconnection is not lost).

const OUTBOX_LIMIT = 256;

export class ViewSocket {
  /**
   * @param {string} url        ws:// or wss:// URL of /api/v1/view
   * @param {object} handlers   {onOpen(hello), onMessage(reply, blob|null), onClose(event), onStatus(text)}
   */
  constructor(url, handlers) {
    this.url = url;
    this.handlers = handlers;
    this.ws = null;
    this.closed = false; // closed by the owner: no reconnection
    this.retryMs = 250;
    this.waitingImage = null; // the state reply whose image comes next
    this.outbox = []; // messages sent while not connected
    this.open();
  }

  open() {
    const ws = new WebSocket(this.url);
    this.ws = ws;
    this.waitingHello = true; // until the hello, messages wait (onOpen's go first)
    ws.binaryType = "blob"; // createImageBitmap takes a Blob without a copy into JS
    ws.onmessage = (event) => this.receive(event.data);
    ws.onclose = (event) => {
      this.waitingImage = null;
      if (this.ws !== ws) return;
      this.ws = null;
      this.handlers.onClose?.(event);
      if (this.closed) return;
      // 1008 / 1009 / 1013 are the server saying no (docs/view-protocol.md);
      // trying again at once would only be refused again, so wait longer.
      const refused = [1008, 1009, 1013].includes(event.code);
      const delay = refused ? Math.max(this.retryMs, 3000) : this.retryMs;
      this.handlers.onStatus?.(`disconnected (${event.code}${event.reason ? ": " + event.reason : ""}); reconnecting`);
      this.retryMs = Math.min(this.retryMs * 2, 8000);
      this.timer = setTimeout(() => this.open(), delay);
    };
  }

  receive(data) {
    if (typeof data !== "string") {
      const reply = this.waitingImage;
      this.waitingImage = null;
      if (reply) this.handlers.onMessage?.(reply, data);
      return;
    }
    const reply = JSON.parse(data);
    if (reply.type === "hello") {
      this.waitingHello = false;
      this.retryMs = 250;
      this.handlers.onStatus?.("connected");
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
    if (!this.connected || this.waitingHello) {
      this.outbox.push(message);
      if (this.outbox.length > OUTBOX_LIMIT) this.outbox.shift();
      return;
    }
    this.ws.send(JSON.stringify(message));
  }

  get connected() {
    return !!this.ws && this.ws.readyState === WebSocket.OPEN;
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

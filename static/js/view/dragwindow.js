// The view's outgoing messages and their flow control: ids, and the drag window.
//
// Client-side flow control (docs/view-protocol.md): at most MAX_OUTSTANDING
// messages sent and not yet included in a reply, and drags at least MIN_GAP_MS
// apart. A drag beyond either waits here and merges with the next ones (from the
// last position sent to the newest), so a slow server never has a backlog of
// input to read and a 1000 Hz mouse never floods its rate limit: the next frame
// shows the newest position. Every other message first sends a waiting drag, so
// the order is kept. This is the only place where input is merged.
//
//   const out = new DragWindow({ transmit: (m) => socket.send(m), onDragSent(id, stamps) {...} });
//   out.send({ type: "key", key: "v" });   // its id
//   out.drag("left", [10, 10], [12, 10], event.timeStamp);
//   out.acked(reply.input);                // a reply includes every message up to this id

export const MAX_OUTSTANDING = 8;
export const MIN_GAP_MS = 4;

export class DragWindow {
  /**
   * transmit(message)      sends one message (with its id) to the server
   * refuse(message)        true: the message is not sent (its id is 0): a follower's input
   * onDragSent(id, stamps) a drag went out: the pointer events' timeStamps it merges
   */
  constructor({ transmit, refuse = () => false, onDragSent = () => {}, maxOutstanding = MAX_OUTSTANDING,
    minGapMs = MIN_GAP_MS, now = () => performance.now() }) {
    Object.assign(this, { transmit, refuse, onDragSent, maxOutstanding, minGapMs, now });
    this.nextId = 1;
    this.ackedId = 0; // the newest "input" of a reply: every message up to it is applied
    this.held = null; // a drag waiting: {button, from, to, stamps}
    this.lastDragId = 0;
    this.sentAt = -Infinity; // when the last drag went out
    this.timer = null;
  }

  get outstanding() { return this.nextId - 1 - this.ackedId; }

  /** Send `message` after any waiting drag; its id (0 if refused). */
  send(message) {
    if (this.held) this.flush();
    return this.#sendNow(message);
  }

  /** A drag of `button` from `from` to `to` (CSS pixels), sent now or merged into the waiting one. */
  drag(button, from, to, timeStamp) {
    if (this.held && this.held.button === button) {
      this.held.to = to;
      this.held.stamps.push(timeStamp);
    } else {
      if (this.held) this.flush();
      this.held = { button, from, to, stamps: [timeStamp] };
    }
    this.#release();
  }

  /** A reply says every message up to `input` is applied: the window opens. */
  acked(input) {
    if (input != null && input > this.ackedId) this.ackedId = input;
    this.#release();
  }

  /** Send the waiting drag now, whatever the window says. */
  flush() {
    clearTimeout(this.timer);
    this.timer = null;
    const h = this.held;
    if (!h) return;
    this.held = null;
    const id = this.#sendNow({ type: "drag", button: h.button, from: h.from, to: h.to });
    this.lastDragId = id;
    this.sentAt = this.now();
    this.onDragSent(id, h.stamps);
  }

  /** Stop the timer (the view is gone). */
  destroy() {
    clearTimeout(this.timer);
    this.timer = null;
  }

  #release() {
    if (!this.held || this.outstanding >= this.maxOutstanding) return;
    const wait = this.minGapMs - (this.now() - this.sentAt);
    if (wait <= 0) this.flush();
    else if (!this.timer) this.timer = setTimeout(() => { this.timer = null; this.#release(); }, wait);
  }

  #sendNow(message) {
    if (this.refuse(message)) return 0;
    message.id = this.nextId++;
    this.transmit(message);
    return message.id;
  }
}

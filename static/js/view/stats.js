// Timing figures of one live view, measured in the page (performance.now() clock),
// for the tests and bench/view.py (window.__viewStats).
//
//   events        drag messages sent (pointer events, after merging)
//   frames        moving (JPEG) frames drawn
//   stills        still (PNG) frames drawn
//   dropped       frames replaced by a newer one before they could be drawn
//   bytes         image bytes received (all frames)
//   movingBytes   image bytes of the moving frames received
//   latencies     ms from each drag's pointer event timeStamp to the frame that showed it
//   stillDelays   ms from each pointer release (its timeStamp) to the still drawn after it
//   drawMs        ms from each frame's bytes arriving to it being drawn (decode + draw)
//   arrivals      ms from each drag's pointer event timeStamp to its frame's bytes arriving
//                 (the page's send, the network and the server: latencies minus drawing)
//   serverMs      each moving frame's time in the server, from reading its newest input to
//                 sending it (image.server_ms; image.render_ms of it is queue + draw + encode)
//   renderMs      each moving frame's image.render_ms
//   scales        each moving frame's linear scale of the view (image.scale)
//   offThread     true when a worker decodes and draws the frames
//
// The view tells it what happens (dragSent, released, arrived, drawn, dropped); it
// matches each frame drawn to the input it shows (a reply's "input" id).

/** Lists keep at most this many figures (the newest). */
export const KEEP = 10000;

export class ViewStats {
  #sent = new Map(); // drag id -> the pointer events' timeStamps, not yet shown
  #release = null; // {lastDrag, timeStamp} of the last release awaiting its still
  #lastDragId = 0;
  #stillInput = -1; // the input of the last still drawn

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
    if (list.length > KEEP) list.splice(0, list.length - KEEP);
  }

  /** A drag message `id` went out, merging pointer events of these timeStamps. */
  dragSent(id, stamps) {
    this.#lastDragId = id;
    this.#sent.set(id, stamps);
    if (this.#sent.size > 1000) this.#sent.delete(this.#sent.keys().next().value);
  }

  /** The pointer was released at `timeStamp`: the still after it is timed. */
  released(timeStamp) {
    // The pointer rested before the release: its still is on screen already.
    if (this.#stillInput >= this.#lastDragId) this.keep(this.stillDelays, 0);
    else this.#release = { lastDrag: this.#lastDragId, timeStamp };
  }

  /** A frame's bytes arrived. */
  arrived(reply, bytes) {
    this.bytes += bytes.byteLength;
    if (!reply.image.still) this.movingBytes += bytes.byteLength;
  }

  /** A frame that arrived at `arrived` is on the canvas at `now`: account for the input it shows. */
  drawn(reply, arrived, now) {
    this.keep(this.drawMs, now - arrived);
    const shown = reply.input ?? -1;
    for (const [id, stamps] of this.#sent) {
      if (id > shown) break; // Map keeps insertion (= id) order
      for (const t of stamps) {
        this.keep(this.latencies, now - t);
        this.keep(this.arrivals, arrived - t);
      }
      this.#sent.delete(id);
    }
    if (reply.image.still) {
      this.stills++;
      this.#stillInput = shown;
      if (this.#release && shown >= this.#release.lastDrag) { // a still showing every drag before the release
        this.keep(this.stillDelays, now - this.#release.timeStamp);
        this.#release = null;
      }
    } else {
      this.frames++;
      this.keep(this.serverMs, reply.image.server_ms ?? NaN);
      this.keep(this.renderMs, reply.image.render_ms ?? NaN);
      this.keep(this.scales, reply.image.scale ?? 1);
    }
  }
}

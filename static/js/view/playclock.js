// The animator's playback clock: which frame to show now, and its samples fetched ahead.
//
// Playback runs t from 1 to m - 2 (the first and last keyframes are control points
// only); frame f, at FPS a second, shows t = 1 + f / perSegment. The samples come
// from the server (POST /api/v1/keyframes/sample) CHUNK frames at a time, so a
// request's cost stays within the server's limit of 2,048 samples (a matrix lerp
// one counting three); the next chunk is asked for while this one plays. The clock
// starts with the first frames in hand, and a change of speed keeps the t shown.
//
//   const clock = new PlayClock({ frames, method, ms, sample: (body) => fetchJson(body) });
//   const step = clock.advance(performance.now()); // null, or {sample: {t, rbts, matrices}, end}

export const FPS = 60;
export const CHUNK = 200;

export class PlayClock {
  /**
   * frames   the keyframes ([[sky, cube1, cube2] RBTs]); method, ms: as the animator's
   * sample   (body) => Promise of the reply of POST /keyframes/sample for {keyframes, method, t}
   * onError  (error) => void, a chunk could not be fetched
   * onFetched (ms) => void, a chunk arrived after ms
   */
  constructor({ frames, method, ms, sample, onError = () => {}, onFetched = () => {} }) {
    Object.assign(this, { frames, method, ms, sample, onError, onFetched });
    this.chunks = new Map(); // chunk number -> {ready, samples}
    this.t0 = null; // performance.now() of frame 0 (null until the first chunk is in)
    this.last = null; // the sample shown last
    this.shownT = 1;
    this.stopped = false;
  }

  get perSegment() { return Math.max(1, Math.round((FPS * this.ms) / 1000)); }
  get frameCount() { return (this.frames.length - 3) * this.perSegment + 1; }

  /** The frame due at `now`. */
  frameAt(now) {
    return Math.min(this.frameCount - 1, Math.floor(((now - this.t0) * FPS) / 1000));
  }

  /** What to show at `now`: a new sample ({sample, end}: end for the last frame), or null. */
  advance(now) {
    if (this.t0 === null) { // the clock starts with the first frames in hand
      if (!this.chunk(0).ready) return null;
      this.t0 = now;
    }
    const f = this.frameAt(now);
    const c = Math.floor(f / CHUNK);
    const got = this.chunk(c);
    if (!got.ready) return null; // the last frame stays until these arrive (after a change of method or speed)
    if ((c + 1) * CHUNK < this.frameCount) this.chunk(c + 1); // the next one, while this one plays
    const sample = got.samples[f - c * CHUNK];
    if (sample === this.last) return null;
    this.last = sample;
    this.shownT = sample.t;
    return { sample, end: f === this.frameCount - 1 };
  }

  /** Another time between keyframes: the samples are asked for again, from the t shown. */
  setMs(ms, now) {
    const t = this.shownT;
    this.ms = ms;
    this.chunks.clear();
    this.t0 = now - (t - 1) * ms;
  }

  /** Another interpolation method: the samples are asked for again. */
  setMethod(method) {
    this.method = method;
    this.chunks.clear();
  }

  /** Chunk `c`'s entry, asked for if it was not. */
  chunk(c) {
    let got = this.chunks.get(c);
    if (got) return got;
    const per = this.perSegment;
    const first = c * CHUNK;
    const t = Array.from({ length: Math.min(CHUNK, this.frameCount - first) }, (_, k) => 1 + (first + k) / per);
    const asked = performance.now();
    got = { ready: false, samples: null };
    this.chunks.set(c, got);
    this.sample({ keyframes: this.frames, method: this.method, t }).then((body) => {
      got.samples = body.result.map((rbts, k) => ({ t: t[k], rbts, matrices: body.matrices?.[k] }));
      got.ready = true;
      this.onFetched(performance.now() - asked);
    }).catch((e) => { if (!this.stopped) this.onError(e); });
    return got;
  }
}

// Video frames for a follower (docs/presenting.md, "Frames as video").
//
// While the presenter drags, a follower that can decode H.264 gets the room's
// video stream instead of JPEGs: each frame a state reply whose image is
// {format: "h264", width, height, key, seq, track} and an access unit (Annex B,
// SPS and PPS before every keyframe). The still after a drag stays a PNG, drawn
// by the view's own canvas; the video shows over it only while frames move.
//
//   import { videoCodecs, videoPlayer } from "/js/view/video.js";
//   const codecs = await videoCodecs();          // ["h264"] or [] (then JPEG/PNG only)
//   const player = videoPlayer(viewElement, (meta) => ...);  // meta: a frame is shown
//   player.push(image, bytes, tag);              // a video frame from the server (tag: the
//                                                // caller's, given back in meta.seq when shown)
//   player.hide();                               // a still is drawn: the canvas again
//
// Two ways to decode, the fastest the page has:
// - WebCodecs (VideoDecoder) where it exists: only in a secure context (https,
//   or http://localhost). It decodes each access unit as it comes; the frame is
//   drawn on an overlay canvas.
// - Media Source Extensions otherwise (ManagedMediaSource on iPhone Safari 17.1+):
//   they work on plain http, the follower's usual case on a hall's network
//   (http://192.168.x.y:8000 is not a secure context). The page writes each
//   frame as a fragment of an MP4 file (one moof + mdat) into a SourceBuffer,
//   and keeps the <video> at the buffered end: playback rate a little above 1
//   when it lags, a jump when it lags far, and the buffer trimmed behind it.

const MIME = (codec) => `video/mp4; codecs="${codec}"`;
//: The codec string asked of the browser before any stream is seen (High, level 4.0).
const PROBE = "avc1.640028";
//: Seconds of video kept behind the playback position; lag at which playback speeds
//: up, and at which it jumps to the newest frame.
const KEEP_S = 2;
const LAG_FAST_S = 0.06;
const LAG_JUMP_S = 0.3;

function mediaSourceClass() {
  return globalThis.ManagedMediaSource || globalThis.MediaSource || null;
}

/** Whether this page can play the room's H.264 (asked synchronously, before connecting):
 * Media Source Extensions say so on plain http and https alike; WebCodecs, where it
 * exists, decodes what MSE plays. */
export function decodesVideo() {
  const MS = mediaSourceClass();
  return Boolean(MS && MS.isTypeSupported(MIME(PROBE)));
}

/** The video encodings this page can decode, best first: ["h264"] or []. */
export async function videoCodecs() {
  if (typeof VideoDecoder === "function") {
    try {
      const { supported } = await VideoDecoder.isConfigSupported({ codec: PROBE, optimizeForLatency: true });
      if (supported) return ["h264"];
    } catch { /* fall through to MSE */ }
  }
  const MS = mediaSourceClass();
  return MS && MS.isTypeSupported(MIME(PROBE)) ? ["h264"] : [];
}

// ------------------------------------------------------------------ H.264

/** The NAL units of an Annex B access unit (start codes removed), as subarrays. */
export function nalUnits(bytes) {
  const units = [];
  let start = -1;
  for (let i = 0; i + 2 < bytes.length; i++) {
    if (bytes[i] === 0 && bytes[i + 1] === 0 && bytes[i + 2] === 1) {
      if (start >= 0) units.push(bytes.subarray(start, i > 0 && bytes[i - 1] === 0 ? i - 1 : i));
      start = i + 3;
      i += 2;
    }
  }
  if (start >= 0) units.push(bytes.subarray(start));
  return units.filter((u) => u.length > 0);
}

/** avc1.PPCCLL from a sequence parameter set (profile, constraints, level). */
export function codecString(sps) {
  const hex = (b) => b.toString(16).padStart(2, "0");
  return `avc1.${hex(sps[1])}${hex(sps[2])}${hex(sps[3])}`;
}

// ------------------------------------------------------------------ fragmented MP4

function box(type, ...parts) {
  const size = 8 + parts.reduce((n, p) => n + p.length, 0);
  const out = new Uint8Array(size);
  const view = new DataView(out.buffer);
  view.setUint32(0, size);
  for (let i = 0; i < 4; i++) out[4 + i] = type.charCodeAt(i);
  let at = 8;
  for (const p of parts) {
    out.set(p, at);
    at += p.length;
  }
  return out;
}

function bytesOf(...values) { // [bits, value] pairs, big-endian
  const size = values.reduce((n, [bits]) => n + bits / 8, 0);
  const out = new Uint8Array(size);
  const view = new DataView(out.buffer);
  let at = 0;
  for (const [bits, v] of values) {
    if (bits === 8) view.setUint8(at, v);
    else if (bits === 16) view.setUint16(at, v);
    else if (bits === 32) view.setUint32(at, v);
    else view.setBigUint64(at, BigInt(v));
    at += bits / 8;
  }
  return out;
}

const MATRIX = bytesOf([32, 0x10000], [32, 0], [32, 0], [32, 0], [32, 0x10000], [32, 0], [32, 0], [32, 0], [32, 0x40000000]);
const TIMESCALE = 90000;
const FRAME_TICKS = TIMESCALE / 60;

/** The init segment (ftyp + moov) of one H.264 track of this size. */
export function initSegment(width, height, sps, pps) {
  const full = (type, version, flags, ...parts) => box(type, bytesOf([8, version], [8, flags >> 16], [16, flags & 0xffff]), ...parts);
  const avcC = box("avcC", bytesOf([8, 1], [8, sps[1]], [8, sps[2]], [8, sps[3]], [8, 0xff], [8, 0xe1], [16, sps.length]), sps,
    bytesOf([8, 1], [16, pps.length]), pps);
  const avc1 = box("avc1", new Uint8Array(6), bytesOf([16, 1], [16, 0], [16, 0], [32, 0], [32, 0], [32, 0],
    [16, width], [16, height], [32, 0x480000], [32, 0x480000], [32, 0], [16, 1]), new Uint8Array(32),
  bytesOf([16, 0x18], [16, 0xffff]), avcC);
  const stbl = box("stbl", full("stsd", 0, 0, bytesOf([32, 1]), avc1), full("stts", 0, 0, bytesOf([32, 0])),
    full("stsc", 0, 0, bytesOf([32, 0])), full("stsz", 0, 0, bytesOf([32, 0], [32, 0])), full("stco", 0, 0, bytesOf([32, 0])));
  const dinf = box("dinf", full("dref", 0, 0, bytesOf([32, 1]), full("url ", 0, 1)));
  const minf = box("minf", full("vmhd", 0, 1, bytesOf([16, 0], [16, 0], [16, 0], [16, 0])), dinf, stbl);
  const hdlr = full("hdlr", 0, 0, bytesOf([32, 0]), new TextEncoder().encode("vide"), new Uint8Array(12),
    new TextEncoder().encode("QuatLab\0"));
  const mdia = box("mdia", full("mdhd", 0, 0, bytesOf([32, 0], [32, 0], [32, TIMESCALE], [32, 0], [16, 0x55c4], [16, 0])), hdlr, minf);
  const tkhd = full("tkhd", 0, 3, bytesOf([32, 0], [32, 0], [32, 1], [32, 0], [32, 0], [32, 0], [32, 0], [16, 0], [16, 0],
    [16, 0], [16, 0]), MATRIX, bytesOf([32, width * 65536], [32, height * 65536]));
  const mvhd = full("mvhd", 0, 0, bytesOf([32, 0], [32, 0], [32, 1000], [32, 0], [32, 0x10000], [16, 0x100], [16, 0], [32, 0], [32, 0]),
    MATRIX, new Uint8Array(24), bytesOf([32, 2]));
  const mvex = box("mvex", full("trex", 0, 0, bytesOf([32, 1], [32, 1], [32, 0], [32, 0], [32, 0])));
  const ftyp = box("ftyp", new TextEncoder().encode("isom"), bytesOf([32, 0x200]), new TextEncoder().encode("isomiso6avc1mp41"));
  return concat(ftyp, box("moov", mvhd, box("trak", tkhd, mdia), mvex));
}

/** One frame as a media segment (moof + mdat): ``samples`` are its NAL units, length-prefixed. */
export function mediaSegment(sequence, decodeTime, duration, key, nals) {
  const full = (type, version, flags, ...parts) => box(type, bytesOf([8, version], [8, flags >> 16], [16, flags & 0xffff]), ...parts);
  const data = concat(...nals.flatMap((n) => [bytesOf([32, n.length]), n]));
  const flags = key ? 0x02000000 : 0x01010000; // depends on none / on others, not a sync sample
  const trun = (offset) => full("trun", 0, 0x000701, bytesOf([32, 1], [32, offset], [32, duration], [32, data.length], [32, flags]));
  const traf = (offset) => box("traf", full("tfhd", 0, 0x020000, bytesOf([32, 1])), full("tfdt", 1, 0, bytesOf([64, decodeTime])), trun(offset));
  const mfhd = full("mfhd", 0, 0, bytesOf([32, sequence]));
  const size = box("moof", mfhd, traf(0)).length;
  return concat(box("moof", mfhd, traf(size + 8)), box("mdat", data));
}

function concat(...parts) {
  const out = new Uint8Array(parts.reduce((n, p) => n + p.length, 0));
  let at = 0;
  for (const p of parts) {
    out.set(p, at);
    at += p.length;
  }
  return out;
}

// ------------------------------------------------------------------ the player

function overlay(tag, viewElement) {
  const node = document.createElement(tag);
  node.className = "view-video";
  node.setAttribute("aria-hidden", "true"); // the view's own canvas carries its label
  Object.assign(node.style, { position: "absolute", inset: "0", width: "100%", height: "100%",
    objectFit: "contain", pointerEvents: "none", opacity: "0" });
  // Shown and hidden by its opacity: a <video> that is not displayed may present no frames.
  viewElement.append(node);
  return node;
}

/**
 * A player over `viewElement` (the view's box). `onShown({seq, shownAt, arrivedAt})`
 * is called for each frame on screen (seq: the tag it was pushed with). `mode`: "webcodecs" or "mse" (the default:
 * WebCodecs where it exists).
 */
export function videoPlayer(viewElement, onShown = () => {}, mode = typeof VideoDecoder === "function" ? "webcodecs" : "mse") {
  // frames: shown; received: pushed; keyframes: received keyframes; skipped: not decodable (a chain
  // broken before it); jumps: the playback jumped to the newest frame (MSE, it lagged far).
  const stats = { mode, frames: 0, received: 0, keyframes: 0, bytes: 0, skipped: 0, errors: 0, jumps: 0 };
  const sink = mode === "webcodecs" ? webCodecsSink(viewElement, stats, onShown) : mseSink(viewElement, stats, onShown);
  let track = -1;
  let next = -1; // the seq that may follow; -1: wait for a keyframe
  return {
    stats,
    element: sink.element,
    push(image, buffer, tag = image.seq) {
      const bytes = new Uint8Array(buffer);
      stats.bytes += bytes.length;
      stats.received++;
      if (image.track !== track) { track = image.track; next = -1; }
      if (!image.key && image.seq !== next) { stats.skipped++; return; } // the server starts a chain at a keyframe
      next = image.seq + 1;
      if (image.key) stats.keyframes++;
      sink.live = true;
      sink.push(image, bytes, performance.now(), tag);
    },
    hide() {
      sink.live = false;
      sink.element.style.opacity = "0";
    },
    destroy() { sink.destroy(); sink.element.remove(); },
  };
}

function webCodecsSink(viewElement, stats, onShown) {
  const canvas = overlay("canvas", viewElement);
  const ctx = canvas.getContext("2d", { alpha: false });
  let decoder = null;
  let codec = null;
  let size = null;
  const arrived = new Map(); // timestamp (µs) -> {seq, arrivedAt}
  let hidden = true;

  function open() {
    decoder?.close();
    decoder = new VideoDecoder({
      output(frame) {
        if (canvas.width !== frame.displayWidth || canvas.height !== frame.displayHeight) {
          canvas.width = frame.displayWidth;
          canvas.height = frame.displayHeight;
        }
        ctx.drawImage(frame, 0, 0);
        const meta = arrived.get(frame.timestamp);
        arrived.delete(frame.timestamp);
        frame.close();
        if (!sink.live) return; // a still came meanwhile: the canvas below is newer
        canvas.style.opacity = "1";
        stats.frames++;
        if (meta) onShown({ ...meta, shownAt: performance.now() });
      },
      error() { stats.errors++; codec = null; }, // reconfigured at the next keyframe
    });
  }

  const sink = {
    element: canvas,
    live: false,
    push(image, bytes, arrivedAt, tag) {
      if (image.key) {
        const sps = nalUnits(bytes).find((n) => (n[0] & 0x1f) === 7);
        const c = sps ? codecString(sps) : codec;
        if (!decoder || decoder.state === "closed" || c !== codec || size !== `${image.width}x${image.height}`) {
          open();
          codec = c;
          size = `${image.width}x${image.height}`;
          decoder.configure({ codec, optimizeForLatency: true, hardwareAcceleration: "no-preference" });
        }
      } else if (!codec) {
        stats.skipped++;
        return;
      }
      const timestamp = Math.round(arrivedAt * 1000);
      arrived.set(timestamp, { seq: tag, arrivedAt });
      if (arrived.size > 120) arrived.delete(arrived.keys().next().value);
      decoder.decode(new EncodedVideoChunk({ type: image.key ? "key" : "delta", timestamp, data: bytes }));
    },
    destroy() { if (decoder && decoder.state !== "closed") decoder.close(); },
  };
  return sink;
}

function mseSink(viewElement, stats, onShown) {
  const video = overlay("video", viewElement);
  video.muted = true;
  video.playsInline = true;
  video.autoplay = true;
  video.disableRemotePlayback = true; // ManagedMediaSource (iPhone) asks for it
  const MS = mediaSourceClass();
  let source = null;
  let buffer = null;
  let track = null; // "WxH codec" of the init segment appended last
  let sequence = 0;
  let ticks = 0; // the next frame's decode time: frames follow each other 1/60 s apart, whenever
  // they come, so the timeline has no gap to stall at (a slower stream waits at the end)
  const queue = []; // segments waiting for the SourceBuffer
  const arrived = []; // [{time, seq, arrivedAt}] of appended frames, in order

  function reopen() {
    if (source && video.src) URL.revokeObjectURL(video.src);
    source = new MS();
    buffer = null;
    track = null;
    ticks = 0;
    queue.length = 0;
    video.src = URL.createObjectURL(source);
    source.addEventListener("sourceopen", pump, { once: true });
  }

  function pump() {
    if (!buffer || buffer.updating || source.readyState !== "open") return;
    const next = queue.shift();
    if (next) {
      try {
        buffer.appendBuffer(next);
      } catch (err) { // QuotaExceeded or a broken buffer: start again at the next keyframe
        stats.errors++;
        reopen();
      }
      return;
    }
    keepUp();
  }

  function keepUp() {
    const ranges = video.buffered;
    if (!ranges.length) return;
    const end = ranges.end(ranges.length - 1);
    const lag = end - video.currentTime;
    if (lag > LAG_JUMP_S) {
      video.currentTime = Math.max(ranges.start(ranges.length - 1), end - 0.02);
      stats.jumps++;
    }
    video.playbackRate = lag > LAG_FAST_S ? 1.5 : 1;
    if (video.paused) video.play().catch(() => {});
    const start = ranges.start(0);
    if (video.currentTime - start > 2 * KEEP_S && !buffer.updating) buffer.remove(start, video.currentTime - KEEP_S);
  }

  function shown(now, metadata) {
    const time = metadata.mediaTime;
    let meta = null;
    while (arrived.length && arrived[0].time <= time + 1e-3) meta = arrived.shift();
    if (meta && sink.live) {
      video.style.opacity = "1";
      stats.frames++;
      onShown({ seq: meta.seq, arrivedAt: meta.arrivedAt, shownAt: performance.now() });
    }
    video.requestVideoFrameCallback(shown);
  }
  if (video.requestVideoFrameCallback) video.requestVideoFrameCallback(shown);

  reopen();
  const sink = {
    element: video,
    live: false,
    push(image, bytes, arrivedAt, tag) {
      const nals = nalUnits(bytes);
      if (image.key) {
        const sps = nals.find((n) => (n[0] & 0x1f) === 7);
        const pps = nals.find((n) => (n[0] & 0x1f) === 8);
        if (!sps || !pps) { stats.errors++; return; }
        const id = `${image.width}x${image.height} ${codecString(sps)}`;
        if (track && id !== track) { reopen(); } // a new size: a new stream
        if (source.readyState !== "open") { // not open yet: wait, then start at this keyframe
          source.addEventListener("sourceopen", () => sink.push(image, bytes, arrivedAt, tag), { once: true });
          return;
        }
        if (!buffer) {
          buffer = source.addSourceBuffer(MIME(codecString(sps)));
          buffer.mode = "segments";
          buffer.addEventListener("updateend", pump);
        }
        if (id !== track) {
          queue.push(initSegment(image.width, image.height, sps, pps));
          track = id;
        }
      } else if (!buffer || !track) {
        stats.skipped++;
        return;
      }
      const samples = nals.filter((n) => ![7, 8, 9].includes(n[0] & 0x1f)); // SPS/PPS live in avcC
      const time = ticks;
      ticks += FRAME_TICKS;
      queue.push(mediaSegment(++sequence, time, FRAME_TICKS, image.key, samples));
      arrived.push({ time: time / TIMESCALE, seq: tag, arrivedAt });
      if (arrived.length > 240) arrived.shift();
      pump();
    },
    destroy() {
      video.removeAttribute("src");
      video.load();
    },
  };
  return sink;
}

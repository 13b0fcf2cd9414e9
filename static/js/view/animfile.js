// The animator's files: the course's animation format both ways, and the browser's file I/O.
//
// A keyframe is the RBTs of the sky camera, cube 1 and cube 2, in that order, as the
// course's scene graph lists them and its animation files store them: a header
// "numFrames numRbts", then "tx ty tz qw qx qy qz" per RBT.
//
//   import { formatKeyframes, parseKeyframes, saveKeyframes, readKeyframesFile } from "/js/view/animfile.js";

import { downloadBlob } from "../dom.js";

export const OBJECTS = ["sky", "cube1", "cube2"];
// The server takes at most 256 keyframes a request (server/api/keyframes.py).
export const MAX_KEYFRAMES = 256;
/** The largest animation file read (a 256-keyframe file is about 60 kB). */
export const MAX_FILE_BYTES = 4 * 1024 * 1024;
export const FILE_NAME = "quatlab-animation.txt";

/** The course's animation file of `frames`. */
export function formatKeyframes(frames) {
  const lines = [`${frames.length} ${OBJECTS.length}`];
  for (const frame of frames) {
    for (const a of frame) lines.push([...a.t, ...a.r].map((x) => String(x)).join(" "));
  }
  return lines.join("\n") + "\n";
}

/**
 * Keyframes from the course's file format; throws an Error saying what is wrong.
 * Quaternions are normalized: the course's C++ prints 6 significant digits, which
 * leaves |q| a few 1e-7 from 1.
 */
export function parseKeyframes(text) {
  const words = text.trim().split(/\s+/);
  const numFrames = Number(words[0]);
  const numRbts = Number(words[1]);
  if (!Number.isInteger(numFrames) || !Number.isInteger(numRbts) || numFrames < 0) {
    throw new Error('the file must start with "numFrames numRbts", two whole numbers');
  }
  if (numRbts !== OBJECTS.length) {
    throw new Error(`this scene has ${OBJECTS.length} objects (sky, cube 1, cube 2) but the file has ${numRbts} RBTs per keyframe`);
  }
  if (numFrames > MAX_KEYFRAMES) throw new Error(`at most ${MAX_KEYFRAMES} keyframes, the file has ${numFrames}`);
  const numbers = words.slice(2).map(Number);
  if (numbers.length !== numFrames * numRbts * 7) {
    throw new Error(`${numFrames} keyframes of ${numRbts} RBTs need ${numFrames * numRbts * 7} numbers after the header, the file has ${numbers.length}`);
  }
  if (!numbers.every(Number.isFinite)) throw new Error("every entry must be a finite number");
  const frames = [];
  for (let f = 0; f < numFrames; f++) {
    const frame = [];
    for (let j = 0; j < numRbts; j++) {
      const at = (f * numRbts + j) * 7;
      const r = numbers.slice(at + 3, at + 7);
      const n = Math.hypot(...r);
      if (n < 1e-8) throw new Error(`keyframe ${f}, RBT ${j}: the quaternion is zero`);
      frame.push({ t: numbers.slice(at, at + 3), r: r.map((x) => x / n) });
    }
    frames.push(frame);
  }
  return frames;
}

/** Throw a readable Error unless ``frames`` is a list of [sky, cube1, cube2] RBT objects. */
export function checkFrames(frames) {
  const vec = (v, n) => Array.isArray(v) && v.length === n && v.every(Number.isFinite);
  if (!Array.isArray(frames)) throw new Error("keyframes must be a list");
  frames.forEach((f, i) => {
    if (!Array.isArray(f) || f.length !== OBJECTS.length || !f.every((a) => a && vec(a.t, 3) && vec(a.r, 4))) {
      throw new Error(`keyframe ${i} must be ${OBJECTS.length} RBTs {t: [x, y, z], r: [w, x, y, z]} (sky, cube 1, cube 2)`);
    }
  });
  return frames;
}

/** Download `frames` as the course's file. */
export function saveKeyframes(frames) {
  downloadBlob(new Blob([formatKeyframes(frames)], { type: "text/plain" }), FILE_NAME);
}

/** The keyframes of a File the reader picked; throws an Error saying what is wrong. */
export async function readKeyframesFile(file) {
  if (file.size > MAX_FILE_BYTES) throw new Error(`that file is too large for an animation (over ${MAX_FILE_BYTES / 1024 / 1024} MB)`);
  return parseKeyframes(await file.text());
}

// The keyframe animator of the course (asst5/asst6), in the live view.
//
// A keyframe is the RBTs of the sky camera, cube 1 and cube 2 (in that order, as
// the course's scene graph lists them and its animation files store them). The
// keys are the course's:
//
//   n  new keyframe after the current one (a copy of the scene)
//   u  update the current keyframe from the scene (n when there is none)
//   c, space  copy the current keyframe to the scene
//   > <  next / previous keyframe (the scene shows it)
//   d  delete the current keyframe (the current becomes the previous one, or the next)
//   y  play / stop (needs 4 keyframes: the first and last are control points only)
//   + -  faster / slower: 100 ms less / more between keyframes (100 to 10,000 ms)
//   w i  save / load the course's file format
//
// Playback runs from the second keyframe to the one before last at 60 frames a
// second. The page asks the server for the frames (POST /api/v1/keyframes/sample,
// 200 frames at a time, the next ones fetched while these play) and sends each
// as a state message with "moving": true over the view's WebSocket, so the server
// draws it as it draws a drag, and a presenter's followers see it. Matrix lerp is
// not rigid: its frames also carry "matrices", the cubes' 4x4 matrices, which the
// server draws instead of their RBTs (docs/animator.md, docs/view-protocol.md).
//
//   import { mountAnimator } from "/js/view/animator.js";
//   const animator = mountAnimator(element, view, { say, onChange });
//   animator.handleKey(event)  // true if it was an animator key
//   animator.load({frames, ms, method, play})   animator.snapshot()   animator.stop()

export const OBJECTS = ["sky", "cube1", "cube2"];
export const FPS = 60;
export const MIN_MS = 100;
export const MAX_MS = 10000;
export const STEP_MS = 100;
export const DEFAULT_MS = 2000;
export const MIN_KEYFRAMES = 4;
// The server takes at most 256 keyframes a request (server/api/keyframes.py).
export const MAX_KEYFRAMES = 256;
export const METHODS = {
  linear: "Linear: lerp t, slerp r",
  catmull_rom: "Catmull-Rom",
  matrix_lerp: "Matrix lerp (bad idea: squashes)",
  euler_xyz: "Euler-angle lerp (bad idea)",
};

// ------------------------------------------------------------------ the file format

/** The course's animation file: "numFrames numRbts", then "tx ty tz qw qx qy qz" per RBT. */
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

// ------------------------------------------------------------------ the component

const clampMs = (ms) => Math.min(MAX_MS, Math.max(MIN_MS, Math.round(ms / STEP_MS) * STEP_MS));

/** Save ``blob`` as a file called ``name`` (the browser's download). */
function downloadBlob(blob, name) {
  const url = URL.createObjectURL(blob);
  const a = el("a", { href: url, download: name });
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}

function el(tag, attrs = {}, text) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (text !== undefined) e.textContent = text;
  return e;
}

export function mountAnimator(element, view, options = {}) {
  const say = options.say || (() => {});
  const onChange = options.onChange || (() => {});
  let frames = []; // [[sky, cube1, cube2] RBT objects]
  let current = -1;
  let ms = DEFAULT_MS;
  let method = "catmull_rom";
  let play = null; // the playback in progress (see startPlay)
  const stats = { frames: 0, started: 0, ended: 0, fetchMs: [] }; // frames sent, for tests and bench/animator.py

  // --- the panel
  const root = el("section", { class: "animator", "aria-label": "Keyframe animator", "data-testid": "keyframes",
    "data-count": "0", "data-current": "-1", "data-playing": "false" });
  const buttons = el("div", { class: "btn-row", role: "group", "aria-label": "Keyframes" });
  const speed = el("div", { class: "btn-row", role: "group", "aria-label": "Speed and files" });
  const button = (row, key, label, title) => {
    const b = el("button", { type: "button", class: "btn", "data-anim": key, "aria-keyshortcuts": key, title });
    b.append(label + " ", el("kbd", {}, key));
    row.append(b);
    return b;
  };
  button(buttons, "n", "New", "New keyframe after the current one (n)");
  button(buttons, "u", "Update", "Update the current keyframe from the scene (u)");
  button(buttons, "c", "Show", "Copy the current keyframe to the scene (c or space)");
  button(buttons, "<", "Prev", "Previous keyframe (<)");
  button(buttons, ">", "Next", "Next keyframe (>)");
  button(buttons, "d", "Delete", "Delete the current keyframe (d)");
  const playButton = button(buttons, "y", "Play", "Play / stop, from the second keyframe to the one before last (y)");
  playButton.dataset.testid = "play";
  button(speed, "-", "Slower", "100 ms more between keyframes (-)");
  const msOut = el("output", { class: "anim-ms", "data-testid": "anim-ms", "aria-live": "polite" });
  speed.append(msOut);
  button(speed, "+", "Faster", "100 ms less between keyframes (+)");
  button(speed, "w", "Save", "Save the keyframes in the course's file format (w)");
  button(speed, "i", "Load", "Load keyframes from a file in the course's format (i)");
  const download = el("button", { type: "button", class: "btn", "data-testid": "download-animation",
    title: "An animated WebP of the playback, rendered by the server" }, "Download animation");
  speed.append(download);
  const methodLabel = el("label", { class: "anim-method" }, "Interpolation ");
  const methodSelect = el("select", { "data-testid": "anim-method" });
  for (const [value, text] of Object.entries(METHODS)) methodSelect.append(el("option", { value }, text));
  methodSelect.value = method;
  methodLabel.append(methodSelect);
  const list = el("ol", { class: "keyframe-list", start: "0", "data-testid": "keyframe-list" });
  const fileInput = el("input", { type: "file", accept: ".txt,.anim,text/plain", hidden: "" });
  root.append(buttons, speed, methodLabel, list, fileInput);
  element.append(root);

  function render() {
    root.dataset.count = String(frames.length);
    root.dataset.current = String(current);
    root.dataset.playing = String(!!play);
    playButton.setAttribute("aria-pressed", String(!!play));
    playButton.firstChild.textContent = play ? "Stop " : "Play ";
    msOut.textContent = `${ms} ms`;
    list.replaceChildren(...frames.map((_, i) => {
      const li = el("li", i === current ? { "aria-current": "true" } : {});
      const role = i === 0 || i === frames.length - 1 ? " (control point)" : "";
      const b = el("button", { type: "button", class: "keyframe-item" }, `keyframe ${i}${frames.length >= MIN_KEYFRAMES ? role : ""}`);
      b.addEventListener("click", () => { stop(); current = i; toScene(); changed(); });
      li.append(b);
      return li;
    }));
    const item = list.children[current];
    if (item) item.scrollIntoView({ block: "nearest" });
  }

  function changed() {
    render();
    onChange();
  }

  // --- the scene and the keyframes
  function sceneFrame() {
    const s = view.state;
    return s ? OBJECTS.map((name) => ({ t: [...s[name].t], r: [...s[name].r] })) : null;
  }

  function stateWith(rbts) {
    const s = { ...view.state };
    OBJECTS.forEach((name, j) => { s[name] = rbts[j]; });
    return s;
  }

  function toScene() {
    if (current >= 0 && view.state) view.setState(stateWith(frames[current]));
  }

  const actions = {
    n() {
      const f = sceneFrame();
      if (!f) return say("Wait for the scene to arrive.");
      if (frames.length >= MAX_KEYFRAMES) return say(`At most ${MAX_KEYFRAMES} keyframes.`, "error");
      current = current < 0 ? frames.length : current + 1;
      frames.splice(current, 0, f);
      say(`New keyframe ${current} (${frames.length} in all).`);
    },
    u() {
      if (current < 0) return actions.n();
      const f = sceneFrame();
      if (!f) return;
      frames[current] = f;
      say(`Keyframe ${current} updated from the scene.`);
    },
    c() {
      if (current < 0) return say("No current keyframe: n makes one.");
      toScene();
    },
    ">"() {
      if (current < 0 || current >= frames.length - 1) return say("No next keyframe.");
      current++;
      toScene();
    },
    "<"() {
      if (current <= 0) return say("No previous keyframe.");
      current--;
      toScene();
    },
    d() {
      if (current < 0) return say("No current keyframe to delete.");
      frames.splice(current, 1);
      const deleted = current;
      if (!frames.length) current = -1;
      else current = deleted > 0 ? deleted - 1 : 0;
      toScene();
      say(`Keyframe ${deleted} deleted (${frames.length} left).`);
    },
    y() {
      if (play) return stop(true);
      startPlay();
    },
    "+"() { setMs(ms - STEP_MS); },
    "-"() { setMs(ms + STEP_MS); },
    w() { save(); },
    i() { fileInput.value = ""; fileInput.click(); },
  };
  actions[" "] = actions.c;

  // Editing stops a playback; play, speed and files do not need to.
  const EDITS = new Set(["n", "u", "c", " ", ">", "<", "d", "i"]);
  function act(key) {
    if (EDITS.has(key) && play) stop(false);
    actions[key]();
    changed();
  }

  function setMs(value) {
    const next = clampMs(value);
    if (next === ms) return say(`The time between keyframes is ${ms} ms (${MIN_MS} to ${MAX_MS}).`);
    const t = play ? play.shownT : null;
    ms = next;
    if (play) { play.chunks.clear(); rebase(t); }
    say(`${ms} ms between keyframes.`);
  }

  // --- playback: t runs from 1 to m - 2; frame f (60 a second) shows t = 1 + f / perSegment.
  // Frames are fetched CHUNK at a time (a request's cost stays within the server's limit of
  // 2,048 samples, a matrix lerp one counting three), the next chunk while this one plays.
  const CHUNK = 200;
  const perSegment = () => Math.max(1, Math.round((FPS * ms) / 1000));
  const frameCount = () => (play.frames.length - 3) * perSegment() + 1;
  const frameAt = (now) => Math.min(frameCount() - 1, Math.floor(((now - play.t0) * FPS) / 1000));

  function rebase(t) {
    play.t0 = performance.now() - ((t - 1) * ms);
  }

  function chunk(c) {
    let got = play.chunks.get(c);
    if (got) return got;
    const per = perSegment();
    const first = c * CHUNK;
    const t = Array.from({ length: Math.min(CHUNK, frameCount() - first) }, (_, k) => 1 + (first + k) / per);
    const asked = performance.now();
    const mine = play;
    got = { ready: false, samples: null };
    play.chunks.set(c, got);
    fetch("/api/v1/keyframes/sample", {
      method: "POST",
      headers: { "Content-Type": "application/json" },
      body: JSON.stringify({ keyframes: play.frames, method: play.method, t }),
    }).then(async (response) => {
      const body = await response.json();
      if (!response.ok) throw new Error(body.detail?.[0]?.msg || response.statusText);
      got.samples = body.result.map((rbts, k) => ({ t: t[k], rbts, matrices: body.matrices?.[k] }));
      got.ready = true;
      stats.fetchMs.push(performance.now() - asked);
    }).catch((e) => {
      if (play === mine) { stop(false); say(`Playback stopped: ${e.message}`, "error"); changed(); }
    });
    return got;
  }

  function startPlay() {
    if (frames.length < MIN_KEYFRAMES) {
      say(`Playback needs at least ${MIN_KEYFRAMES} keyframes (the first and last are control points only); there ${frames.length === 1 ? "is" : "are"} ${frames.length}.`, "error");
      return;
    }
    if (!view.state) return say("Wait for the scene to arrive.");
    play = { frames: frames.map((f) => f.map((a) => ({ t: a.t, r: a.r }))), method, chunks: new Map(),
      t0: null, last: null, shownT: 1 };
    stats.started++;
    chunk(0);
    say(`Playing keyframes 1 to ${frames.length - 2}, ${ms} ms apart, ${METHODS[method]}.`);
    requestAnimationFrame(tick);
  }

  function sendFrame(sample, moving) {
    const extra = { moving };
    if (sample.matrices) extra.matrices = { cube1: sample.matrices[1], cube2: sample.matrices[2] };
    view.setState(stateWith(sample.rbts), extra);
  }

  function tick(now) {
    if (!play) return;
    if (play.t0 === null) { // the clock starts with the first frames in hand
      if (!chunk(0).ready) return requestAnimationFrame(tick);
      play.t0 = now;
    }
    const f = frameAt(now);
    const c = Math.floor(f / CHUNK);
    const got = chunk(c);
    if (got.ready) { // else the last frame stays until these arrive (after a switch of method or speed)
      const sample = got.samples[f - c * CHUNK];
      if (sample !== play.last) {
        play.last = sample;
        play.shownT = sample.t;
        stats.frames++;
        if (f === frameCount() - 1) return finish(sample);
        sendFrame(sample, true);
      }
      if ((c + 1) * CHUNK < frameCount()) chunk(c + 1); // the next one, while this one plays
    }
    requestAnimationFrame(tick);
  }

  function finish(sample) {
    // The course ends on the keyframe before last: it becomes the current one.
    current = play.frames.length - 2;
    play = null;
    stats.ended++;
    sendFrame(sample, false);
    say(`Played to keyframe ${current}.`);
    changed();
  }

  function stop(announce) {
    if (!play) return;
    const t = play.shownT;
    const last = play.last;
    play = null;
    current = Math.min(frames.length - 1, Math.max(0, Math.floor(t)));
    if (last) sendFrame(last, false); // a still of where it stopped
    if (announce) say(`Stopped at t = ${t.toFixed(2)}.`);
    render();
  }

  methodSelect.addEventListener("change", () => {
    method = methodSelect.value;
    if (play) { play.method = method; play.chunks.clear(); }
    say(`Interpolation: ${METHODS[method]}.`);
    onChange();
  });

  // --- files
  function save() {
    if (!frames.length) return say("No keyframes to save: n makes one.");
    downloadBlob(new Blob([formatKeyframes(frames)], { type: "text/plain" }), "quatlab-animation.txt");
    say(`Saved ${frames.length} keyframes (the course's format: sky, cube 1, cube 2 per keyframe).`);
  }

  fileInput.addEventListener("change", async () => {
    const file = fileInput.files[0];
    if (!file) return;
    if (file.size > 4 * 1024 * 1024) return say("That file is too large for an animation (over 4 MB).", "error");
    try {
      load({ frames: parseKeyframes(await file.text()) });
      toScene(); // the course shows the first keyframe of a file it reads
      say(`Loaded ${frames.length} keyframes from ${file.name}.`);
    } catch (e) {
      say(`Could not load ${file.name}: ${e.message}`, "error");
    }
  });

  async function downloadAnimation() {
    if (frames.length < MIN_KEYFRAMES) return say(`An animation needs at least ${MIN_KEYFRAMES} keyframes.`, "error");
    say("Rendering the animation on the server...");
    try {
      const response = await fetch("/api/v1/keyframes/render", {
        method: "POST",
        headers: { "Content-Type": "application/json" },
        body: JSON.stringify({ keyframes: frames, method, ms_between: ms, fps: 30, width: 320, height: 240,
          eye: view.state?.eye || "sky", format: "webp" }),
      });
      if (!response.ok) {
        const body = await response.json().catch(() => ({}));
        return say(`The server could not render it (${response.status}): ${body.detail?.[0]?.msg || response.statusText}`, "error");
      }
      downloadBlob(await response.blob(), "quatlab-animation.webp");
      say(`Downloaded the animation: ${response.headers.get("X-Frames")} frames, 320\u00d7240, 30 fps.`);
    } catch (e) {
      say(`Download failed: ${e.message}`, "error");
    }
  }
  download.addEventListener("click", downloadAnimation);

  for (const b of root.querySelectorAll("[data-anim]")) b.addEventListener("click", () => act(b.dataset.anim));

  /** Replace the keyframes (from a file or a link); {frames, ms?, method?, play?}. */
  function load(anim) {
    checkFrames(anim.frames);
    stop(false);
    frames = anim.frames.slice(0, MAX_KEYFRAMES);
    if (anim.ms !== undefined) ms = clampMs(anim.ms);
    if (anim.method in METHODS) { method = anim.method; methodSelect.value = method; }
    current = frames.length ? 0 : -1;
    changed();
    if (anim.play && frames.length >= MIN_KEYFRAMES) {
      // A link opens before the scene arrives: the playback starts later, and the
      // panel (Stop, data-playing) is drawn when it does, not before.
      const begin = () => {
        if (!view.state) return setTimeout(begin, 50);
        startPlay();
        changed();
      };
      begin();
    }
  }

  render();
  return {
    /** Apply a KeyboardEvent if it is one of the animator's keys; true if it was. */
    handleKey(event) {
      if (event.ctrlKey || event.metaKey || event.altKey) return false;
      const key = event.key === "C" ? "c" : event.key;
      if (!(key in actions)) return false;
      const target = event.target;
      // Space on a focused button presses that button, as everywhere.
      if (key === " " && target instanceof Element && target.closest("button, select, a")) return false;
      event.preventDefault();
      act(key);
      return true;
    },
    load,
    stop() { stop(false); },
    /** What the URL keeps: {frames, ms, method, play}. */
    snapshot() { return { frames, ms, method, play: !!play }; },
    get playing() { return !!play; },
    get current() { return current; },
    get count() { return frames.length; },
    stats,
    element: root,
  };
}

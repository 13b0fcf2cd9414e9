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
// second: its clock and the samples it fetches are playclock.js's. Each frame goes
// as a state message with "moving": true over the view's WebSocket, so the server
// draws it as it draws a drag, and a presenter's followers see it. Matrix lerp is
// not rigid: its frames also carry "matrices", the cubes' 4x4 matrices, which the
// server draws instead of their RBTs (docs/animator.md, docs/view-protocol.md).
// The file format and the browser's files are animfile.js's; this module is the
// panel, the keys and the keyframes.
//
//   import { mountAnimator } from "/js/view/animator.js";
//   const animator = mountAnimator(element, view, { say, onChange });
//   animator.handleKey(event)  // true if it was an animator key
//   animator.load({frames, ms, method, play})   animator.snapshot()   animator.stop()

import { el, downloadBlob } from "../dom.js";
import { MAX_KEYFRAMES, OBJECTS, checkFrames, readKeyframesFile, saveKeyframes } from "./animfile.js";
import { PlayClock } from "./playclock.js";

export { FPS } from "./playclock.js";
export { MAX_KEYFRAMES, OBJECTS, checkFrames, formatKeyframes, parseKeyframes } from "./animfile.js";
export const MIN_MS = 100;
export const MAX_MS = 10000;
export const STEP_MS = 100;
export const DEFAULT_MS = 2000;
export const MIN_KEYFRAMES = 4;
export const METHODS = {
  linear: "Linear: lerp t, slerp r",
  catmull_rom: "Catmull-Rom",
  matrix_lerp: "Matrix lerp (bad idea: squashes)",
  euler_xyz: "Euler-angle lerp (bad idea)",
};

const clampMs = (ms) => Math.min(MAX_MS, Math.max(MIN_MS, Math.round(ms / STEP_MS) * STEP_MS));

/** POST `body` as JSON to `path`; its JSON reply, or an Error with the server's first message. */
async function postJson(path, body) {
  const response = await fetch(path, { method: "POST", headers: { "Content-Type": "application/json" },
    body: JSON.stringify(body) });
  const reply = await response.json();
  if (!response.ok) throw new Error(reply.detail?.[0]?.msg || response.statusText);
  return reply;
}

const sampleKeyframes = (body) => postJson("/api/v1/keyframes/sample", body);

/** The animator's panel: its buttons (one per key), the speed, the method menu, the list. */
function buildPanel(method) {
  const root = el("section", { class: "animator", "aria-label": "Keyframe animator", "data-testid": "keyframes",
    "data-count": "0", "data-current": "-1", "data-playing": "false" });
  const buttons = el("div", { class: "btn-row", role: "group", "aria-label": "Keyframes" });
  const speed = el("div", { class: "btn-row", role: "group", "aria-label": "Speed and files" });
  const button = (row, key, label, title) => {
    const b = el("button", { type: "button", class: "btn", "data-anim": key, "aria-keyshortcuts": key, title },
      label + " ", el("kbd", {}, key));
    row.append(b);
    return b;
  };
  button(buttons, "n", "New", "New keyframe after the current one (n)");
  button(buttons, "u", "Update", "Update the current keyframe from the scene (u)");
  button(buttons, "c", "Show", "Copy the current keyframe to the scene (c or space)");
  button(buttons, "<", "Prev", "Previous keyframe (<)");
  button(buttons, ">", "Next", "Next keyframe (>)");
  button(buttons, "d", "Delete", "Delete the current keyframe (d)");
  const play = button(buttons, "y", "Play", "Play / stop, from the second keyframe to the one before last (y)");
  play.dataset.testid = "play";
  button(speed, "-", "Slower", "100 ms more between keyframes (-)");
  const ms = el("output", { class: "anim-ms", "data-testid": "anim-ms", "aria-live": "polite" });
  speed.append(ms);
  button(speed, "+", "Faster", "100 ms less between keyframes (+)");
  button(speed, "w", "Save", "Save the keyframes in the course's file format (w)");
  button(speed, "i", "Load", "Load keyframes from a file in the course's format (i)");
  const download = el("button", { type: "button", class: "btn", "data-testid": "download-animation",
    title: "An animated WebP of the playback, rendered by the server" }, "Download animation");
  speed.append(download);
  const methodSelect = el("select", { "data-testid": "anim-method" },
    ...Object.entries(METHODS).map(([value, text]) => el("option", { value }, text)));
  methodSelect.value = method;
  const list = el("ol", { class: "keyframe-list", start: "0", "data-testid": "keyframe-list" });
  const fileInput = el("input", { type: "file", accept: ".txt,.anim,text/plain", hidden: "" });
  root.append(buttons, speed, el("label", { class: "anim-method" }, "Interpolation ", methodSelect), list, fileInput);
  return { root, play, ms, download, methodSelect, list, fileInput };
}

export function mountAnimator(element, view, options = {}) {
  const say = options.say || (() => {});
  const onChange = options.onChange || (() => {});
  let frames = []; // [[sky, cube1, cube2] RBT objects]
  let current = -1;
  let ms = DEFAULT_MS;
  let method = "catmull_rom";
  let play = null; // the PlayClock of the playback in progress
  const stats = { frames: 0, started: 0, ended: 0, fetchMs: [] }; // frames sent, for tests and bench/animator.py
  const ui = buildPanel(method);
  element.append(ui.root);

  function render() {
    const { root, list } = ui;
    root.dataset.count = String(frames.length);
    root.dataset.current = String(current);
    root.dataset.playing = String(!!play);
    ui.play.setAttribute("aria-pressed", String(!!play));
    ui.play.firstChild.textContent = play ? "Stop " : "Play ";
    ui.ms.textContent = `${ms} ms`;
    list.replaceChildren(...frames.map((_, i) => {
      const role = i === 0 || i === frames.length - 1 ? " (control point)" : "";
      const b = el("button", { type: "button", class: "keyframe-item" }, `keyframe ${i}${frames.length >= MIN_KEYFRAMES ? role : ""}`);
      b.addEventListener("click", () => { stop(); current = i; toScene(); changed(); });
      return el("li", i === current ? { "aria-current": "true" } : {}, b);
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

  const position = () => `Keyframe ${current} of ${frames.length} (0 to ${frames.length - 1}).`;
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
      say(position());
    },
    "<"() {
      if (current <= 0) return say("No previous keyframe.");
      current--;
      toScene();
      say(position());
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
    i() { ui.fileInput.value = ""; ui.fileInput.click(); },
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
    ms = next;
    play?.setMs(ms, performance.now());
    say(`${ms} ms between keyframes.`);
  }

  // --- playback (playclock.js)
  function startPlay() {
    if (frames.length < MIN_KEYFRAMES) {
      say(`Playback needs at least ${MIN_KEYFRAMES} keyframes (the first and last are control points only); there ${frames.length === 1 ? "is" : "are"} ${frames.length}.`, "error");
      return;
    }
    if (!view.state) return say("Wait for the scene to arrive.");
    const clock = new PlayClock({
      frames: frames.map((f) => f.map((a) => ({ t: a.t, r: a.r }))), method, ms, sample: sampleKeyframes,
      onFetched: (took) => stats.fetchMs.push(took),
      onError(e) {
        if (play !== clock) return;
        stop(false);
        say(`Playback stopped: ${e.message}`, "error");
        changed();
      },
    });
    play = clock;
    stats.started++;
    clock.chunk(0);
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
    const step = play.advance(now);
    if (step) {
      stats.frames++;
      if (step.end) return finish(step.sample);
      sendFrame(step.sample, true);
    }
    requestAnimationFrame(tick);
  }

  function finish(sample) {
    // The course ends on the keyframe before last: it becomes the current one.
    current = play.frames.length - 2;
    play.stopped = true;
    play = null;
    stats.ended++;
    sendFrame(sample, false);
    say(`Played to keyframe ${current}.`);
    changed();
  }

  function stop(announce) {
    if (!play) return;
    const { shownT: t, last } = play;
    play.stopped = true;
    play = null;
    current = Math.min(frames.length - 1, Math.max(0, Math.floor(t)));
    if (last) sendFrame(last, false); // a still of where it stopped
    if (announce) say(`Stopped at t = ${t.toFixed(2)}.`);
    render();
  }

  ui.methodSelect.addEventListener("change", () => {
    method = ui.methodSelect.value;
    play?.setMethod(method);
    say(`Interpolation: ${METHODS[method]}.`);
    onChange();
  });

  // --- files (animfile.js)
  function save() {
    if (!frames.length) return say("No keyframes to save: n makes one.");
    saveKeyframes(frames);
    say(`Saved ${frames.length} keyframes (the course's format: sky, cube 1, cube 2 per keyframe).`);
  }

  ui.fileInput.addEventListener("change", async () => {
    const file = ui.fileInput.files[0];
    if (!file) return;
    try {
      load({ frames: await readKeyframesFile(file) });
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
  ui.download.addEventListener("click", downloadAnimation);

  for (const b of ui.root.querySelectorAll("[data-anim]")) b.addEventListener("click", () => act(b.dataset.anim));

  /** Replace the keyframes (from a file or a link); {frames, ms?, method?, play?}. */
  function load(anim) {
    checkFrames(anim.frames);
    stop(false);
    frames = anim.frames.slice(0, MAX_KEYFRAMES);
    if (anim.ms !== undefined) ms = clampMs(anim.ms);
    if (anim.method in METHODS) { method = anim.method; ui.methodSelect.value = method; }
    current = frames.length ? 0 : -1;
    changed();
    if (anim.play && frames.length >= MIN_KEYFRAMES) {
      const begin = () => (view.state ? startPlay() : setTimeout(begin, 50));
      begin();
      render();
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
    element: ui.root,
  };
}

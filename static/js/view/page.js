// The lecture page at "/": the live view, its buttons, its numbers, the URL.
//
// All the scene logic is on the server; this file wires the page together:
// the view component (view.js), the numbers panel (panel.js), the state in
// the URL fragment (urlstate.js), the keys, help, "copy link" and "download PNG".

import { downloadBlob } from "../dom.js";
import { mountView } from "./view.js";
import { mountFramesPanel } from "./panel.js";
import { mountPresent, presentOptions } from "./present.js";
import { keyframesFromHash, keyframesToHash, stateFromHash, stateToHash } from "./urlstate.js";
import { mountAnimator } from "./animator.js";

const params = new URLSearchParams(location.search);
if (params.get("mode") === "projector") document.documentElement.classList.add("projector");

const $ = (selector) => document.querySelector(selector);
const modeLine = $('[data-testid="mode"]');
const messageLine = $('[data-testid="message"]');
const statusLine = $('[data-testid="status"]');
const help = $("#help");
const panel = mountFramesPanel($("#numbers"));

function say(text, kind = "info") {
  // Only real changes: the line is aria-live, and a drag sends many replies.
  if (messageLine.textContent !== (text || "")) messageLine.textContent = text || "";
  if (messageLine.dataset.kind !== kind) messageLine.dataset.kind = kind;
}

let initial = null;
try {
  initial = stateFromHash(location.hash);
} catch (e) {
  say(`${e.message}; showing the initial scene.`, "error");
}

// --- the URL follows the state, a few times a second at most: Chromium
// throttles (and warns about) more than ~20 history updates a second.
const URL_GAP_MS = 150;
let urlTimer = null;
let urlWritten = 0;
let urlState = null;
function writeUrl() {
  urlTimer = null;
  urlWritten = performance.now();
  const hash = stateToHash(urlState) + keyframesToHash(animator.snapshot());
  if (hash !== location.hash) history.replaceState(null, "", location.pathname + location.search + hash);
}
function followState(state) {
  urlState = state;
  if (urlTimer) return;
  const wait = URL_GAP_MS - (performance.now() - urlWritten);
  if (wait <= 0) writeUrl();
  else urlTimer = setTimeout(writeUrl, wait);
}

// The mode line and the numbers change with every frame of a drag: they are
// written at most every NUMBERS_GAP_MS, in an animation frame, with the newest
// reply (numbers changing 60 times a second cannot be read anyway), so their
// layout and paint take the main thread a few times a second, not per frame;
// the last reply is always shown.
const NUMBERS_GAP_MS = 100;
let numbersReply = null;
let numbersWritten = -Infinity;
function showNumbers(reply) {
  if (!numbersReply) {
    const wait = NUMBERS_GAP_MS - (performance.now() - numbersWritten);
    if (wait <= 0) requestAnimationFrame(writeNumbers);
    else setTimeout(() => requestAnimationFrame(writeNumbers), wait);
  }
  numbersReply = reply;
}
function writeNumbers() {
  const reply = numbersReply;
  numbersReply = null;
  numbersWritten = performance.now();
  if (modeLine.textContent !== reply.mode) modeLine.textContent = reply.mode;
  panel.update(reply.frames);
}

const presentHooks = presentOptions(); // ?follow=ROOM, the Present button (present.js)
const view = mountView($("#view"), {
  ...presentHooks,
  state: initial,
  keys: false, // bound to the whole page below
  onState(reply) {
    // A drag's message is the mode line again: show only what the mode line does not say.
    if (reply.message) say(reply.message === reply.mode ? "" : reply.message);
    if (reply.render_error && reply.render_error.type === "render_unavailable") {
      say(`No picture: ${reply.render_error.msg}`, "error");
    }
    showNumbers(reply);
    // The address bar gets the state a drag ends with (its still), not each moving frame:
    // a same-document navigation costs Chromium's main threads a few ms (the favicon is
    // fetched again), which a drag's frames cannot spare.
    if (!reply.image || reply.image.still) followState(reply.state);
  },
  onError(error) {
    say(`The server refused that: ${error.msg}`, "error");
  },
  onStatus(text, kind) {
    statusLine.textContent = text;
    statusLine.dataset.kind = kind; // a lost connection shows as an error, with its next retry
  },
});
mountPresent(view, $("#present"), presentHooks, { keys: true, say });
window.__view = view; // for tests and bench/view.py
window.__viewStats = view.stats;

// The keyframe animator (animator.js): its panel, its keys; its keyframes live in the URL too.
const animator = mountAnimator($("#animator"), view, {
  say,
  onChange() { if (view.state) followState(view.state); },
});
window.__animator = animator; // for tests and bench/animator.py
try {
  const anim = keyframesFromHash(location.hash);
  if (anim) animator.load(anim);
} catch (e) {
  say(`${e.message}; no keyframes loaded.`, "error");
}

// A link pasted into this tab changes only the fragment: show that state.
window.addEventListener("hashchange", () => {
  try {
    const state = stateFromHash(location.hash);
    if (state && JSON.stringify(state) !== JSON.stringify(view.state)) view.setState(state);
  } catch (e) {
    say(e.message, "error");
  }
});

function toggleHelp() {
  if (help.open) help.close();
  else help.showModal();
}

document.addEventListener("keydown", (event) => {
  const target = event.target;
  if (target instanceof HTMLInputElement || target instanceof HTMLTextAreaElement) return;
  if (event.key === "h" && !event.ctrlKey && !event.metaKey && !event.altKey) {
    event.preventDefault();
    toggleHelp();
    return;
  }
  if (help.open) return; // the dialog has the keys (Esc closes it)
  if (!animator.handleKey(event)) view.handleKey(event);
});

async function copyLink() {
  const link = location.href;
  const box = $(".link-box");
  const input = box.querySelector("input");
  try {
    await navigator.clipboard.writeText(link);
    say("Link copied: it opens this exact view.");
  } catch {
    // No clipboard permission (e.g. a page not served over https): show it to copy by hand.
    say("Copy the link below.");
  }
  input.value = link;
  box.hidden = false;
  input.select();
}

async function downloadPng() {
  const state = view.state;
  if (!state) return;
  const { width, height } = view.size.width ? view.size : { width: 640, height: 480 };
  try {
    const response = await fetch("/api/v1/render", {
      method: "POST",
      headers: { "Content-Type": "application/json" },
      body: JSON.stringify({ state, width, height, format: "png" }),
    });
    if (!response.ok) {
      const text = await response.text();
      say(`The server could not render the picture (${response.status}): ${text.slice(0, 200)}`, "error");
      return;
    }
    downloadBlob(await response.blob(), "quatlab-view.png");
    say(`Downloaded a ${width}\u00d7${height} PNG.`);
  } catch (e) {
    say(`Download failed: ${e.message}`, "error");
  }
}

for (const button of document.querySelectorAll("[data-key]")) {
  button.addEventListener("click", () => view.key(button.dataset.key));
}
$('[data-action="help"]').addEventListener("click", toggleHelp);
$('[data-action="copy-link"]').addEventListener("click", copyLink);
$('[data-action="download"]').addEventListener("click", downloadPng);

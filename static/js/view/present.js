// Presenting and following a live view (docs/presenting.md), for the page at
// "/" and for any lesson's embedded view.
//
//   import { mountPresent, presentOptions } from "/js/view/present.js";
//   const hooks = presentOptions();               // {follow, onMessage, onOpen, onFollowInput}
//   const view = mountView(el, { ...options, ...hooks });
//   mountPresent(view, container, { keys: true, say });
//
// A presenter presses Present (or the key p): the server answers with a room
// and a key; the box shows the follow link, its QR code (from the server) and
// how many follow. The room and key are kept in sessionStorage, so a
// reconnection or a reload of this tab resumes the same room.
//
// A page opened as /?follow=ROOM follows: the view shows the room's frames
// (scaled to this window: CSS object-fit), sends no input, shows "following"
// and a Take a copy button, which detaches: from then on the view is this
// student's own, starting from what the presenter showed.

import { el } from "../dom.js";

const STORE = "quatlab.present";

function stored() {
  try {
    const value = JSON.parse(sessionStorage.getItem(STORE) || "null");
    return value && typeof value.room === "string" && typeof value.key === "string" ? value : null;
  } catch {
    return null;
  }
}

function store(value) {
  try {
    if (value) sessionStorage.setItem(STORE, JSON.stringify(value));
    else sessionStorage.removeItem(STORE);
  } catch { /* storage off: no resume after a reload, nothing else lost */ }
}

/** The room this page follows (?follow=ROOM), or null. */
export function followedRoom() {
  return new URLSearchParams(location.search).get("follow") || null;
}

/**
 * The mountView options that connect a view to presenting and following;
 * mountPresent(view, ...) then gives them a view and a place on the page.
 */
export function presentOptions() {
  const hooks = { handlers: null };
  return {
    follow: followedRoom(),
    onMessage: (reply) => hooks.handlers?.onMessage(reply),
    onOpen: (hello) => hooks.handlers?.onOpen(hello),
    onFollowInput: () => hooks.handlers?.onFollowInput(),
    hooks,
  };
}

/**
 * Put the Present controls (or, for a follower, the following bar) in
 * `container` and wire them to `view`, made with presentOptions()'s options.
 *   keys   true: the key p presents (the page at "/"); lessons use the button
 *   say    (text, kind) => void, for messages ("error" kind for refusals)
 */
export function mountPresent(view, container, options, { keys = false, say = () => {} } = {}) {
  let presenting = null; // {room, key} while this view presents
  let asked = false; // a present message is on its way (resumes are automatic)
  let gone = false; // the followed room does not exist: the button opens an own view
  const viewElement = view.canvas.parentElement;

  // --- the presenter's side
  const button = el("button", { type: "button", class: "btn", "data-testid": "present",
    title: "Let the class follow this view (p)", "aria-keyshortcuts": "p" }, "Present ", el("kbd", {}, "p"));
  const link = el("a", { "data-testid": "follow-link", class: "follow-link" });
  const copy = el("button", { type: "button", class: "btn" }, "Copy");
  const qr = el("img", { "data-testid": "qr", class: "qr", alt: "QR code of the follow link", width: "180", height: "180" });
  const count = el("span", { "data-testid": "followers", "aria-live": "polite" }, "0 following");
  // Where the class reaches this server (GET /api/v1/view/addresses): the link uses one of
  // those addresses even when this page is on localhost; several: the presenter picks one.
  const choice = el("select", { "data-testid": "follow-address", "aria-label": "Address the class opens", hidden: "" });
  const reach = el("p", { class: "follow-reach", "data-testid": "follow-reach", role: "note", hidden: "" });
  const box = el("div", { class: "present-box", "data-testid": "presenting", hidden: "" },
    el("p", {}, "Follow at ", link, " ", copy, " ", choice), reach, qr, el("p", { class: "follow-count" }, count));
  let reachable = null; // the server's addresses, once asked (null: not known, e.g. an old server)
  let asking = null;
  const addressesAsked = () => (asking ??= fetch("/api/v1/view/addresses")
    .then((r) => (r.ok ? r.json() : null)).then((a) => { reachable = a?.addresses ?? null; }).catch(() => {}));
  if (!view.following) addressesAsked(); // asked early: the link is ready when Present is pressed

  // --- the follower's side
  const badge = el("span", { class: "following-badge", "data-testid": "following" }, "following");
  const note = el("span", { class: "following-note", "data-testid": "following-note", "aria-live": "polite" },
    "You see the presenter's view.");
  const takeCopy = el("button", { type: "button", class: "btn", "data-testid": "take-copy",
    title: "Explore from here on your own: your drags move only your copy" }, "Take a copy");
  const bar = el("div", { class: "following-bar", role: "status" }, badge, " ", note, " ", takeCopy);

  if (view.following) {
    container.append(bar);
    viewElement.classList.add("following");
  } else {
    container.append(button, box);
  }

  function ask(resume) {
    asked = true;
    view.send(resume ? { type: "present", room: resume.room, key: resume.key } : { type: "present" });
  }

  function showPresenting(reply) {
    const first = !presenting || presenting.room !== reply.room;
    presenting = { room: reply.room, key: reply.key };
    store(presenting);
    if (first) {
      button.setAttribute("aria-pressed", "true");
      // The box opens with the link at its final address (asked when the page was mounted).
      addressesAsked().then(() => {
        if (presenting?.room !== reply.room) return;
        showLink(reply.room);
        box.hidden = false;
      });
    }
    count.textContent = `${reply.followers} following`;
  }

  const loopback = /^(localhost|127\.\d+\.\d+\.\d+|\[::1\])$/.test(location.hostname);

  // The follow link and its QR code at the address chosen (the page's own origin where the
  // server names none: a local server, or one behind a proxy whose address the page has).
  function showLink(room) {
    const bases = reachable || [];
    if (bases.length > 1 && choice.options.length !== bases.length) {
      choice.replaceChildren(...bases.map((b) => el("option", { value: b }, b)));
      choice.hidden = false;
      choice.onchange = () => showLink(room);
    }
    const base = bases.length ? (bases.includes(choice.value) ? choice.value : bases[0]) : location.origin;
    const url = `${base}/?follow=${encodeURIComponent(room)}`;
    link.href = url;
    link.textContent = url;
    const at = bases.length ? `?at=${encodeURIComponent(base)}` : "";
    qr.src = `/api/v1/view/rooms/${encodeURIComponent(room)}/qr.svg${at}`;
    reach.hidden = bases.length > 0 || !loopback;
    reach.textContent = "Only this computer can open this link: the server listens on loopback only. "
      + "For a class, start it with make lecture (quatlab serve --lecture).";
  }

  function stopPresenting(text) {
    presenting = null;
    store(null);
    box.hidden = true;
    button.setAttribute("aria-pressed", "false");
    if (text) say(text, "error");
  }

  const handlers = {
    onOpen() {
      // A reconnection (or a reload of this tab) resumes the room with its key.
      if (view.following) return;
      const resume = presenting || stored();
      if (resume) ask(resume);
    },
    /** Presenting's messages; true for an error said here (the page does not say it again). */
    onMessage(reply) {
      const error = reply.type === "error" ? reply.error.type : null;
      if (reply.type === "presenting") {
        asked = false;
        showPresenting(reply);
      } else if (["unknown_room", "wrong_key"].includes(error) && view.following) {
        note.textContent = `${reply.error.msg}.`;
        takeCopy.textContent = "Open your own view";
        gone = true;
        view.destroy("not following: no such room"); // the server closes too: nothing to reconnect to
        return true;
      } else if (["unknown_room", "wrong_key", "rooms_full"].includes(error) && asked) {
        asked = false;
        stopPresenting(`Presenting: ${reply.error.msg}`);
        return true;
      } else if (error === "taken_over") {
        stopPresenting("Another tab or device presents this room now.");
        return true;
      } else if (reply.type === "presenter_left" && view.following) {
        note.textContent = "The presenter has left; the last picture stays until they are back.";
      } else if (reply.type === "state" && view.following) {
        note.textContent = "You see the presenter's view.";
      }
      return false;
    },
    onFollowInput() {
      say("You are following the presenter: press Take a copy to explore on your own.");
    },
  };
  options.hooks.handlers = handlers;

  takeCopy.addEventListener("click", () => {
    if (gone) { // nothing to copy: an own view, from the start
      location.href = "/";
      return;
    }
    view.detach();
    viewElement.classList.remove("following");
    bar.remove();
    container.append(button, box); // a copy can be presented in turn
    // A reload now opens this student's own view, not the room.
    const params = new URLSearchParams(location.search);
    params.delete("follow");
    const search = params.toString();
    history.replaceState(null, "", location.pathname + (search ? `?${search}` : "") + location.hash);
    say("This is your own copy now: your drags move only it.");
  });

  function toggle() {
    if (presenting) box.hidden = !box.hidden; // the room stays; the box comes and goes
    else if (!asked) ask(null);
  }
  button.addEventListener("click", toggle);
  copy.addEventListener("click", async () => {
    try {
      await navigator.clipboard.writeText(link.href);
      say("Follow link copied.");
    } catch {
      say("Copy the follow link by hand (no clipboard permission here).");
    }
  });
  if (keys) {
    document.addEventListener("keydown", (event) => {
      const target = event.target;
      if (view.following) return;
      if (target instanceof HTMLInputElement || target instanceof HTMLTextAreaElement) return;
      if (event.key !== "p" || event.ctrlKey || event.metaKey || event.altKey) return;
      if (document.querySelector("dialog[open]")) return;
      event.preventDefault();
      toggle();
    });
  }
  return { get presenting() { return presenting; }, toggle };
}

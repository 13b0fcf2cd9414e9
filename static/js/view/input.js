// Pointer input of the live view: mouse, pen and touch become drags.
//
// The course's motion callback sees one mouse motion event at a time with the
// button held; so does the server. This module turns browser pointer events
// into the protocol's down / drag / up messages, in CSS pixels relative to
// the view's top-left corner:
//
//   mouse: left rotates, right translates x/y, middle translates z;
//          left+right or shift+left also translate z (trackpads have no middle
//          button), ctrl+left (or cmd+left) translates x/y (one-button mice).
//   touch: one finger rotates, two fingers translate (move them together for
//          x/y, pinch for z).
//
// Moves are read from `pointerrawupdate` where the browser has it: it fires as
// the input arrives, while `pointermove` is aligned to animation frames (up
// to 16 ms later). Where it is missing, `pointermove` it is. Every move is
// reported; merging them (a 1000 Hz mouse, a slow server) is dragwindow.js's.

const RAW = "onpointerrawupdate" in window;

/** The protocol's button for a mouse/pen event's pressed buttons and modifiers, or null. */
export function buttonOf(event) {
  const b = event.buttons;
  if (b & 4 || (b & 3) === 3) return "middle";
  if (b & 1) {
    if (event.shiftKey) return "middle";
    if (event.ctrlKey || event.metaKey) return "right";
    return "left";
  }
  if (b & 2) return "right";
  return null;
}

/**
 * Listen to pointer events on `element` and report drags to `sink`:
 * sink.down(button, [x, y], timeStamp), sink.drag(button, from, to, timeStamp),
 * sink.up(timeStamp). Returns a function that removes the listeners.
 */
export function attachPointerInput(element, sink) {
  let mouse = null; // {id, button, last: [x, y]}: the pointer down, and where it was last reported
  const touches = new Map(); // pointerId -> [x, y]
  let touchLast = null; // {mid: [x, y], dist} of the two-finger gesture

  const at = (e) => {
    const r = element.getBoundingClientRect();
    return [e.clientX - r.left, e.clientY - r.top];
  };

  function moveTo(to, button, timeStamp) {
    sink.drag(button, mouse.last, to, timeStamp);
    mouse.last = to;
  }

  function mouseMove(e) {
    const button = buttonOf(e);
    if (button === null) return; // all buttons released: pointerup follows
    const to = at(e);
    if (to[0] === mouse.last[0] && to[1] === mouse.last[1] && button === mouse.button) return;
    if (button !== mouse.button) {
      mouse.button = button;
      sink.down(button, mouse.last, e.timeStamp); // a new button is a new drag (a new scale)
    }
    moveTo(to, button, e.timeStamp);
  }

  function onDown(e) {
    if (e.pointerType === "touch") return touchDown(e);
    const button = buttonOf(e);
    if (button === null) return;
    e.preventDefault(); // no text selection, no middle-click autoscroll
    element.focus({ preventScroll: true });
    if (mouse) return; // a second button on the same pointer arrives as a move
    element.setPointerCapture(e.pointerId);
    mouse = { id: e.pointerId, button, last: at(e) };
    sink.down(button, mouse.last, e.timeStamp);
  }

  function onMove(e) {
    if (e.pointerType === "touch") return touchMove(e);
    if (mouse && e.pointerId === mouse.id) mouseMove(e);
  }

  function onUp(e) {
    if (e.pointerType === "touch") return touchUp(e);
    if (!mouse || e.pointerId !== mouse.id) return;
    if (e.type === "pointerup" && e.buttons !== 0) return; // one of two buttons released
    if (e.type === "pointerup") {
      const to = at(e); // the release point, if it moved since the last event
      if (to[0] !== mouse.last[0] || to[1] !== mouse.last[1]) moveTo(to, mouse.button, e.timeStamp);
    }
    mouse = null;
    sink.up(e.timeStamp);
  }

  // --- touch: one finger rotates, two translate
  function twoFinger() {
    const [a, b] = [...touches.values()];
    return { mid: [(a[0] + b[0]) / 2, (a[1] + b[1]) / 2], dist: Math.hypot(a[0] - b[0], a[1] - b[1]) };
  }

  function touchDown(e) {
    e.preventDefault();
    element.setPointerCapture(e.pointerId);
    touches.set(e.pointerId, at(e));
    if (touches.size === 1) sink.down("left", at(e), e.timeStamp);
    else if (touches.size === 2) {
      const start = twoFinger();
      touchLast = { ...start, start, kind: null, moved: new Set() };
    }
  }

  // Two fingers: the first few pixels decide between a pan (the midpoint moves:
  // translate x/y) and a pinch (the distance changes: translate z), and the
  // gesture keeps that meaning. Each finger reports its own moves, so a pan
  // looks like a pinch after one finger's event; only both fingers' moves tell.
  const DECIDE_PX = 6;
  function touchMove(e) {
    if (!touches.has(e.pointerId)) return;
    const before = touches.get(e.pointerId);
    const now = at(e);
    touches.set(e.pointerId, now);
    if (touches.size === 1) {
      sink.drag("left", before, now, e.timeStamp);
    } else if (touches.size === 2 && touchLast) {
      const next = twoFinger();
      let last = touchLast;
      if (!last.kind) {
        last.moved.add(e.pointerId);
        const panned = Math.hypot(next.mid[0] - last.start.mid[0], next.mid[1] - last.start.mid[1]);
        const pinched = Math.abs(next.dist - last.start.dist);
        // Until both fingers have moved, one finger's move is ambiguous (unless large).
        if (Math.max(panned, pinched) < (last.moved.size < 2 ? 5 * DECIDE_PX : DECIDE_PX)) return;
        last = { ...last.start, start: last.start, kind: pinched > panned ? "middle" : "right" };
        sink.down(last.kind, last.mid, e.timeStamp);
      }
      if (last.kind === "right") {
        sink.drag("right", last.mid, next.mid, e.timeStamp);
      } else {
        // Spreading the fingers brings the object closer: a middle drag downwards.
        const m = last.start.mid;
        const y0 = m[1] + (last.dist - last.start.dist);
        sink.drag("middle", [m[0], y0], [m[0], y0 + (next.dist - last.dist)], e.timeStamp);
      }
      touchLast = { ...next, start: last.start, kind: last.kind };
    }
  }

  function touchUp(e) {
    if (!touches.delete(e.pointerId)) return;
    if (touches.size === 0) sink.up(e.timeStamp);
    else if (touches.size === 1) {
      // Back to one finger: a new rotation drag from where it is.
      touchLast = null;
      sink.down("left", [...touches.values()][0], e.timeStamp);
    }
  }

  const prevent = (e) => e.preventDefault();
  // Mouse and pen moves come from pointerrawupdate where it exists; touch moves
  // always from pointermove (raw updates of touches are not sent by every browser).
  const onPointerMove = (e) => { if (!RAW || e.pointerType === "touch") onMove(e); };
  const onRawUpdate = (e) => { if (e.pointerType !== "touch") onMove(e); };
  const listeners = [
    ["pointerdown", onDown],
    ["pointermove", onPointerMove],
    ["pointerup", onUp],
    ["pointercancel", onUp],
    ["contextmenu", prevent], // right drags translate; no menu over the view
    ["auxclick", prevent],
  ];
  if (RAW) listeners.push(["pointerrawupdate", onRawUpdate]);
  for (const [type, fn] of listeners) element.addEventListener(type, fn);
  return () => {
    for (const [type, fn] of listeners) element.removeEventListener(type, fn);
  };
}

export const usesRawUpdate = RAW;

"""The keyframe animator in the live view, in headless Chromium (static/js/view/animator.js).

The course's keys on the real page, the panel's data attributes, playback through the
real server (its frames are the server's /keyframes/sample, sent back as state messages),
the course's file format both ways, and keyframes in the link.
"""

from __future__ import annotations

import base64
import json

import pytest

from quat_core import scene

from .test_view_page import open_view, wait_state

DEFAULT = scene.state_to_dict(scene.default_state())

# Every message the page sends on the view's WebSocket, for the tests to read.
RECORD_WS = """
window.__sent = [];
const send = WebSocket.prototype.send;
WebSocket.prototype.send = function (data) { window.__sent.push(JSON.parse(data)); return send.call(this, data); };
"""


@pytest.fixture()
def animator(page, live_server):
    page.add_init_script(RECORD_WS)
    return open_view(page, live_server)


def panel(page) -> dict:
    return page.evaluate("""() => {
        const p = document.querySelector('[data-testid="keyframes"]');
        return {count: +p.dataset.count, current: +p.dataset.current, playing: p.dataset.playing};
    }""")


def with_cube1_at(x: float) -> dict:
    return {**DEFAULT, "cube1": {"t": [x, 0.0, 0.0], "r": [1.0, 0.0, 0.0, 0.0]}}


def show(page, state):
    page.evaluate("(s) => window.__view.setState(s)", state)
    wait_state(page, state)


def make_keyframes(page, xs):
    """One keyframe per x: cube 1 at (x, 0, 0), made with the n key."""
    for x in xs:
        show(page, with_cube1_at(x))
        page.keyboard.press("n")


def cube1_x(page) -> float:
    return page.evaluate("() => window.__view.state.cube1.t[0]")


def test_the_course_keys_make_walk_and_delete_keyframes(animator):
    page = animator
    assert panel(page) == {"count": 0, "current": -1, "playing": "false"}
    make_keyframes(page, [0.0, 1.0, 2.0])
    assert panel(page) == {"count": 3, "current": 2, "playing": "false"}
    page.keyboard.press("<")  # the scene shows the previous keyframe
    wait_state(page, with_cube1_at(1.0))
    page.keyboard.press("<")
    wait_state(page, with_cube1_at(0.0))
    show(page, with_cube1_at(5.0))
    page.keyboard.press("n")  # inserted after the current one (0)
    assert panel(page)["current"] == 1 and panel(page)["count"] == 4
    page.keyboard.press(">")
    wait_state(page, with_cube1_at(1.0))
    show(page, with_cube1_at(-3.0))
    page.keyboard.press("u")  # keyframe 2 is now at -3
    show(page, DEFAULT)
    page.keyboard.press("c")
    wait_state(page, with_cube1_at(-3.0))
    page.keyboard.press("d")  # deletes 2: the previous one (1, at 5) becomes current and is shown
    assert panel(page) == {"count": 3, "current": 1, "playing": "false"}
    wait_state(page, with_cube1_at(5.0))
    page.keyboard.press("<")
    page.keyboard.press("d")  # the first deleted: the next one becomes current
    assert panel(page)["current"] == 0
    wait_state(page, with_cube1_at(5.0))
    # the list marks the current one
    marked = page.locator('[data-testid="keyframe-list"] li[aria-current="true"]')
    assert marked.count() == 1 and "keyframe 0" in marked.inner_text()
    page.keyboard.press("d")
    page.keyboard.press("d")
    assert panel(page) == {"count": 0, "current": -1, "playing": "false"}


def test_u_without_a_keyframe_acts_as_n_and_buttons_do_what_keys_do(animator):
    page = animator
    page.keyboard.press("u")
    assert panel(page) == {"count": 1, "current": 0, "playing": "false"}
    new = page.locator('[data-anim="n"]')
    box = new.bounding_box()
    assert box["height"] >= 36 and box["width"] >= 40  # finger-sized
    new.click()
    assert panel(page)["count"] == 2


def test_play_needs_four_keyframes_and_the_speed_is_clamped(animator):
    page = animator
    make_keyframes(page, [0.0, 1.0, 2.0])
    page.keyboard.press("y")
    assert panel(page)["playing"] == "false"
    assert "at least 4 keyframes" in page.locator('[data-testid="message"]').inner_text()
    ms = page.locator('[data-testid="anim-ms"]')
    assert ms.inner_text() == "2000 ms"
    page.keyboard.press("-")
    assert ms.inner_text() == "2100 ms"
    for _ in range(21):
        page.keyboard.press("+")
    assert ms.inner_text() == "100 ms"  # 2100 - 20 x 100, then clamped
    page.evaluate("() => window.__animator.load({frames: window.__animator.snapshot().frames, ms: 9900})")
    page.keyboard.press("-")
    page.keyboard.press("-")
    assert ms.inner_text() == "10000 ms"


def test_playback_runs_from_the_second_keyframe_to_the_one_before_last(animator):
    page = animator
    make_keyframes(page, [0.0, 1.0, 2.0, 3.0, 4.0])
    for _ in range(15):
        page.keyboard.press("+")  # 500 ms between keyframes: 30 frames a segment at 60 fps
    page.evaluate("() => { window.__sent.length = 0; }")
    page.keyboard.press("y")
    assert panel(page)["playing"] == "true"
    page.wait_for_function("() => document.querySelector('[data-testid=\"keyframes\"]').dataset.playing === 'false'",
                           timeout=15000)
    assert panel(page)["current"] == 3  # ends on the keyframe before last
    wait_state(page, with_cube1_at(3.0))
    frames = page.evaluate("() => window.__sent.filter((m) => m.type === 'state')")
    moving = [m for m in frames if m.get("moving")]
    xs = [m["state"]["cube1"]["t"][0] for m in moving]
    # Catmull-Rom through equally spaced keyframes: uniform motion from 1 to 3, in order
    assert xs[0] == pytest.approx(1.0) and all(1 - 1e-9 <= x <= 3 + 1e-9 for x in xs)
    assert xs == sorted(xs) and 5 <= len(moving) <= 60  # at most the 60 frames (a loaded machine skips some)
    # each on the 60 fps grid: 500 ms a segment is 30 frames, t = 1 + f / 30 (and x = t here)
    assert all(abs((x - 1) * 30 - round((x - 1) * 30)) < 1e-6 for x in xs)
    assert frames[-1].get("moving") is False  # the last one is drawn as a still
    # The frames are the server's: compare one with POST /keyframes/sample
    k = [[DEFAULT["sky"], with_cube1_at(x)["cube1"], DEFAULT["cube2"]] for x in (0.0, 1.0, 2.0, 3.0, 4.0)]
    mid = moving[len(moving) // 2]["state"]
    t = 1 + (mid["cube1"]["t"][0] - 1.0)  # uniform: x = t
    reply = page.evaluate("""async ([k, t]) => (await (await fetch('/api/v1/keyframes/sample', {method: 'POST',
        headers: {'Content-Type': 'application/json'}, body: JSON.stringify({keyframes: k, method: 'catmull_rom', t: [t]})})).json())""",
                          [k, t])
    assert reply["result"][0][1]["t"][0] == pytest.approx(mid["cube1"]["t"][0], abs=1e-9)


def test_matrix_lerp_frames_carry_the_squashed_matrices(animator):
    page = animator
    make_keyframes(page, [0.0, 1.0, 2.0, 3.0])
    page.select_option('[data-testid="anim-method"]', "matrix_lerp")
    for _ in range(15):
        page.keyboard.press("+")
    page.evaluate("() => { window.__sent.length = 0; }")
    page.keyboard.press("y")
    page.wait_for_function("() => document.querySelector('[data-testid=\"keyframes\"]').dataset.playing === 'false'",
                           timeout=15000)
    moving = page.evaluate("() => window.__sent.filter((m) => m.type === 'state' && m.moving)")
    assert moving and all(set(m["matrices"]) == {"cube1", "cube2"} for m in moving)


def test_y_stops_a_playback_where_it_is(animator):
    page = animator
    make_keyframes(page, [0.0, 1.0, 2.0, 3.0])
    page.keyboard.press("y")
    page.wait_for_function("() => window.__animator.stats.frames > 5")
    page.keyboard.press("y")
    assert panel(page)["playing"] == "false" and panel(page)["current"] == 1
    last = page.evaluate("() => window.__sent.filter((m) => m.type === 'state').pop()")
    assert last["moving"] is False  # the frame it stopped on, drawn as a still
    wait_state(page, last["state"])
    page.wait_for_timeout(300)
    assert cube1_x(page) == last["state"]["cube1"]["t"][0]  # nothing more was sent
    assert 1.0 <= cube1_x(page) < 2.0


def test_save_writes_the_course_file_format_and_load_reads_it_back(animator):
    page = animator
    make_keyframes(page, [0.0, 1.5, 2.0, 3.25])
    with page.expect_download() as info:
        page.keyboard.press("w")
    text = open(info.value.path()).read()
    lines = text.strip().split("\n")
    assert lines[0] == "4 3" and len(lines) == 1 + 4 * 3
    sky, cube1, cube2 = (list(map(float, lines[1 + j].split())) for j in range(3))
    assert sky == [*DEFAULT["sky"]["t"], *DEFAULT["sky"]["r"]]
    assert cube1 == [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0] and len(cube2) == 7
    assert list(map(float, lines[1 + 3 * 3 + 1].split()))[0] == 3.25  # keyframe 3's cube 1
    # A student's file, printed by C++ with 6 digits: read, normalized, shown
    student = "4 3\n" + "\n".join(
        f"0 0.25 4 1 0 0 0\n{x} 0 0 0.707107 0 0.707107 0\n1 0 0 1 0 0 0" for x in (-2, -1, 0, 1)) + "\n"
    page.keyboard.press("d")
    page.set_input_files('[data-testid="keyframes"] input[type=file]',
                         files=[{"name": "student.txt", "mimeType": "text/plain", "buffer": student.encode()}])
    page.wait_for_function("() => document.querySelector('[data-testid=\"keyframes\"]').dataset.count === '4'")
    assert panel(page)["current"] == 0
    page.wait_for_function("() => window.__view.state.cube1.t[0] === -2")
    r = page.evaluate("() => window.__view.state.cube1.r")
    assert abs(sum(c * c for c in r) - 1) < 1e-12
    bad = "2 5\n" + "0 0 0 1 0 0 0\n" * 10
    page.set_input_files('[data-testid="keyframes"] input[type=file]',
                         files=[{"name": "robot.txt", "mimeType": "text/plain", "buffer": bad.encode()}])
    page.wait_for_function("() => document.querySelector('[data-testid=\"message\"]').textContent.includes('5 RBTs')")
    assert panel(page)["count"] == 4  # unchanged


def test_keyframes_are_in_the_link_and_a_link_replays_them(animator, browser, live_server):
    page = animator
    make_keyframes(page, [0.0, 1.0, 2.0, 3.0])
    page.keyboard.press("-")
    # the URL follows a few times a second: wait for the last change to be written
    page.wait_for_function("""() => { const k = location.hash.split('&k=')[1];
        return k && JSON.parse(atob(k.replace(/-/g, '+').replace(/_/g, '/'))).ms === 2100; }""")
    part = page.evaluate("() => location.hash").split("&k=")[1]
    anim = json.loads(base64.urlsafe_b64decode(part + "=" * (-len(part) % 4)))
    assert len(anim["frames"]) == 4 and anim["ms"] == 2100 and anim["method"] == "catmull_rom"
    # a link with play set opens playing
    anim.update(play=True, ms=100)
    k = base64.urlsafe_b64encode(json.dumps(anim).encode()).decode().rstrip("=")
    other = browser.new_context(viewport={"width": 1100, "height": 760}).new_page()
    try:
        other.goto(f"{live_server.url}/#k={k}")
        other.wait_for_function("() => window.__animator && window.__animator.stats.ended >= 1", timeout=15000)
        assert panel(other) == {"count": 4, "current": 2, "playing": "false"}
        wait_state(other, with_cube1_at(2.0))
    finally:
        other.context.close()


def test_help_lists_the_animator_keys(animator):
    page = animator
    page.keyboard.press("h")
    text = page.locator("#help").inner_text()
    for words in ("new keyframe", "update the current keyframe", "copy the current keyframe", "next / previous",
                  "delete the current keyframe", "play / stop", "faster / slower", "save / load"):
        assert words in text, words


def test_download_animation_gives_a_webp(animator):
    page = animator
    make_keyframes(page, [0.0, 1.0, 2.0, 3.0])
    for _ in range(19):
        page.keyboard.press("+")  # 100 ms: a short animation
    with page.expect_download(timeout=30000) as info:
        page.locator('[data-testid="download-animation"]').click()
    data = open(info.value.path(), "rb").read()
    assert data[:4] == b"RIFF" and data[8:12] == b"WEBP"


def test_lesson_13_draws_both_paths_from_the_server_and_opens_the_animation_live(page, live_server):
    page.goto(live_server.url + "/lessons/13-keyframe-animation.html")
    page.wait_for_function("() => document.querySelector('#speeds').dataset.value")
    speeds = json.loads(page.locator("#speeds").get_attribute("data-value"))
    assert speeds["catmull_rom"] < 0.05 < speeds["linear"]  # a corner at k2 only for linear
    paths = json.loads(page.locator("#paths").get_attribute("data-value"))
    assert paths["catmull_rom"][0] == pytest.approx([-1.8, 0, -0.4]) == paths["linear"][0]
    page.locator('[data-testid="open-live"]').click()
    page.wait_for_function("() => window.__animator && window.__animator.stats.ended >= 1", timeout=20000)
    assert panel(page) == {"count": 5, "current": 3, "playing": "false"}


def test_prev_and_next_say_which_keyframe_is_shown(animator):
    page = animator
    make_keyframes(page, [0.0, 1.0, 2.0])
    page.keyboard.press("<")
    page.wait_for_function("() => document.querySelector('[data-testid=\"message\"]').textContent.includes('Keyframe 1 of 3')")
    page.keyboard.press(">")
    page.wait_for_function("() => document.querySelector('[data-testid=\"message\"]').textContent.includes('Keyframe 2 of 3')")


# ------------------------------------------------------------------ the units, each on its own

def test_the_play_clock_starts_with_its_samples_in_hand_and_keeps_t_across_a_speed_change(page, live_server):
    page.goto(live_server.url + "/css/app.css")  # a document of this origin, no page script
    out = page.evaluate("""async () => {
        const { PlayClock, FPS } = await import("/js/view/playclock.js");
        const asked = [];
        const sample = async (body) => { asked.push(body.t.length); return { result: body.t.map((t) => [t]) }; };
        const frames = [[], [], [], [], []];   // 5 keyframes: t from 1 to 3
        const clock = new PlayClock({ frames, method: "linear", ms: 1000, sample });
        const before = clock.advance(0);       // nothing in hand yet
        clock.chunk(0);
        await new Promise((r) => setTimeout(r, 0));
        const first = clock.advance(100);      // the clock starts now: t = 1
        const same = clock.advance(101);       // the same frame: nothing new
        const mid = clock.advance(100 + 1000); // one second later: t = 2
        clock.setMs(500, 2000);                // faster, from the t shown: new samples asked for
        const waiting = clock.advance(2000);
        await new Promise((r) => setTimeout(r, 0));
        const after = clock.advance(2000);
        const end = clock.advance(2000 + 500);
        return { before, first, same, mid, waiting, after, end, asked, count: clock.frameCount, FPS };
    }""")
    assert out["before"] is None and out["same"] is None and out["waiting"] is None
    assert (out["first"]["sample"]["t"], out["first"]["sample"]["rbts"], out["first"]["end"]) == (1, [1], False)
    assert out["mid"]["sample"]["t"] == 2 and out["after"]["sample"]["t"] == 2
    assert (out["end"]["sample"]["t"], out["end"]["end"]) == (3, True)
    # 2 segments at 60 fps: 121 frames at 1000 ms a segment, 61 at 500 ms
    assert out["FPS"] == 60 and out["count"] == 61 and out["asked"] == [121, 61]


def test_the_animation_file_reads_back_what_it_writes_and_says_what_is_wrong(page, live_server):
    page.goto(live_server.url + "/css/app.css")
    out = page.evaluate("""async () => {
        const f = await import("/js/view/animfile.js");
        const frames = [[{ t: [1, 2, 3], r: [1, 0, 0, 0] }, { t: [0, 0, 0], r: [0, 1, 0, 0] },
                         { t: [0.5, 0, 0], r: [0, 0, 0, 1] }]];
        const text = f.formatKeyframes(frames);
        const back = f.parseKeyframes(text);
        const errors = [];
        for (const bad of ["x", "1 2\\n0 0 0 1 0 0 0", "1 3\\n0 0 0 0 0 0 0\\n0 0 0 1 0 0 0\\n0 0 0 1 0 0 0"]) {
          try { f.parseKeyframes(bad); } catch (e) { errors.push(e.message); }
        }
        let big = null;
        try { await f.readKeyframesFile(new File(["x".repeat(f.MAX_FILE_BYTES + 1)], "big.txt")); }
        catch (e) { big = e.message; }
        const read = await f.readKeyframesFile(new File([text], "a.txt"));
        return { text, same: JSON.stringify(back) === JSON.stringify(frames), errors, big, read: read.length };
    }""")
    assert out["text"].splitlines()[:2] == ["1 3", "1 2 3 1 0 0 0"] and out["same"] and out["read"] == 1
    assert "numFrames numRbts" in out["errors"][0] and "3 objects" in out["errors"][1]
    assert "quaternion is zero" in out["errors"][2] and "too large" in out["big"]

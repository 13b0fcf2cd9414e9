"""The lecture page at ``/`` in headless Chromium, and the static files behind it.

Each drag is made with Playwright's mouse at whole-pixel page positions; the
state the page shows must be what ``quat_core.scene.drag`` gives for those
pixels (relative to the view's top-left corner, in the view's CSS size). The
``page`` fixture fails any test whose page logs a console error or warning.
"""

from __future__ import annotations

import base64
import json
import time

import pytest
from playwright.sync_api import expect

from quat_core import scene
from quatlab import pages

from .conftest import eventually
from .test_view_ws import expected_after, same_state

DEFAULT = scene.state_to_dict(scene.default_state())


def open_view(page, live_server, path="/"):
    page.goto(live_server.url + path)
    page.wait_for_function("() => window.__viewStats && window.__viewStats.stills >= 1 && window.__view.state")
    return page


def view_box(page):
    """The view's top-left corner in the page and its size in CSS pixels (what the page sends)."""
    return page.evaluate("""() => {
        const canvas = document.querySelector('[data-testid="view"]');
        const r = canvas.getBoundingClientRect();
        return {x: r.left, y: r.top, w: canvas.parentElement.clientWidth, h: canvas.parentElement.clientHeight};
    }""")


# Deep equality in the page (JSON text would differ: Python writes 1.0, JavaScript 1).
EQUAL = """(a, b) => {
    const eq = (x, y) => {
        if (x && y && typeof x === "object" && typeof y === "object") {
            const kx = Object.keys(x), ky = Object.keys(y);
            return kx.length === ky.length && kx.every((k) => eq(x[k], y[k]));
        }
        return x === y;
    };
    return eq(a, b);
}"""


def wait_state(page, state):
    """Wait until the page shows ``state`` (a JSON state object)."""
    page.wait_for_function(f"(s) => window.__view && window.__view.state && ({EQUAL})(window.__view.state, s)",
                           arg=state)


def page_state(page):
    return page.evaluate("() => window.__view.state")


def wait_for_still_of_new_state(page, stills_before, old_state):
    """Wait for a new still of a new state, with no moving frame after it: the last reply is
    that still, or a reply without an image (a release after the still: it is current)."""
    page.wait_for_function(
        f"([n, old]) => window.__viewStats.stills > n && !({EQUAL})(window.__view.state, old)"
        " && (window.__view.reply.image === null || window.__view.reply.image.still)",
        arg=[stills_before, old_state])


def mouse_drag(page, button, start, end, shift=False):
    """Drag from start to end (offsets in the view) in one move; return the drag as the view saw it."""
    box = view_box(page)
    x0, y0 = round(box["x"] + start[0]), round(box["y"] + start[1])
    x1, y1 = round(box["x"] + end[0]), round(box["y"] + end[1])
    if shift:
        page.keyboard.down("Shift")
    page.mouse.move(x0, y0)
    page.mouse.down(button=button)
    page.mouse.move(x1, y1)
    page.mouse.up(button=button)
    if shift:
        page.keyboard.up("Shift")
    return box, [x0 - box["x"], y0 - box["y"]], [x1 - box["x"], y1 - box["y"]]


# ---------------------------------------------------------------- the page

def test_the_page_loads_with_the_mode_line_and_a_still(page, live_server):
    requests = []
    page.on("request", lambda r: requests.append(r.url))
    open_view(page, live_server)
    expect(page.get_by_test_id("mode")).to_have_text(scene.describe(scene.default_state()))
    assert page_state(page) == DEFAULT
    reply = page.evaluate("() => window.__view.reply")
    assert reply["image"]["still"] and reply["image"]["format"] == "png"
    # Everything comes from this server: no CDN.
    assert requests and all(u.startswith(live_server.url) or u.startswith("ws://127.0.0.1") for u in requests)
    # The canvas is kept at device pixels: its bitmap is the CSS size times devicePixelRatio.
    box, dpr = view_box(page), page.evaluate("devicePixelRatio")
    size = page.evaluate("() => { const c = document.querySelector('[data-testid=view]'); return [c.width, c.height]; }")
    assert size == [round(box["w"] * dpr), round(box["h"] * dpr)]


@pytest.mark.parametrize("button,expect", [("left", "left"), ("right", "right"), ("middle", "middle")])
def test_a_drag_with_each_button_moves_the_cube_as_quat_core_says(page, live_server, button, expect):
    open_view(page, live_server)
    before = page.evaluate("window.__viewStats.stills")
    box, a, b = mouse_drag(page, button, (300, 250), (340, 215))
    wait_for_still_of_new_state(page, before, DEFAULT)
    expected = expected_after([(expect, a, b)], width=box["w"], height=box["h"])
    assert same_state(page_state(page), expected, 1e-9)
    page.wait_for_function("() => window.__viewStats.stillDelays.length >= 1")  # the still after the release


def test_shift_left_drag_translates_in_z_like_the_middle_button(page, live_server):
    open_view(page, live_server)
    before = page.evaluate("window.__viewStats.stills")
    box, a, b = mouse_drag(page, "left", (300, 250), (300, 180), shift=True)
    wait_for_still_of_new_state(page, before, DEFAULT)
    expected = expected_after([("middle", a, b)], width=box["w"], height=box["h"])
    assert same_state(page_state(page), expected, 1e-9)
    assert expected["cube1"]["r"] == DEFAULT["cube1"]["r"]  # a translation: no rotation


def test_the_view_has_no_context_menu(page, live_server):
    open_view(page, live_server)
    prevented = page.evaluate("""() => {
        const e = new MouseEvent('contextmenu', {bubbles: true, cancelable: true});
        document.querySelector('[data-testid="view"]').dispatchEvent(e);
        return e.defaultPrevented;
    }""")
    assert prevented


def test_keys_and_buttons_cycle_eye_object_and_frame(page, live_server):
    open_view(page, live_server)
    state = scene.default_state()
    for k, how in [("v", "key"), ("o", "key"), ("m", "key"), ("a", "button"), ("v", "button"), ("o", "button")]:
        state, message = scene.key(state, k)
        if how == "key":
            page.keyboard.press(k)
        else:
            page.locator(f'button[data-key="{k}"]').click()
        wait_state(page, scene.state_to_dict(state))
        expect(page.get_by_test_id("mode")).to_have_text(scene.describe(state))  # written with the numbers
        assert page.get_by_test_id("message").text_content() == message
    page.keyboard.press("r")
    wait_state(page, DEFAULT)


def test_a_sky_move_while_the_eye_is_a_cube_is_refused_with_a_message(page, live_server):
    open_view(page, live_server)
    state = scene.default_state()
    for k in "voo":
        page.keyboard.press(k)
        state, _ = scene.key(state, k)
    wait_state(page, scene.state_to_dict(state))
    box, a, b = mouse_drag(page, "left", (300, 250), (360, 200))
    refused = scene.drag(state, box["w"], box["h"], "left", a, b)
    assert refused.motion is None
    message = page.get_by_test_id("message")
    message.filter(has_text=refused.message).wait_for()  # not the key o's reply, which says "Cannot edit" too
    assert message.text_content() == refused.message
    assert page_state(page) == scene.state_to_dict(state)


def fragment_state(url):
    fragment = url.partition("#")[2]
    if not fragment.startswith("s="):
        return None
    data = fragment[2:]
    return json.loads(base64.urlsafe_b64decode(data + "=" * (-len(data) % 4)))


def url_state(page):
    """The state in the page's address bar now (None before the page writes one). Read
    through location.href: Playwright updates page.url only while it handles events."""
    return fragment_state(page.evaluate("location.href"))


def test_a_reload_restores_the_state_from_the_url(page, live_server):
    open_view(page, live_server)
    before = page.evaluate("window.__viewStats.stills")
    mouse_drag(page, "left", (250, 250), (330, 290))
    wait_for_still_of_new_state(page, before, DEFAULT)
    moved = page_state(page)
    # The URL follows the state a few times a second; it holds the contract's state object.
    eventually(lambda: url_state(page) == moved, "the URL's state")
    assert moved["version"] == 1
    page.reload()
    # The reloaded page's first still may be the initial scene when its messages reach the
    # server after FIRST_STILL_DELAY_S (it failed once so at load 15): wait for the state.
    wait_state(page, moved)


def test_a_shared_link_opens_the_same_view_in_a_new_page(page, live_server):
    state, _ = scene.key(scene.state_from_dict(expected_after([("right", [10, 10], [90, 60])])), "m")
    data = base64.urlsafe_b64encode(json.dumps(scene.state_to_dict(state)).encode()).decode().rstrip("=")
    page.goto(f"{live_server.url}/#s={data}")
    wait_state(page, scene.state_to_dict(state))
    expect(page.get_by_test_id("mode")).to_have_text(scene.describe(state))


def test_a_broken_link_shows_the_initial_scene_and_says_why(page, live_server):
    page.goto(f"{live_server.url}/#s=not-base64-json")
    page.wait_for_function("() => window.__view && window.__view.state")
    assert page_state(page) == DEFAULT
    assert "not readable" in page.get_by_test_id("message").text_content()


def test_two_pages_at_once_do_not_affect_each_other(page, browser, live_server):
    other_context = browser.new_context(viewport={"width": 900, "height": 700})
    other = other_context.new_page()
    problems = []
    other.on("console", lambda m: problems.append(m.text) if m.type in ("error", "warning") else None)
    try:
        open_view(page, live_server)
        open_view(other, live_server)
        before = page.evaluate("window.__viewStats.stills")
        mouse_drag(page, "left", (250, 250), (320, 300))
        wait_for_still_of_new_state(page, before, DEFAULT)
        other.keyboard.press("v")
        after_v = scene.state_to_dict(scene.key(scene.default_state(), "v")[0])
        wait_state(other, after_v)
        assert page_state(page)["eye"] == "sky" and page_state(page)["cube1"] != DEFAULT["cube1"]
        assert page_state(other)["cube1"] == DEFAULT["cube1"]
    finally:
        other_context.close()
    assert not problems


def test_the_numbers_beside_the_view_follow_the_state(page, live_server):
    open_view(page, live_server)
    before = page.evaluate("window.__viewStats.stills")
    mouse_drag(page, "left", (250, 250), (300, 230))
    wait_for_still_of_new_state(page, before, DEFAULT)
    frames = page.evaluate("() => window.__view.reply.frames")
    w = frames["object"]["rbt"]["r"][0]
    # The numbers are written a few times a second, the last reply always: wait for it.
    expect(page.get_by_test_id("frame-object")).to_contain_text(f"{w:.3f}")
    shown = page.get_by_test_id("frame-object").text_content()
    assert shown.startswith("cube 1")
    cells = page.locator('[data-testid="modelview"] td').all_text_contents()
    assert len(cells) == 16
    assert [float(c.replace("\u2212", "-")) for c in cells] == pytest.approx(
        [x for row in frames["modelview"] for x in row], abs=6e-4)


def test_download_png_gets_a_server_rendered_still(page, live_server):
    open_view(page, live_server)
    with page.expect_download() as download:
        page.get_by_test_id("download").click()
    path = download.value.path()
    with open(path, "rb") as f:
        data = f.read()
    assert data.startswith(b"\x89PNG\r\n\x1a\n")


def test_copy_link_offers_the_link_of_this_view(page, live_server):
    open_view(page, live_server)
    page.keyboard.press("o")
    page.wait_for_function("() => window.__view.state.object === 'cube2'")
    eventually(lambda: (url_state(page) or {}).get("object") == "cube2", "the URL's object")
    page.get_by_test_id("copy-link").click()
    link = page.get_by_test_id("link")
    link.wait_for()
    assert fragment_state(link.input_value())["object"] == "cube2"


def test_help_opens_with_h_and_closes_with_escape(page, live_server):
    open_view(page, live_server)
    page.keyboard.press("h")
    assert page.locator("#help").is_visible()
    page.keyboard.press("Escape")
    assert not page.locator("#help").is_visible()


def test_projector_mode_has_large_type(page, live_server):
    open_view(page, live_server)
    normal = page.evaluate("parseFloat(getComputedStyle(document.body).fontSize)")
    open_view(page, live_server, "/?mode=projector")
    assert page.evaluate("document.documentElement.classList.contains('projector')")
    big = page.evaluate("parseFloat(getComputedStyle(document.body).fontSize)")
    assert big >= 24 and big >= 1.5 * normal
    # The large numbers still fit: each of q and t on one line, nothing cut at the panel's edge.
    page.get_by_test_id("frame-object").filter(has_text="q =").wait_for()
    fit = page.evaluate("""(() => {
        const panel = document.querySelector('.panel');
        const dd = document.querySelector('[data-testid="frame-object"]');
        const line = parseFloat(getComputedStyle(dd).lineHeight);
        return { lines: Math.round(dd.getBoundingClientRect().height / line),
                 inside: panel.scrollWidth <= panel.clientWidth };
    })()""")
    assert fit == {"lines": 3, "inside": True}, fit


def test_every_button_has_a_label_and_takes_the_keyboard_focus(page, live_server):
    open_view(page, live_server)
    buttons = page.locator("button:visible")
    assert buttons.count() >= 8
    for i in range(buttons.count()):
        b = buttons.nth(i)
        assert (b.text_content() or b.get_attribute("aria-label") or "").strip()
        b.focus()
        assert b.evaluate("el => document.activeElement === el")
    view = page.get_by_test_id("view")
    view.focus()
    assert view.evaluate("el => document.activeElement === el")


# ---------------------------------------------------------------- static files

@pytest.fixture()
def pages_app(tmp_path):
    from fastapi import FastAPI

    (tmp_path / "index.html").write_text("<p>home</p>")
    (tmp_path / "lessons").mkdir()
    (tmp_path / "lessons" / "index.html").write_text("<p>lessons</p>")
    (tmp_path / "css").mkdir()
    (tmp_path / "css" / "a.css").write_text("p{}")
    (tmp_path.parent / "secret.txt").write_text("secret")
    app = FastAPI()
    pages.mount(app, tmp_path)
    return app


def _get(app, path):
    from fastapi.testclient import TestClient

    with TestClient(app) as c:
        return c.get(path, follow_redirects=False)


def test_static_serves_index_lessons_and_files_only_inside_the_folder(pages_app):
    app = pages_app
    assert _get(app, "/").text == "<p>home</p>"
    assert _get(app, "/lessons/").text == "<p>lessons</p>"
    assert _get(app, "/lessons").status_code in (301, 307)  # to /lessons/
    assert _get(app, "/css/a.css").headers["content-type"].startswith("text/css")
    assert _get(app, "/css/").status_code == 404  # a folder without index.html: no listing
    assert _get(app, "/../secret.txt").status_code == 404
    assert _get(app, "/%2e%2e/secret.txt").status_code == 404
    assert _get(app, "/missing.js").status_code == 404


def test_the_real_static_folder_has_the_page_and_a_favicon(app):
    from fastapi.testclient import TestClient

    client = TestClient(app)
    r = client.get("/favicon.ico")
    assert r.status_code == 200 and r.headers["content-type"].startswith("image/")
    home = client.get("/")
    assert home.status_code == 200 and 'data-testid="mode"' in home.text
    assert client.get("/js/view/view.js").headers["content-type"].startswith(("text/javascript", "application/javascript"))


def test_one_finger_rotates_and_two_fingers_translate(browser, live_server):
    context = browser.new_context(viewport={"width": 1100, "height": 760}, has_touch=True)
    page = context.new_page()
    problems = []
    page.on("console", lambda m: problems.append(m.text) if m.type in ("error", "warning") else None)
    try:
        open_view(page, live_server)
        cdp = context.new_cdp_session(page)
        box = view_box(page)
        x0, y0 = round(box["x"]) + 300, round(box["y"]) + 250

        def touch(kind, *points):
            cdp.send("Input.dispatchTouchEvent", {"type": kind, "touchPoints": [
                {"x": x, "y": y, "id": i} for i, (x, y) in enumerate(points)]})

        def rel(x, y):
            return [x - box["x"], y - box["y"]]

        one = [(x0, y0), (x0 + 20, y0 - 10), (x0 + 45, y0 - 15)]
        touch("touchStart", one[0])
        for p in one[1:]:
            touch("touchMove", p)
        touch("touchEnd")
        rotated = expected_after([("left", rel(*a), rel(*b)) for a, b in zip(one, one[1:])],
                                 width=box["w"], height=box["h"])
        wait_state(page, rotated)

        a0, b0 = (x0, y0), (x0 + 100, y0)
        steps = [(10, 10), (20, 20), (30, 24)]
        touch("touchStart", a0, b0)
        for dx, dy in steps:
            touch("touchMove", (a0[0] + dx, a0[1] + dy), (b0[0] + dx, b0[1] + dy))
        touch("touchEnd")
        mid0 = rel(x0 + 50, y0)
        mid1 = rel(x0 + 50 + steps[-1][0], y0 + steps[-1][1])
        moved = expected_after([("right", mid0, mid1)], state=scene.state_from_dict(rotated),
                               width=box["w"], height=box["h"])
        page.wait_for_function(f"(s) => window.__view.state && ({EQUAL})(window.__view.state.cube1.r, s.cube1.r)"
                               " && Math.abs(window.__view.state.cube1.t[0] - s.cube1.t[0]) < 1e-9"
                               " && Math.abs(window.__view.state.cube1.t[1] - s.cube1.t[1]) < 1e-9", arg=moved)
        assert same_state(page_state(page), moved, 1e-9)  # a pan is a translation: the sum of its steps
    finally:
        context.close()
    assert not problems


def test_arrow_keys_on_the_focused_view_drag_it(page, live_server):
    open_view(page, live_server)
    box = view_box(page)
    page.get_by_test_id("view").focus()
    page.keyboard.press("ArrowRight")
    c = [box["w"] / 2, box["h"] / 2]
    rotated = expected_after([("left", c, [c[0] + 10, c[1]])], width=box["w"], height=box["h"])
    wait_state(page, rotated)
    page.keyboard.press("Shift+ArrowUp")
    moved = expected_after([("right", c, [c[0], c[1] - 10])], state=scene.state_from_dict(rotated),
                           width=box["w"], height=box["h"])
    wait_state(page, moved)


def test_on_a_high_density_screen_the_canvas_has_device_pixels(browser, live_server):
    context = browser.new_context(viewport={"width": 900, "height": 600}, device_scale_factor=2)
    page = context.new_page()
    problems = []
    page.on("console", lambda m: problems.append(m.text) if m.type in ("error", "warning") else None)
    try:
        open_view(page, live_server)
        box = view_box(page)
        # The first still may be of the default 640x480 viewport (when the page's viewport
        # message comes after FIRST_STILL_DELAY_S, as under load): wait for the right one.
        want = [round(box["w"] * 2), round(box["h"] * 2)]
        size = "() => { const c = document.querySelector('[data-testid=view]'); return [c.width, c.height]; }"
        page.wait_for_function(f"() => JSON.stringify(({size})()) === '{json.dumps(want, separators=(',', ':'))}'",
                               timeout=10_000)
        # Drags are still in CSS pixels: the same drag turns the cube as on a 1x screen.
        before = page.evaluate("window.__viewStats.stills")
        box, a, b = mouse_drag(page, "left", (200, 200), (240, 180))
        wait_for_still_of_new_state(page, before, DEFAULT)
        assert same_state(page_state(page), expected_after([("left", a, b)], width=box["w"], height=box["h"]), 1e-9)
    finally:
        context.close()
    assert not problems


def test_the_page_asks_for_packed_frames_and_reads_both_framings(page, live_server, monkeypatch):
    """The page opens its view with ?frames=packed and gets every frame as one binary
    message; from a server that does not pack (older, or another implementation: a state
    reply as text, then its image) it shows the frames just the same."""
    texts, urls = [], []

    def watch(ws):
        urls.append(ws.url)
        ws.on("framereceived", lambda payload: texts.append(payload) if isinstance(payload, str) else None)

    page.on("websocket", watch)
    open_view(page, live_server)
    before = page.evaluate("window.__viewStats.stills")
    mouse_drag(page, "left", (200, 200), (240, 180))
    wait_for_still_of_new_state(page, before, DEFAULT)
    assert "frames=packed" in urls[0]
    assert not [t for t in texts if json.loads(t).get("image")]  # no frame's reply came as text

    from quatlab.view import protocol
    monkeypatch.setattr(protocol, "packed_frames", lambda websocket: False)
    page.reload()
    page.wait_for_function("() => window.__viewStats && window.__viewStats.stills >= 1 && window.__view.state")
    state = page_state(page)
    before = page.evaluate("window.__viewStats.stills")
    mouse_drag(page, "left", (200, 200), (240, 180))
    wait_for_still_of_new_state(page, before, state)
    assert [t for t in texts if json.loads(t).get("image")]  # this time the replies came as text


#: Holds the messages of the page's first WebSocket until ``window.__releaseViewSocket()``
#: (then delivers them in order, at once), so that a test can act while the page waits for
#: the server's hello and release it within the same task.
HOLD_FIRST_CONNECTION = """(() => {
    const Real = window.WebSocket;
    window.__held = null;
    window.WebSocket = class extends Real {
        set onmessage(handler) {
            if (window.__held !== null) { super.onmessage = handler; return; }
            const held = window.__held = [];
            window.__releaseViewSocket = () => { held.open = true; held.splice(0).forEach((f) => f()); };
            super.onmessage = (event) => {
                if (held.open) handler.call(this, event);
                else held.push(() => handler.call(this, event));
            };
        }
        get onmessage() { return super.onmessage; }
    };
})();"""


def test_a_resize_while_the_connection_opens_ends_at_the_new_size(page, live_server):
    """The view is resized while the page waits for the server's hello, which then comes in
    the same task: the view must end at its new size. (It did not: the old size waited in the
    outbox and went out after the one onOpen sent, and the resize observed next was skipped
    as a repeat, so the server kept drawing the old size.)"""
    page.add_init_script(HOLD_FIRST_CONNECTION)
    page.goto(live_server.url + "/")
    page.wait_for_function("() => window.__held && window.__held.length >= 1")  # the hello, held
    page.wait_for_timeout(100)  # the page's first layout, and its size observed
    page.evaluate("""() => {
        const v = document.querySelector('#view');
        v.style.flex = 'none'; v.style.width = '640px'; v.style.height = '480px';
        window.__releaseViewSocket();
    }""")
    page.wait_for_function("() => window.__view.size.width === 640 && window.__view.size.height === 480",
                           timeout=10_000)
    page.wait_for_timeout(500)  # and no later still of the old size takes it back
    assert page.evaluate("window.__view.size") == {"width": 640, "height": 480}


def test_after_a_dropped_connection_the_page_reconnects_with_its_state(page, live_server, monkeypatch):
    from quatlab.view.session import ViewSession

    open_view(page, live_server)
    page.keyboard.press("o")
    after_o = scene.state_to_dict(scene.key(scene.default_state(), "o")[0])
    wait_state(page, after_o)
    real = ViewSession.frames
    broken = []

    def break_once(self):
        if not broken:
            broken.append(True)
            raise RuntimeError("a deliberate bug: the server closes this connection with 1011")
        return real(self)

    monkeypatch.setattr(ViewSession, "frames", break_once)
    page.keyboard.press("m")  # this reply fails: the server closes the connection
    page.get_by_test_id("status").filter(has_text="reconnecting").wait_for()
    page.keyboard.press("v")  # while there is no connection: it waits for the next one
    page.wait_for_function("() => document.querySelector('[data-testid=status]').textContent === 'connected'")
    assert broken
    # The new connection got the page's state back, then the waiting key (the key
    # whose reply failed is lost with its connection).
    wait_state(page, scene.state_to_dict(scene.key(scene.state_from_dict(after_o), "v")[0]))


def test_without_pointerrawupdate_the_view_falls_back_to_pointermove(page, live_server):
    # As in a browser without the event: the module checks `"onpointerrawupdate" in window`.
    page.add_init_script("delete Window.prototype.onpointerrawupdate; delete window.onpointerrawupdate;")
    open_view(page, live_server)
    assert not page.evaluate("'onpointerrawupdate' in window")
    before = page.evaluate("window.__viewStats.stills")
    box, a, b = mouse_drag(page, "left", (300, 250), (330, 270))
    wait_for_still_of_new_state(page, before, DEFAULT)
    assert same_state(page_state(page), expected_after([("left", a, b)], width=box["w"], height=box["h"]), 1e-9)


def test_after_server_side_closes_the_page_backs_off_and_says_when_it_retries(page, live_server, monkeypatch):
    from quatlab.view.session import ViewSession

    open_view(page, live_server)
    calls = []

    def always_broken(self):
        calls.append(time.monotonic())
        raise RuntimeError("a deliberate bug: every connection is closed with 1011")

    monkeypatch.setattr(ViewSession, "frames", always_broken)
    page.keyboard.press("o")  # this connection and every new one is closed by the server
    seen = []
    deadline = time.monotonic() + 6
    while time.monotonic() < deadline:
        text = page.get_by_test_id("status").text_content()
        if not seen or seen[-1] != text:
            seen.append(text)
        time.sleep(0.05)
    monkeypatch.undo()
    delays = [float(t.split("reconnecting in ")[1].split(" s")[0]) for t in seen if "reconnecting in" in t]
    assert len(delays) >= 2 and delays == sorted(delays) and delays[-1] >= 1.5 * delays[0], seen
    assert len(calls) <= 6, f"{len(calls)} connections in 6 s: the page did not back off"
    assert page.get_by_test_id("status").get_attribute("data-kind") in ("error", "ok")
    page.wait_for_function("() => document.querySelector('[data-testid=status]').textContent === 'connected'",
                           timeout=40000)


def test_frames_are_drawn_off_the_main_thread_and_moving_frames_fill_the_view(page, live_server):
    open_view(page, live_server)
    assert page.evaluate("window.__viewStats.offThread") is True
    box = view_box(page)
    canvas = page.evaluate("() => { const r = document.querySelector('[data-testid=view]').getBoundingClientRect();"
                           " return [r.width, r.height]; }")
    assert abs(canvas[0] - box["w"]) < 1 and abs(canvas[1] - box["h"]) < 1  # it fills the view, whatever its bitmap
    before = page.evaluate("window.__viewStats.frames")
    page.mouse.move(box["x"] + 100, box["y"] + 100)
    page.mouse.down()
    for i in range(20):
        page.mouse.move(box["x"] + 100 + 5 * i, box["y"] + 100 + 2 * i)
        page.wait_for_timeout(16)
    page.mouse.up()
    page.wait_for_function(f"() => window.__viewStats.frames > {before} && window.__viewStats.stillDelays.length > 0")
    assert page.evaluate("window.__view.size") == {"width": round(box["w"]), "height": round(box["h"])}


# ---------------------------------------------------------------- the page's units, each on its own

def in_page(page, live_server, script, arg=None):
    """Run ``script`` (an async function of the modules' URLs' exports) in a page of this server."""
    if not page.url.startswith(live_server.url):
        page.goto(live_server.url + "/css/app.css")  # a document of this origin, no page script
    return page.evaluate(script, arg)


def test_dom_el_builds_attributes_and_children_and_download_hands_over_a_file(page, live_server):
    built = in_page(page, live_server, """async () => {
        const { el } = await import("/js/dom.js");
        const b = el("button", { type: "button", "data-anim": "n" }, "New ", el("kbd", {}, "n"));
        return b.outerHTML;
    }""")
    assert built == '<button type="button" data-anim="n">New <kbd>n</kbd></button>'
    with page.expect_download() as download:
        page.evaluate("""async () => {
            const { downloadBlob } = await import("/js/dom.js");
            downloadBlob(new Blob(["4 3\\n"], { type: "text/plain" }), "a.txt");
        }""")
    assert download.value.suggested_filename == "a.txt"
    assert open(download.value.path()).read() == "4 3\n"


def test_the_drag_window_merges_drags_beyond_the_window_and_keeps_the_order(page, live_server):
    sent = in_page(page, live_server, """async () => {
        const { DragWindow } = await import("/js/view/dragwindow.js");
        const sent = [], drags = [];
        let now = 1000;
        const out = new DragWindow({ transmit: (m) => sent.push({ ...m }), maxOutstanding: 2, minGapMs: 0,
          now: () => now, onDragSent: (id, stamps) => drags.push([id, stamps]) });
        out.send({ type: "down", button: "left", at: [0, 0] });   // 1
        out.drag("left", [0, 0], [1, 0], 10);                      // 2: the window is full now
        out.drag("left", [1, 0], [2, 0], 11);                      // held
        out.drag("left", [2, 0], [3, 0], 12);                      // merged into it
        const before = sent.length;
        out.acked(1);                                              // room for one: the merged drag
        out.drag("left", [3, 0], [4, 0], 13);                      // held again (2 outstanding)
        out.send({ type: "up" });                                  // the held drag goes first
        return { before, sent, drags, outstanding: out.outstanding };
    }""")
    assert sent["before"] == 2
    assert [(m["type"], m.get("from"), m.get("to"), m["id"]) for m in sent["sent"]] == [
        ("down", None, None, 1), ("drag", [0, 0], [1, 0], 2), ("drag", [1, 0], [3, 0], 3),
        ("drag", [3, 0], [4, 0], 4), ("up", None, None, 5)]
    assert sent["drags"] == [[2, [10]], [3, [11, 12]], [4, [13]]]
    assert sent["outstanding"] == 4


def test_the_drag_window_spaces_drags_by_the_gap_and_refuses_a_followers_input(page, live_server):
    out = in_page(page, live_server, """async () => {
        const { DragWindow } = await import("/js/view/dragwindow.js");
        const sent = [];
        let now = 0;
        const refused = [];
        const out = new DragWindow({ transmit: (m) => sent.push(m.to), minGapMs: 4, now: () => now,
          refuse: (m) => (m.type === "key" ? (refused.push(m), true) : false) });
        out.drag("left", [0, 0], [1, 0], 0);     // sent at 0
        now = 1;
        out.drag("left", [1, 0], [2, 0], 1);     // too soon: waits for the gap
        out.drag("left", [2, 0], [3, 0], 1);     // merged
        const soon = sent.length;
        now = 10;
        await new Promise((r) => setTimeout(r, 50));
        const id = out.send({ type: "key", key: "v" });
        return { soon, sent, id, refused: refused.length };
    }""")
    assert out["soon"] == 1 and out["sent"] == [[1, 0], [3, 0]]
    assert out["id"] == 0 and out["refused"] == 1


def test_view_stats_match_each_frame_to_the_input_it_shows(page, live_server):
    s = in_page(page, live_server, """async () => {
        const { ViewStats } = await import("/js/view/stats.js");
        const stats = new ViewStats();
        stats.dragSent(2, [100, 104]);
        stats.dragSent(3, [108]);
        const moving = { input: 2, image: { still: false, server_ms: 3, render_ms: 2, scale: 0.5 } };
        stats.arrived(moving, new ArrayBuffer(10));
        stats.drawn(moving, 110, 112);           // shows drag 2 (two pointer events), not 3
        stats.released(120);                     // drag 3 not shown yet: its still is timed
        const still = { input: 4, image: { still: true } };
        stats.arrived(still, new ArrayBuffer(30));
        stats.drawn(still, 125, 130);
        stats.released(140);                     // the still is current: 0
        return { ...stats };
    }""")
    assert s["latencies"] == [12, 8, 22] and s["arrivals"] == [10, 6, 17]
    assert s["frames"] == 1 and s["stills"] == 1 and s["stillDelays"] == [10, 0]
    assert s["bytes"] == 40 and s["movingBytes"] == 10 and s["scales"] == [0.5] and s["drawMs"] == [2, 5]


# ---------------------------------------------------------------- what a student sees

def test_the_buttons_below_the_message_do_not_move_when_a_message_appears(page, live_server):
    open_view(page, live_server)
    row = page.locator('[role="group"][aria-label="Scene keys"]')
    before = row.bounding_box()["y"]
    page.evaluate("() => window.__view.setState({version: 1, eye: 'nowhere'})")  # refused: a long message
    page.wait_for_function("() => document.querySelector('[data-testid=\"message\"]').dataset.kind === 'error'")
    lines = page.evaluate("""() => { const m = document.querySelector('[data-testid="message"]');
        return Math.round(m.scrollHeight / parseFloat(getComputedStyle(m).lineHeight)); }""")
    assert lines >= 2, page.inner_text('[data-testid="message"]')  # a message that wraps, as refusals do
    assert row.bounding_box()["y"] == before, (lines, page.inner_text('[data-testid="message"]'))


def test_on_a_phone_the_scene_buttons_are_finger_sized(browser, live_server):
    context = browser.new_context(viewport={"width": 390, "height": 844}, is_mobile=True, has_touch=True)
    try:
        page = context.new_page()
        open_view(page, live_server)
        heights = page.eval_on_selector_all(".panel .btn", "bs => bs.filter((b) => b.offsetParent)"
                                            ".map((b) => [b.textContent.trim(), b.getBoundingClientRect().height])")
        assert heights and all(h >= 44 for _, h in heights), [b for b in heights if b[1] < 44]
    finally:
        context.close()

"""Presenting and following in headless Chromium: the Present button, /?follow=ROOM,
Take a copy, and a lesson's embedded view presented the same way.

Two pages (two browser contexts: two students' laptops) on one live server.
The ``page`` fixture fails a test on any console error or warning; the second
page gets the same check here.
"""

from __future__ import annotations

import re

import pytest

from .conftest import watched_page
from .test_view_page import mouse_drag, open_view, page_state, wait_for_still_of_new_state, wait_state


@pytest.fixture()
def second(browser):
    """Another laptop: its own context, console errors fail the test too."""
    with watched_page(browser, 640, 900) as pg:
        yield pg


def start_presenting(page, key=False):
    if key:
        page.locator('[data-testid="view"]').focus()
        page.keyboard.press("p")
    else:
        page.click('[data-testid="present"]')
    page.wait_for_selector('[data-testid="presenting"]:not([hidden])')
    link = page.get_attribute('[data-testid="follow-link"]', "href")
    assert "/?follow=" in link
    return link


def followers_shown(page, n):
    page.wait_for_function(f"() => document.querySelector('[data-testid=\"followers\"]').textContent === '{n} following'")


def presenter_drags(page, start, end):
    """Drag on the presenter's page and wait for its still of the new state."""
    old, stills = page_state(page), page.evaluate("() => window.__viewStats.stills")
    mouse_drag(page, "left", start, end)
    wait_for_still_of_new_state(page, stills, old)


def frames(page):
    return page.evaluate("() => window.__viewStats.frames + window.__viewStats.stills")


def test_present_follow_and_take_a_copy(page, second, live_server):
    open_view(page, live_server)
    link = start_presenting(page, key=True)
    # The QR code is an image the server made of that link.
    page.wait_for_function("() => { const q = document.querySelector('[data-testid=\"qr\"]');"
                           " return q.complete && q.naturalWidth > 100; }")
    followers_shown(page, 0)

    second.goto(link)
    second.wait_for_function("() => window.__viewStats && window.__viewStats.stills >= 1 && window.__view.state")
    assert second.is_visible('[data-testid="following"]') and second.is_visible('[data-testid="take-copy"]')
    followers_shown(page, 1)
    # The follower shows the presenter's frame, scaled to its own window (letterboxed, not stretched).
    fit = second.evaluate("() => getComputedStyle(document.querySelector('[data-testid=\"view\"]')).objectFit")
    assert fit == "contain"
    size = second.evaluate("() => [window.__view.size.width, window.__view.size.height]")
    assert size == page.evaluate("() => [window.__view.size.width, window.__view.size.height]")

    # The presenter drags: the follower sees the same state.
    before = frames(second)
    presenter_drags(page, (200, 200), (260, 230))
    wait_state(second, page_state(page))
    assert frames(second) > before

    # The follower's drag and keys move nothing, and it is told why.
    presenter_state = page_state(page)
    mouse_drag(second, "left", (100, 100), (180, 140))
    second.keyboard.press("v")
    second.wait_for_function("() => document.querySelector('[data-testid=\"message\"]').textContent.includes('Take a copy')")
    page.wait_for_timeout(300)
    assert page_state(page) == presenter_state and page_state(second) == presenter_state

    # Take a copy: an own view from the presenter's state; its drags move only it.
    second.click('[data-testid="take-copy"]')
    second.wait_for_function("() => !document.querySelector('[data-testid=\"following\"]') && !window.__view.following")
    followers_shown(page, 0)
    assert "follow=" not in second.url
    second.wait_for_function("() => window.__view.size.width === document.querySelector('#view').clientWidth")
    stills = second.evaluate("() => window.__viewStats.stills")
    mouse_drag(second, "left", (100, 100), (180, 140))
    second.wait_for_function("(n) => window.__viewStats.stills > n", arg=stills)
    second.wait_for_function(f"() => JSON.stringify(window.__view.state.cube1) !== '{__import__('json').dumps(presenter_state['cube1'], separators=(',', ':'))}'")
    page.wait_for_timeout(300)
    assert page_state(page) == presenter_state
    # A copy can be presented in turn.
    assert second.is_visible('[data-testid="present"]')


def test_the_presenter_reloads_and_resumes_its_room(page, second, live_server):
    open_view(page, live_server)
    link = start_presenting(page)
    second.goto(link)
    second.wait_for_function("() => window.__viewStats && window.__viewStats.stills >= 1")
    followers_shown(page, 1)
    page.reload()
    second.wait_for_function("() => document.querySelector('[data-testid=\"following-note\"]').textContent.includes('left')"
                             " || window.__viewStats.stills >= 1")
    page.wait_for_selector('[data-testid="presenting"]:not([hidden])')
    assert page.get_attribute('[data-testid="follow-link"]', "href") == link  # the same room
    followers_shown(page, 1)
    page.wait_for_function("() => window.__viewStats && window.__viewStats.stills >= 1")
    presenter_drags(page, (200, 200), (240, 260))
    wait_state(second, page_state(page))
    second.wait_for_function("() => document.querySelector('[data-testid=\"following-note\"]').textContent.includes('presenter\\'s view')")


def test_an_unknown_room_says_so(second, live_server):
    second.goto(live_server.url + "/?follow=AAAAAAAAAAAAAAAA")
    second.wait_for_function("() => document.querySelector('[data-testid=\"following-note\"]').textContent.includes('no room')")
    assert second.inner_text('[data-testid="take-copy"]') == "Open your own view"
    second.click('[data-testid="take-copy"]')
    second.wait_for_url(re.compile(re.escape(live_server.url) + r"/(#.*)?$"))
    second.wait_for_function("() => window.__viewStats && window.__viewStats.stills >= 1 && !window.__view.following")


def test_a_lessons_view_is_presented_and_followed_the_same_way(page, second, live_server):
    page.goto(live_server.url + "/lessons/01-hello-world-3d.html")
    page.wait_for_function("() => document.querySelector('[data-testid=\"present\"]')")
    page.wait_for_function("() => { const c = document.querySelector('canvas.view-canvas'); return c && c.width > 16; }")
    link = start_presenting(page)
    second.goto(link)
    second.wait_for_function("() => window.__viewStats && window.__viewStats.stills >= 1")
    followers_shown(page, 1)
    # The lesson's view size is what the follower gets.
    width = page.evaluate("() => document.querySelector('canvas.view-canvas').width")
    assert second.evaluate("() => window.__view.size.width") == width


def contrast(fg: str, bg: str) -> float:
    """WCAG contrast ratio of two CSS rgb() colours."""
    def luminance(css):
        parts = [float(x) / 255 for x in re.findall(r"[\d.]+", css)[:3]]
        lin = [c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4 for c in parts]
        return 0.2126 * lin[0] + 0.7152 * lin[1] + 0.0722 * lin[2]
    a, b = sorted((luminance(fg), luminance(bg)), reverse=True)
    return (a + 0.05) / (b + 0.05)


def test_the_present_buttons_key_cap_stays_readable_while_presenting(page, live_server):
    open_view(page, live_server)
    start_presenting(page)
    assert page.get_attribute('[data-testid="present"]', "aria-pressed") == "true"
    colours = page.eval_on_selector('[data-testid="present"] kbd',
                                    "k => [getComputedStyle(k).color, getComputedStyle(k).backgroundColor]")
    assert contrast(*colours) >= 4.5, colours


def test_a_follower_sees_no_editing_buttons_until_it_takes_a_copy(page, second, live_server):
    open_view(page, live_server)
    link = start_presenting(page)
    second.goto(link)
    second.wait_for_function("() => window.__viewStats && window.__viewStats.stills >= 1")
    for selector in ('[data-key="v"]', '[data-key="r"]', '[data-testid="keyframes"]', '[data-anim="n"]'):
        assert not second.locator(selector).is_visible(), selector
    assert second.locator('[data-action="help"]').is_visible()  # help is not an edit
    second.click('[data-testid="take-copy"]')
    second.wait_for_function("() => !window.__view.following")
    for selector in ('[data-key="v"]', '[data-testid="keyframes"]'):
        assert second.locator(selector).is_visible(), selector


def test_an_unknown_room_says_so_once_and_the_status_is_not_connected(second, live_server):
    second.goto(live_server.url + "/?follow=AAAAAAAAAAAAAAAA")
    second.wait_for_function("() => document.querySelector('[data-testid=\"following-note\"]').textContent.includes('no room')")
    second.wait_for_function("() => !document.querySelector('[data-testid=\"status\"]').textContent.startsWith('connect')")
    assert "not following" in second.inner_text('[data-testid="status"]')
    assert "no room" not in second.inner_text('[data-testid="message"]')  # said once, in the following bar

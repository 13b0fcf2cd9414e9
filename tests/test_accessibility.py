"""WCAG 2.1 AA: axe-core's WCAG 2.0/2.1 A and AA rules over every page, in real Chromium.

axe-core is vendored in tests/vendor/axe-core (see its README); it is injected
as an init script through the DevTools protocol, so the pages keep their
Content-Security-Policy. Every page is audited settled (its widgets answered,
its exercises loaded), and again with the controls a reader opens: the
tutor's feedback, link and worked solution, the projector mode.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.test_lessons import LESSONS, feedback, fill_answer, open_lesson, settle, wait_js

AXE = Path(__file__).resolve().parent / "vendor" / "axe-core" / "axe.min.js"
TAGS = ["wcag2a", "wcag2aa", "wcag21a", "wcag21aa"]


def violations(page) -> list[str]:
    """One line per violated rule: its id, how many elements, and the first few of them."""
    found = page.evaluate(
        """async (tags) => (await axe.run(document, {runOnly: {type: 'tag', values: tags}, resultTypes: ['violations']}))
             .violations.map((v) => `${v.id} (${v.nodes.length}): ${v.help} — ` +
                 v.nodes.slice(0, 4).map((n) => n.target.join(' ')).join(' | '))""", TAGS)
    return found


@pytest.fixture()
def audited(page):
    page.context.add_init_script(path=str(AXE))
    return page


def test_axe_is_vendored_with_its_licence():
    assert AXE.stat().st_size > 100_000
    assert "Mozilla Public License" in (AXE.parent / "LICENSE").read_text()


@pytest.mark.parametrize("query", ["", "?mode=projector"])
def test_live_view_has_no_violations(audited, live_server, query):
    audited.goto(f"{live_server.url}/{query}")
    # The audit is of the page with its first still and the panel's numbers in it.
    wait_js(audited, "() => window.__viewStats && window.__viewStats.stills >= 1 && typeof axe === 'object'")
    assert violations(audited) == []


@pytest.mark.parametrize("query", ["", "?mode=projector"])
def test_lessons_index_has_no_violations(audited, live_server, query):
    audited.goto(f"{live_server.url}/lessons/{query}")
    wait_js(audited, "() => document.querySelectorAll('#lesson-list li').length > 0")
    assert violations(audited) == []


@pytest.mark.parametrize("slug", LESSONS)
def test_every_lesson_has_no_violations_with_its_tutor_open(audited, live_server, slug):
    open_lesson(audited, live_server, slug)  # every step shown, every picture drawn
    assert violations(audited) == [], "the lesson as loaded"
    for k in range(audited.locator(".exercise[data-suite]").count()):
        ex = audited.locator(".exercise[data-suite]").nth(k)
        fill_answer(ex, *["0"] * ex.locator("form.answer input[type=text]").count())
        feedback(audited, ex)
        ex.locator("button.show-me").click()
        wait_js(audited, "(k) => document.querySelectorAll('.exercise[data-suite]')[k].dataset.solution === '1'", k)
    assert violations(audited) == [], "with the tutor's feedback, link and solution"


@pytest.mark.parametrize("slug", ["05-representation", "08-slerp", "11-arcball"])
def test_projector_mode_has_no_violations(audited, live_server, slug):
    """Projector mode shows one step at a time: audit each of them, the exercise's with its tutor open."""
    open_lesson(audited, live_server, slug, "?mode=projector")
    steps = audited.locator("main section.step").count()
    for k in range(steps):
        audited.keyboard.press("PageDown") if k else None
        wait_js(audited, "(n) => document.body.dataset.step === String(n)", k + 1)
        settle(audited)
        assert violations(audited) == [], f"step {k + 1}"
    ex = audited.locator(".exercise[data-suite]").first
    # The lesson ends on its summary: go back to the exercise's step (a tutor link does the same).
    ex.evaluate("""(el) => { const all = [...document.querySelectorAll('main section.step')];
        location.hash = '#step-' + (all.indexOf(el.closest('section.step')) + 1); }""")
    wait_js(audited, "() => document.querySelector('.exercise[data-suite]').offsetParent !== null")
    ex.locator("button.show-me").click()
    wait_js(audited, "() => document.querySelector('.exercise[data-suite]').dataset.solution === '1'")
    assert violations(audited) == [], "the exercise with its solution"


def test_api_docs_have_no_violations(audited, live_server):
    audited.goto(f"{live_server.url}/docs")
    audited.wait_for_selector('[data-path="/api/v1/quat/slerp"]', timeout=30000)  # Swagger UI builds the page (slow under load)
    assert violations(audited) == [], "the operations collapsed"
    # An operation opened, with its parameters, schemas and "Try it out".
    audited.locator('[data-path="/api/v1/quat/slerp"]').first.click()
    audited.wait_for_selector(".opblock.is-open .opblock-body", timeout=5000)
    audited.locator(".models-control, .models h4").first.click()
    assert violations(audited) == [], "an operation and the schemas opened"


def test_presenting_following_and_the_animator_have_no_violations(audited, live_server):
    """The controls of the lecture: the Present box with its link and QR code, four keyframes
    in the animator's panel while it plays, and a follower's page with its badge and Take a copy."""
    audited.goto(f"{live_server.url}/")
    # The n key makes a keyframe only once the scene has arrived (else it says "Wait for the
    # scene"): a canvas is there before the server's first reply, which CI's load can delay.
    wait_js(audited, "() => !!(window.__view && window.__view.state) && typeof axe === 'object'")
    audited.locator('[data-testid="present"]').click()
    wait_js(audited, "() => !!document.querySelector('[data-testid=\"follow-link\"]').href")
    for _ in range(4):
        audited.evaluate("() => window.__animator.handleKey(new KeyboardEvent('keydown', {key: 'n'}))")
    wait_js(audited, "() => document.querySelector('[data-testid=\"keyframes\"]').dataset.count === '4'")
    audited.evaluate("() => window.__animator.handleKey(new KeyboardEvent('keydown', {key: 'y'}))")
    wait_js(audited, "() => document.querySelector('[data-testid=\"keyframes\"]').dataset.playing === 'true'")
    assert violations(audited) == [], "presenting, with the animator playing"
    follow = audited.locator('[data-testid="follow-link"]').get_attribute("href")
    other = audited.context.new_page()
    other.goto(follow)
    wait_js(other, "() => !!document.querySelector('[data-testid=\"following\"]') && typeof axe === 'object'")
    other.wait_for_timeout(300)
    assert violations(other) == [], "following"

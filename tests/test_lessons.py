"""The tutorial pages (static/lessons/) in headless Chromium.

Every lesson loads without a console error or warning (the ``page`` fixture
fails the test on any), typesets its formulas, links to its neighbours and
mounts a graded exercise; an exercise answered right and wrong gets the
grader's verdict and message; PageUp/PageDown walk the steps and then the
lessons; ``?mode=projector`` shows one step at a time; a bookmarked URL
brings a widget back. The per-lesson widgets are checked against quat_core
in test_lesson_widgets.py.
"""

from __future__ import annotations

import json
import re
import time
from pathlib import Path

import httpx
import numpy as np
import pytest

from quat_core import quat, rbt

from .conftest import eventually

STATIC = Path(__file__).resolve().parent.parent / "static"

LESSONS = [
    "01-hello-world-3d", "02-moving-things", "03-quaternion-units", "04-why-not-matrices-or-euler",
    "05-representation", "06-operations", "07-power-and-cycles", "08-slerp", "09-lerp",
    "10-rigid-body-transforms", "11-arcball", "12-the-code", "13-keyframe-animation",
]


# --- helpers shared with test_lesson_widgets.py -------------------------------

def wait_js(page, fn: str, arg=None, timeout: float = 15.0) -> None:
    """Poll a JS predicate until it is true.

    Playwright's own wait_for_function compiles its predicate in the page with
    eval, which the pages' Content-Security-Policy (script-src 'self') forbids;
    page.evaluate goes through the DevTools protocol and is not affected.
    """
    eventually(lambda: page.evaluate(fn, arg), f"{fn} ({arg!r})", timeout)


def settle(page, timeout: float = 45.0) -> None:
    """Wait until every widget update the page started has answered (and, in projector
    mode, the step shown has been fitted to the screen again)."""
    wait_js(page, "() => document.documentElement.dataset.pending === '0' && !document.body.dataset.fitting",
            timeout=timeout)


def open_lesson(page, server, slug: str, query: str = "", exercises: bool = True) -> None:
    page.goto(f"{server.url}/lessons/{slug}.html{query}")
    settle(page)
    if exercises:
        wait_js(page, "() => [...document.querySelectorAll('.exercise')].every(e => e.dataset.ready === '1')")


def value(page, selector: str):
    """The exact numbers a widget shows, from its data-value attribute."""
    raw = page.locator(selector).first.get_attribute("data-value")
    assert raw is not None, f"{selector} shows no value"
    return json.loads(raw)


def set_range(page, element_id: str, v) -> None:
    """Move a slider as a user does (value, then an input event) and wait for the server."""
    page.evaluate(
        """([id, v]) => { const el = document.getElementById(id); el.value = String(v);
                          el.dispatchEvent(new Event('input', {bubbles: true})); }""",
        [element_id, v])
    settle(page)


def set_select(page, element_id: str, v: str) -> None:
    page.select_option(f"#{element_id}", v)
    settle(page)


def as_rbt(d) -> "rbt.RigTForm":
    """The API's {"t", "r"} as quat_core's RigTForm."""
    return rbt.RigTForm(tuple(d["t"]), tuple(d["r"]))


def same(a, b, tol: float = 1e-9) -> bool:
    return np.allclose(np.asarray(a, float), np.asarray(b, float), atol=tol, rtol=0)


def query_of(page) -> dict:
    from urllib.parse import parse_qs, urlparse

    # location.href, not page.url: Playwright updates page.url only while it handles events,
    # which a loop that polls with time.sleep does not let it do.
    return {k: v[0] for k, v in parse_qs(urlparse(page.evaluate("location.href")).query).items()}


def wait_query(page, key: str, expected: str) -> None:
    wait_js(page, "([k, v]) => new URLSearchParams(location.search).get(k) === v", [key, expected], timeout=5)


# --- every lesson ------------------------------------------------------------

def test_every_lesson_has_a_page_and_the_index_lists_them_in_order(page, live_server):
    for slug in LESSONS:
        assert (STATIC / "lessons" / f"{slug}.html").is_file()
        assert (STATIC / "lessons" / "js" / f"{slug}.js").is_file()
    page.goto(f"{live_server.url}/lessons/")
    items = page.locator("#lesson-list li")
    assert items.count() == len(LESSONS)
    hrefs = [items.nth(i).locator("a").get_attribute("href") for i in range(len(LESSONS))]
    assert hrefs == [f"/lessons/{s}.html" for s in LESSONS]
    for i in range(len(LESSONS)):
        assert len(items.nth(i).locator(".summary").text_content()) > 40


@pytest.mark.parametrize("slug", LESSONS)
def test_lesson_loads_typeset_with_neighbours_and_an_exercise(page, live_server, slug):
    # Every other lesson in projector mode (the widget tests open them all in the normal one).
    i = LESSONS.index(slug)
    projector = i % 2 == 1
    open_lesson(page, live_server, slug, "?mode=projector" if projector else "")
    if projector:
        steps = page.locator("section.step")
        assert [steps.nth(k).is_visible() for k in range(steps.count())].count(True) == 1
    assert page.locator(".katex").count() >= 3, "formulas are typeset by KaTeX"
    assert page.locator(".katex-error").count() == 0, "no formula failed to parse"
    assert page.locator("section.step").count() >= 3
    assert page.locator("#lesson-number").text_content() == f"Lesson {i + 1} of {len(LESSONS)}"
    prev = page.locator("header nav.pager a[rel=prev]")
    nxt = page.locator("header nav.pager a[rel=next]")
    assert prev.count() == (1 if i > 0 else 0)
    assert nxt.count() == (1 if i < len(LESSONS) - 1 else 0)
    q = "?mode=projector" if projector else ""
    if i > 0:
        assert prev.get_attribute("href") == f"/lessons/{LESSONS[i - 1]}.html{q}"
    if i < len(LESSONS) - 1:
        assert nxt.get_attribute("href") == f"/lessons/{LESSONS[i + 1]}.html{q}"
    exercises = page.locator(".exercise[data-suite]")
    assert exercises.count() >= 1
    for k in range(exercises.count()):
        ex = exercises.nth(k)
        case = json.loads(ex.get_attribute("data-case"))
        cases = httpx.get(f"{live_server.url}/api/v1/grade/{ex.get_attribute('data-suite')}/cases",
                          params={"seed": ex.get_attribute("data-seed"), "n": 1}).json()["cases"]
        assert case == cases[0], "the question shown is the grader's seeded case"
        shown = ex.locator(".case-input").text_content()
        assert "{" not in shown and '"' not in shown, f"the question reads as numbers, not JSON: {shown}"
    # At a laptop's width no number box (of the steps shown) hides part of its value behind a scrollbar.
    clipped = page.evaluate("""[...document.querySelectorAll('.value')]
        .filter((e) => e.offsetParent && e.scrollWidth > e.clientWidth + 2).map((e) => e.id)""")
    assert clipped == [], f"value boxes too narrow for their formula: {clipped}"
    # No widget reported a server error.
    assert page.locator(".status.error, .feedback.error").count() == 0


def test_no_page_refers_to_anything_off_the_server():
    """Offline and CSP-ready: no CDN, no inline script or handler, no inline style in the HTML."""
    for html in (STATIC / "lessons").glob("*.html"):
        text = html.read_text()
        assert "http://" not in text and "https://" not in text and "//cdn" not in text, html.name
        assert not re.search(r"<script(?![^>]*\bsrc=)[^>]*>", text), f"inline script in {html.name}"
        assert not re.search(r"\son[a-z]+=", text), f"inline handler in {html.name}"
        assert " style=" not in text, f"inline style in {html.name}"
    for js in (STATIC / "lessons" / "js").glob("*.js"):
        assert "https://" not in js.read_text(), js.name
    assert (STATIC / "vendor" / "katex" / "LICENSE").is_file()


# --- exercises ---------------------------------------------------------------

def fill_answer(exercise, *texts: str) -> None:
    inputs = exercise.locator("form.answer input[type=text]")
    for k, text in enumerate(texts):
        inputs.nth(k).fill(text)
    # Clear the last verdict first, so feedback() waits for this one.
    exercise.locator(".feedback").evaluate("el => { el.textContent = ''; }")
    exercise.locator("button.check").click()


def feedback(page, exercise) -> str:
    exercise.locator(".feedback").element_handle()
    wait_js(page, "(id) => document.querySelector(`.exercise[data-suite='${id}'] .feedback`).textContent.length > 0",
            exercise.get_attribute("data-suite"))
    return exercise.locator(".feedback").text_content()


def as_text(v) -> str:
    return ", ".join(repr(float(x)) for x in v)


def test_exercise_answered_right_and_wrong_with_the_graders_message(page, live_server):
    open_lesson(page, live_server, "07-power-and-cycles")
    cn_ex = page.locator('.exercise[data-suite="cn"]')
    case = json.loads(cn_ex.get_attribute("data-case"))
    right = quat.cn(case["input"]["q"])
    wrong = [-c for c in right]

    fill_answer(cn_ex, as_text(wrong))
    text = feedback(page, cn_ex)
    graded = httpx.post(f"{live_server.url}/api/v1/grade/cn", json={
        "seed": int(cn_ex.get_attribute("data-seed")), "n": 1, "compare": "exact",
        "answers": [{"id": case["id"], "output": wrong}]}).json()["cases"][0]
    assert not graded["passed"]
    assert text.startswith("Not yet") and graded["message"] in text, "the grader's own words are shown"
    assert "cn" in text and cn_ex.get_attribute("data-passed") == "0"

    fill_answer(cn_ex, as_text(right))
    assert feedback(page, cn_ex).startswith("Right")
    assert cn_ex.get_attribute("data-passed") == "1"

    # A badly shaped answer is caught before it is sent, with what is missing.
    pow_ex = page.locator('.exercise[data-suite="pow"]')
    fill_answer(pow_ex, "1, 2")
    assert "needs 4 numbers" in feedback(page, pow_ex)
    case = json.loads(pow_ex.get_attribute("data-case"))
    # Hand answers to four decimals pass: the page grades with atol 1e-3, not 1e-6.
    by_hand = [round(c, 4) for c in quat.pow(case["input"]["q"], case["input"]["alpha"])]
    fill_answer(pow_ex, as_text(by_hand))
    assert feedback(page, pow_ex).startswith("Right")

    # Checking the same right answer again is one more try, not one more solve.
    fill_answer(cn_ex, as_text(right))
    assert feedback(page, cn_ex).startswith("Right")

    # Progress is kept in localStorage, one solve per distinct question, and the index shows it.
    progress = json.loads(page.evaluate("localStorage.getItem('quatlab.lessons.progress')"))
    assert progress["07-power-and-cycles"]["cn"] == {"solved": [int(cn_ex.get_attribute("data-seed"))], "tried": 3}
    page.evaluate("""localStorage.setItem('quatlab.lessons.progress', JSON.stringify({...JSON.parse(
        localStorage.getItem('quatlab.lessons.progress')), '03-quaternion-units': {multiply: {solved: [], tried: 1}}}))""")
    # Lesson 7 is done once its concept checks are answered right too (test_lesson_checks.py tests them).
    page.evaluate("() => document.querySelectorAll('.concept button[data-correct]').forEach((b) => b.click())")
    page.goto(f"{live_server.url}/lessons/")
    items = page.locator("#lesson-list li")
    assert [items.nth(i).get_attribute("data-status") for i in (2, 5, 6)] == ["tried", "not started", "done"]
    assert items.nth(6).locator(".status-badge").text_content().strip() == "✓ done"
    page.click("#forget")
    assert page.locator('#lesson-list li[data-status="not started"]').count() == len(LESSONS)
    assert page.evaluate("localStorage.getItem('quatlab.lessons.progress')") is None


def test_rbt_and_matrix_answers_are_read_into_the_right_shape(page, live_server):
    open_lesson(page, live_server, "10-rigid-body-transforms")
    ex = page.locator('.exercise[data-suite="rbt_multiply"]')
    case = json.loads(ex.get_attribute("data-case"))
    got = rbt.multiply(as_rbt(case["input"]["a"]), as_rbt(case["input"]["b"]))
    fill_answer(ex, as_text(got.t), as_text(got.r))
    assert feedback(page, ex).startswith("Right")

    open_lesson(page, live_server, "04-why-not-matrices-or-euler")
    ex = page.locator('.exercise[data-suite="to_matrix"]')
    case = json.loads(ex.get_attribute("data-case"))
    m = np.asarray(quat.to_matrix(case["input"]["q"]), float)
    rows = [as_text(r) for r in m]
    # Graded in stages: row 1 alone, then rows 1-2 with row 2 wrong, then all four to the grader.
    fill_answer(ex, rows[0], "", "", "")
    assert feedback(page, ex) == "Row 1 is right. Now row 2."
    assert ex.get_attribute("data-passed") is None, "a stage is not a try"
    fill_answer(ex, rows[0], as_text(m.T[1]), "", "")
    text = feedback(page, ex)
    assert text.startswith("Not yet: Row 1 is right, but row 2 is not right"), text
    assert "rows and columns are swapped" in text, "the hint for a transposed row"
    fill_answer(ex, rows[0], "1, 2", "", "")
    assert "needs 4 numbers" in feedback(page, ex)
    fill_answer(ex, *rows)
    assert feedback(page, ex).startswith("Right")
    fill_answer(ex, *[as_text(r) for r in m.T])
    assert feedback(page, ex).startswith("Not yet")

    # Lesson 1 asks for E⁻¹ as a matrix: its input is shown as the matrix E = T(t)R(r).
    open_lesson(page, live_server, "01-hello-world-3d")
    ex = page.locator('.exercise[data-suite="rbt_inverse"]')
    case = json.loads(ex.get_attribute("data-case"))
    a = as_rbt(case["input"]["a"])
    e = np.asarray(rbt.to_matrix(a), float)
    assert same(json.loads(ex.get_attribute("data-shown"))["a"], e)
    assert ex.locator(".case-input dt").text_content() == "E"
    assert "{" not in ex.locator(".case-input").text_content()
    inv = np.asarray(rbt.to_matrix(rbt.inverse(a)), float)
    wrong_t = inv.copy()
    wrong_t[:3, 3] = -e[:3, 3]
    fill_answer(ex, *[as_text(r) for r in wrong_t])
    text = feedback(page, ex)
    assert text.startswith("Not yet: Row") and "not −t but −Rᵗt" in text, text
    fill_answer(ex, *[as_text(r) for r in inv])
    assert feedback(page, ex).startswith("Right")
    assert ex.get_attribute("data-passed") == "1"


def test_new_question_gives_new_numbers_and_the_seed_is_bookmarkable(page, live_server):
    open_lesson(page, live_server, "03-quaternion-units", "?ex-multiply=123")
    ex = page.locator('.exercise[data-suite="multiply"]')
    assert ex.get_attribute("data-seed") == "123"
    first = json.loads(ex.get_attribute("data-case"))
    expected = httpx.get(f"{live_server.url}/api/v1/grade/multiply/cases", params={"seed": 123, "n": 1}).json()
    assert first == expected["cases"][0]
    ex.locator("button.new-question").click()
    wait_js(page, "() => { const e = document.querySelector('.exercise'); return e.dataset.ready === '1' && e.dataset.seed !== '123'; }")
    seed = ex.get_attribute("data-seed")
    assert json.loads(ex.get_attribute("data-case")) != first
    wait_query(page, "ex-multiply", seed)
    # Reloading the bookmarked URL asks the same question again.
    case = ex.get_attribute("data-case")
    page.reload()
    wait_js(page, "() => document.querySelector('.exercise').dataset.ready === '1'")
    assert page.locator(".exercise").get_attribute("data-case") == case


# --- navigation --------------------------------------------------------------

def current_step(page) -> int:
    return int(page.evaluate("document.body.dataset.step"))


def test_pagedown_and_pageup_walk_the_steps_then_the_lessons(page, live_server):
    open_lesson(page, live_server, "05-representation")
    n = page.locator("section.step").count()
    assert current_step(page) == 1
    # A focused slider does not swallow the clicker's keys (nor move).
    page.focus("#theta")
    before = page.input_value("#theta")
    for k in range(2, n + 1):
        page.keyboard.press("PageDown")
        assert current_step(page) == k
        assert page.locator("section.step.current").count() == 1
        assert page.url.endswith(f"#step-{k}")
    assert page.input_value("#theta") == before
    page.keyboard.press("PageUp")
    assert current_step(page) == n - 1
    page.keyboard.press("PageDown")
    # Wait for the next lesson by its URL: a bare expect_navigation() also takes a
    # same-document navigation (the replaceState of "#step-4" just before, whose
    # event can reach Playwright late) and returns while the page is still on lesson 5.
    with page.expect_navigation(url="**/lessons/06-operations.html*"):
        page.keyboard.press("PageDown")
    assert page.url.startswith(f"{live_server.url}/lessons/06-operations.html")
    settle(page)
    assert current_step(page) == 1
    with page.expect_navigation(url="**/lessons/05-representation.html*"):
        page.keyboard.press("PageUp")
    assert "/lessons/05-representation.html" in page.url
    settle(page)
    assert current_step(page) == n, "PageUp from a lesson's start lands on the previous lesson's last step"


def test_index_pagedown_starts_the_first_lesson_and_keeps_projector_mode(page, live_server):
    page.goto(f"{live_server.url}/lessons/?mode=projector")
    assert page.evaluate("document.documentElement.classList.contains('projector')")
    assert page.locator("#lesson-list li").first.is_visible(), "projector mode shows the lesson list"
    with page.expect_navigation(url=f"**/lessons/{LESSONS[0]}.html*"):
        page.keyboard.press("PageDown")
    assert page.url.startswith(f"{live_server.url}/lessons/{LESSONS[0]}.html?mode=projector")
    settle(page)
    # PageUp on the very first step of the first lesson stays put.
    page.keyboard.press("PageUp")
    assert current_step(page) == 1 and LESSONS[0] in page.url


def test_projector_mode_shows_one_step_and_follows_the_links(page, live_server):
    open_lesson(page, live_server, "08-slerp", "?mode=projector")
    assert page.evaluate("document.documentElement.classList.contains('projector')")
    steps = page.locator("section.step")
    visible = [steps.nth(i).is_visible() for i in range(steps.count())]
    assert visible == [True] + [False] * (steps.count() - 1)
    page.keyboard.press("PageDown")
    assert not steps.nth(0).is_visible() and steps.nth(1).is_visible()
    big = page.evaluate("parseFloat(getComputedStyle(document.body).fontSize)")
    assert big >= 22, "projector type is large"
    assert page.locator("header nav.pager a[rel=next]").get_attribute("href") == \
        "/lessons/09-lerp.html?mode=projector"


def test_a_bookmarked_url_restores_the_widgets(page, live_server):
    open_lesson(page, live_server, "08-slerp", "?ax1=y&deg1=100&deg0=-40&alpha=0.8#step-2")
    assert page.input_value("#k1-axis") == "y"
    assert page.input_value("#k1-deg") == "100" and page.input_value("#alpha") == "0.8"
    assert current_step(page) == 2
    q0 = quat.from_axis_angle([1, 0, 0], -40)
    q1 = quat.from_axis_angle([0, 1, 0], 100)
    assert same(value(page, "#slerp-power"), quat.slerp(q0, q1, 0.8))
    # Moving a widget writes its state back into the URL.
    set_range(page, "alpha", 0.35)
    wait_query(page, "alpha", "0.35")
    assert same(value(page, "#slerp-power"), quat.slerp(q0, q1, 0.35))


def test_lesson_files_hold_only_their_steps_and_are_served_in_the_shared_frame(live_server):
    frame = (STATIC / "lessons" / "frame.tmpl").read_text()
    for slug in LESSONS:
        source = (STATIC / "lessons" / f"{slug}.html").read_text()
        assert source.startswith(f'<!--#lesson slug="{slug}" title="'), slug
        assert "<head>" not in source and "<main>" not in source, slug
        served = httpx.get(f"{live_server.url}/lessons/{slug}.html").text
        title = re.search(r'title="([^"]+)"', source).group(1)
        assert served.startswith("<!doctype html>") and f"<title>{title} — QuatLab lessons</title>" in served
        assert f'<script type="module" src="/lessons/js/{slug}.js"></script>' in served
        assert f'<body data-lesson="{slug}">' in served and f"<h1>{title}</h1>" in served
        assert served.count("<main>") == 1 and served.rstrip().endswith("</html>")
        assert "@slug" not in served and "@title" not in served and "<!--@steps-->" not in served
    assert frame.count("<!--@steps-->") == 1


# --- every exercise is solvable from its lesson; the tutor ----------------------

def test_an_instructors_solutions_from_the_lessons_formulas_pass_for_many_seeds(page, live_server):
    """tests/instructor.py solves each exercise with the formulas its lesson gives (plain numpy).
    In the page for the question shown, then through the grader with the page's own settings
    (compare, tolerance) for 40 seeds each; the arcball's include portrait and landscape windows."""
    from tests.instructor import as_fields, frame_inverse_matrix, solve

    windows = set()
    for slug in LESSONS:
        open_lesson(page, live_server, slug)
        exercises = page.locator(".exercise[data-suite]")
        for k in range(exercises.count()):
            ex = exercises.nth(k)
            suite, shape = ex.get_attribute("data-suite"), ex.get_attribute("data-shape")
            _, compare, atol, _ = [c.text_content() for c in ex.locator(".meta code").all()]
            case = json.loads(ex.get_attribute("data-case"))
            as_matrix = ex.get_attribute("data-as") == "matrix"
            answer = (frame_inverse_matrix(json.loads(ex.get_attribute("data-shown"))["a"]) if as_matrix
                      else solve(suite, case["input"]))
            fill_answer(ex, *as_fields(shape, answer))
            assert feedback(page, ex).startswith("Right"), (slug, suite, feedback(page, ex))
            cases = httpx.get(f"{live_server.url}/api/v1/grade/{suite}/cases", params={"seed": 77, "n": 40}).json()["cases"]
            if as_matrix:  # the lesson's matrix rule against the grader's reference, as the page checks it
                mat = lambda a: httpx.post(f"{live_server.url}/api/v1/rbt/to_matrix", json={"a": a}).json()["result"]  # noqa: E731
                refs = {c["id"]: c["expected"] for c in httpx.post(f"{live_server.url}/api/v1/grade/{suite}", json={
                    "seed": 77, "n": 40, "answers": []}).json()["cases"]}
                for c in cases:
                    assert same(frame_inverse_matrix(mat(c["input"]["a"])), mat(refs[c["id"]]), float(atol)), (slug, c["id"])
                continue
            if suite == "arcball":
                windows |= {c["input"]["viewport"]["width"] < c["input"]["viewport"]["height"] for c in cases}
            answers = [{"id": c["id"], "output": solve(suite, c["input"])} for c in cases]
            graded = httpx.post(f"{live_server.url}/api/v1/grade/{suite}", json={
                "seed": 77, "n": 40, "compare": compare, "atol": float(atol), "rtol": 0, "answers": answers}).json()
            failed = [(c["id"], c["message"]) for c in graded["cases"] if not c["passed"]]
            assert failed == [], (slug, suite, failed)
    assert windows == {True, False}, "the arcball's cases include portrait and landscape windows"


def test_the_tutor_hints_links_the_formula_and_solves_after_three_wrong_tries(page, live_server):
    open_lesson(page, live_server, "06-operations")
    ex = page.locator('.exercise[data-suite="apply"]')
    case = json.loads(ex.get_attribute("data-case"))
    q, v = case["input"]["q"], case["input"]["v"]
    by_inverse = list(quat.apply(quat.conjugate(q), v))
    solution = ex.locator('[data-testid="solution"]')
    assert not solution.is_visible()

    fill_answer(ex, as_text(by_inverse))  # the classic mistake: q⁻¹ [0, c] q
    assert "rotation by q⁻¹" in feedback(page, ex), "the grader's hint for that mistake"
    link = ex.locator(".tutor-link a")
    assert link.is_visible() and link.get_attribute("href") == "#step-4"
    link.click()
    wait_js(page, "() => document.body.dataset.step === '4'")
    assert page.locator("section.step.current").get_attribute("id") == "sandwich"
    assert not solution.is_visible()

    fill_answer(ex, "1, 2, 3, 4")
    feedback(page, ex)
    fill_answer(ex, "0, 0, 0, 0")
    feedback(page, ex)
    wait_js(page, "() => document.querySelector('.exercise[data-suite=apply]').dataset.solution === '1'")
    assert solution.is_visible() and "after three tries" in solution.text_content()
    rows = [json.loads(r.get_attribute("data-value")) for r in solution.locator(".value").all()]
    assert same(rows[0], quat.inverse(q)), "the intermediate r⁻¹ ..."
    assert same(rows[2][1:], quat.apply(q, v)[:3]), "... then q [0, c] q⁻¹"
    assert same(rows[-1], quat.apply(q, v)), "and the answer"
    # Typing the solution in is right, but a question whose solution was shown does not count as solved.
    fill_answer(ex, as_text(rows[-1]))
    assert feedback(page, ex).startswith("Right")
    progress = json.loads(page.evaluate("localStorage.getItem('quatlab.lessons.progress')"))
    assert progress["06-operations"]["apply"] == {"solved": [], "tried": 4}
    # A new question starts afresh: no solution, no link.
    ex.locator("button.new-question").click()
    wait_js(page, "() => document.querySelector('.exercise[data-suite=apply]').dataset.ready === '1'")
    assert not solution.is_visible() and not ex.locator(".tutor-link").is_visible()


@pytest.mark.parametrize("slug", LESSONS)
def test_show_me_gives_the_worked_solution_that_the_grader_expects(page, live_server, slug):
    open_lesson(page, live_server, slug)
    exercises = page.locator(".exercise[data-suite]")
    for k in range(exercises.count()):
        ex = exercises.nth(k)
        suite = ex.get_attribute("data-suite")
        ex.locator("button.show-me").click()
        wait_js(page, "(s) => document.querySelector(`.exercise[data-suite='${s}']`).dataset.solution === '1'", suite)
        rows = ex.locator('[data-testid="solution"] .value')
        assert rows.count() >= 2, f"{suite}: the solution shows intermediate values"
        case = json.loads(ex.get_attribute("data-case"))
        expected = httpx.post(f"{live_server.url}/api/v1/grade/{suite}", json={
            "seed": int(ex.get_attribute("data-seed")), "n": 1,
            "answers": [{"id": case["id"], "output": None}]}).json()["cases"][0]["expected"]
        last = json.loads(rows.last.get_attribute("data-value"))
        if ex.get_attribute("data-as") == "matrix":  # lesson 1: E⁻¹ as a matrix
            expected = rbt.to_matrix(as_rbt(expected))
        if isinstance(expected, dict):
            assert same(last["t"], expected["t"]) and same(last["r"], expected["r"]), suite
        else:
            assert same(last, expected), suite


@pytest.mark.parametrize("slug", LESSONS)
def test_phones_read_every_lesson_without_a_sideways_scroll(browser, live_server, slug):
    """At a phone's 390 px, with the tutor's solution open: nothing is wider than the screen
    (a wide formula or table scrolls inside its own box), and the pictures fit."""
    context = browser.new_context(viewport={"width": 390, "height": 844}, is_mobile=True, has_touch=True)
    page = context.new_page()
    try:
        open_lesson(page, live_server, slug)
        for ex in page.locator(".exercise[data-suite]").all():
            ex.locator("button.show-me").click()
        wait_js(page, "() => [...document.querySelectorAll('.exercise[data-suite]')].every(e => e.dataset.solution === '1')")
        settle(page)
        assert page.evaluate("document.documentElement.scrollWidth") <= 390, "the page scrolls sideways"
        wide = page.evaluate("""[...document.querySelectorAll('canvas, svg.plot')]
            .filter((e) => e.getBoundingClientRect().right > 391).map((e) => e.id)""")
        assert wide == [], f"pictures wider than the phone: {wide}"
    finally:
        context.close()


def test_one_url_state_codec_reads_the_live_views_link_and_the_lessons_alike(page, live_server):
    """The live view's #s=<text> and a lesson's ?scene=<text> are one codec (/js/view/urlstate.js):
    the same text opens the same scene in both."""
    import base64

    embed = (STATIC / "lessons" / "js" / "view-embed.js").read_text()
    assert 'from "/js/view/urlstate.js"' in embed and "btoa" not in embed and "atob" not in embed
    state = httpx.get(f"{live_server.url}/api/v1/scene/default").json()["state"]
    state["cube1"] = {"t": [-1.0, 0.5, 0.25], "r": list(quat.make_rotation("y", 40))}
    text = base64.urlsafe_b64encode(json.dumps(state).encode()).decode().rstrip("=")
    moved = rbt.to_matrix(rbt.multiply(rbt.inverse(as_rbt(state["sky"])), as_rbt(state["cube1"])))

    open_lesson(page, live_server, "01-hello-world-3d", f"?scene={text}")
    # The modelview may first show the default scene, until the view's first reply (the linked scene).
    deadline = time.monotonic() + 15
    while not (page.locator("#mvm").get_attribute("data-value") and same(value(page, "#mvm"), moved, 1e-12)):
        assert time.monotonic() < deadline, f"the lesson shows {page.locator('#mvm').get_attribute('data-value')}"
        time.sleep(0.05)
    page.goto(f"{live_server.url}/#s={text}")
    wait_js(page, "() => !!document.querySelector('[data-testid=frame-object]') && "
                  "document.querySelector('[data-testid=frame-object]').textContent.includes('0.250')")


def test_grader_messages_in_the_lessons_words(page, live_server):
    """Lesson 5's wrong sign is told without cn (not taught yet); the tolerance is said in words."""
    open_lesson(page, live_server, "05-representation")
    ex = page.locator('.exercise[data-suite="make_rotation"]')
    case = json.loads(ex.get_attribute("data-case"))
    q = quat.make_rotation(case["input"]["axis"], case["input"]["angle_deg"])
    fill_answer(ex, as_text([-c for c in q]))
    text = feedback(page, ex)
    assert text.startswith("Not yet: right rotation, wrong sign") and "θ/2" in text and "cn" not in text, text
    fill_answer(ex, as_text([c + 0.3 for c in q]))
    text = feedback(page, ex)
    assert "each number may be off by up to 0.001" in text and "|expected|" not in text, text
    assert "each number may be off by up to" in ex.locator(".meta").text_content()

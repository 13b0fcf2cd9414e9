"""The lessons' thinking widgets (issue 27, markup in LESSON-WIDGETS.md) and projector mode.

Every lesson states a goal, asks at least one prediction before an experiment, has at least
one concept check whose every choice has its own feedback, and ends with a summary. In
Chromium: a prediction reveals its answer only once a choice is made and keeps it; a concept
check answered wrong and then right says so (with that choice's own feedback) and counts in
the lesson's progress like an exercise, up to the index's "done"; the glossary every lesson
links to has every term the lessons link; axe-core finds nothing with the widgets answered.
And every step of every lesson fits a 1920×1080 projector (``?mode=projector``), with its
predictions revealed and its concept checks answered. Each test is parametrized by lesson,
so ``-k 08`` runs lesson 8's.
"""

from __future__ import annotations

import json
from html.parser import HTMLParser

import httpx
import pytest

from tests.test_accessibility import AXE, violations
from tests.conftest import eventually
from tests.test_lessons import LESSONS, STATIC, open_lesson, settle, wait_js

PROJECTOR = (1920, 1080)
LAPTOP_TEXT = 17  # px: lessons.css's body text at a desk; a projector step is never smaller
GLOSSARY_TERMS = [
    "antipode", "conjugate", "conjugate-by", "stereographic", "de-casteljau", "bezier", "great-circle", "s3",
    "rbt", "frame", "left-invariant", "homogeneous", "unit", "pure", "half-angle", "slerp", "lerp", "cn",
    "catmull-rom", "phong", "brdf",
]


class Outline(HTMLParser):
    """The parts of a lesson file the widgets' markup is made of, in order."""

    def __init__(self):
        super().__init__()
        self.steps: list[dict] = []  # {id, testid, items: [(testid, attrs)]}
        self.ids: list[str] = []
        self.links: list[str] = []
        self.open: list[dict] = []  # the predict/concept elements being read
        self.depth = 0

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "div":
            self.depth += 1
        if "id" in a:
            self.ids.append(a["id"])
        if tag == "a" and "href" in a:
            self.links.append(a["href"])
        if tag == "section" and "step" in (a.get("class") or "").split():
            self.steps.append({"id": a.get("id"), "testid": a.get("data-testid"), "items": []})
        if not self.steps:
            return
        testid = a.get("data-testid")
        if testid in ("goal", "predict", "concept", "notation"):
            item = {"testid": testid, "id": a.get("data-id"), "buttons": 0, "correct": 0, "feedback": 0,
                    "reveal_hidden": None, "live": False, "choices": [], "depth": self.depth}
            self.steps[-1]["items"].append(item)
            if testid in ("predict", "concept") and tag == "div":
                self.open.append(item)
                return
        if self.open:
            item = self.open[-1]
            classes = (a.get("class") or "").split()
            if tag == "button":
                item["buttons"] += 1
                item["correct"] += "data-correct" in a
                item["choices"].append(a.get("data-choice"))
            if tag == "template" and "data-feedback" in a:
                item["feedback"] += 1
            if "reveal" in classes:
                item["reveal_hidden"] = "hidden" in a
            if "feedback" in classes:
                item["live"] = a.get("aria-live") == "polite" and a.get("role") == "status"

    def handle_endtag(self, tag):
        if tag == "div":
            if self.open and self.open[-1]["depth"] == self.depth:
                self.open.pop()
            self.depth -= 1


def outline(slug: str) -> Outline:
    o = Outline()
    o.feed((STATIC / "lessons" / f"{slug}.html").read_text())
    return o


def items(o: Outline, testid: str) -> list[dict]:
    return [it for s in o.steps for it in s["items"] if it["testid"] == testid]


@pytest.mark.parametrize("slug", LESSONS)
def test_lesson_has_a_goal_predictions_concept_checks_and_a_summary(slug):
    o = outline(slug)
    first = o.steps[0]["items"]
    assert first and first[0]["testid"] == "goal", "the first step opens with the goal"
    assert len(items(o, "goal")) == 1
    predicts, concepts = items(o, "predict"), items(o, "concept")
    assert predicts, "at least one prediction"
    assert concepts, "at least one concept check"
    for p in predicts:
        assert p["id"] and p["buttons"] >= 2, p
        assert len(set(p["choices"])) == p["buttons"] and None not in p["choices"], f"each choice has its data-choice: {p}"
        assert p["reveal_hidden"] is True, f"the answer is hidden until a choice is made: {p}"
    for c in concepts:
        assert c["id"] and c["buttons"] >= 2 and c["correct"] >= 1, c
        assert c["correct"] < c["buttons"], f"a check with no wrong choice checks nothing: {c}"
        assert c["feedback"] == c["buttons"], f"each choice has its own feedback: {c}"
        assert c["live"], f"the feedback is a polite live region: {c}"
    ids = [it["id"] for it in predicts + concepts]
    assert len(ids) == len(set(ids)), "data-id is unique in the lesson"
    last = o.steps[-1]
    assert last["id"] == "summary" and last["testid"] == "summary", "the last step is the summary"
    source = (STATIC / "lessons" / f"{slug}.html").read_text()
    summary = source[source.index('id="summary"'):]
    assert '<p class="keep">' in summary, "the summary has the formula to keep"
    assert '<p class="next">' in summary, "the summary says what comes next"
    i = LESSONS.index(slug)
    if i + 1 < len(LESSONS):
        assert f"/lessons/{LESSONS[i + 1]}.html" in summary, "Next: links the next lesson"


@pytest.mark.parametrize("slug", LESSONS)
def test_glossary_links_land_on_a_term(slug):
    terms = set(outline("glossary").ids)
    for href in outline(slug).links:
        if href.startswith("/lessons/glossary.html"):
            anchor = href.partition("#")[2]
            assert anchor in terms, f"{href}: no such term in the glossary"


def test_glossary_has_every_term_and_is_framed_but_not_a_lesson(page, live_server):
    ids = outline("glossary").ids
    for term in GLOSSARY_TERMS:
        assert f"g-{term}" in ids, term
    served = httpx.get(f"{live_server.url}/lessons/glossary.html").text
    assert "<title>Glossary — QuatLab lessons</title>" in served and '<body data-lesson="glossary">' in served
    page.context.add_init_script(path=str(AXE))
    page.goto(f"{live_server.url}/lessons/glossary.html#g-antipode")
    wait_js(page, "() => document.querySelectorAll('.glossary .katex').length > 10 && typeof axe === 'object'")
    assert violations(page) == [], "the glossary passes axe-core"
    assert page.locator(".katex-error").count() == 0
    assert page.locator("#lesson-number").text_content() == "QuatLab lessons"
    assert page.locator("nav.pager a").first.get_attribute("href") == "/lessons/"
    assert page.locator("#g-antipode").is_visible()
    # Every lesson's frame links the glossary; the index does not list it as a lesson.
    page.goto(f"{live_server.url}/lessons/05-representation.html?mode=projector")
    assert page.locator("header a.glossary-link").get_attribute("href") == "/lessons/glossary.html?mode=projector"
    page.goto(f"{live_server.url}/lessons/")
    wait_js(page, "() => document.querySelectorAll('#lesson-list li').length > 0")
    assert page.locator("#lesson-list li").count() == len(LESSONS)


def open_checks(page, server, slug: str, query: str = "") -> None:
    open_lesson(page, server, slug, query)
    wait_js(page, "() => [...document.querySelectorAll('.concept button, .predict button')]"
                  ".every(b => b.hasAttribute('aria-pressed'))")


@pytest.mark.parametrize("slug", LESSONS)
def test_predictions_reveal_after_a_choice_and_are_kept(page, live_server, slug):
    open_checks(page, live_server, slug)
    for k, p in enumerate(page.locator(".predict").all()):
        reveal = p.locator(".reveal")
        assert not reveal.is_visible(), f"prediction {k}: the answer shows before a choice"
        buttons = p.locator(".choices button")
        assert all(b.get_attribute("aria-pressed") == "false" for b in buttons.all())
        buttons.last.click()
        assert reveal.is_visible()
        assert p.get_attribute("data-predicted") == buttons.last.get_attribute("data-choice")
        assert [b.get_attribute("aria-pressed") for b in buttons.all()][-1] == "true"
        assert [b.get_attribute("aria-pressed") for b in buttons.all()].count("true") == 1
    kept = json.loads(page.evaluate("localStorage.getItem('quatlab.lessons.predict')"))
    page.reload()
    settle(page)
    for p in page.locator(".predict").all():
        assert kept[p.get_attribute("data-id")] == p.get_attribute("data-predicted"), "a reload keeps the guess"
        assert p.locator(".reveal").is_visible()


def feedback_matches_template(page, concept, n: int) -> bool:
    """The feedback shown is the n-th template's text (formulas aside, since KaTeX typesets them)."""
    return concept.evaluate(
        """(el, n) => {
             const plain = (node) => { const c = node.cloneNode(true);
               c.querySelectorAll('.tex').forEach((t) => t.remove()); return c.textContent.replace(/\\s+/g, ' ').trim(); };
             const t = el.querySelectorAll('template[data-feedback]')[n].content;
             const box = document.createElement('div'); box.append(t.cloneNode(true));
             return plain(box) === plain(el.querySelector('.feedback'))
               && el.querySelector('.feedback').querySelectorAll('.katex-error').length === 0; }""", n)


@pytest.mark.parametrize("slug", LESSONS)
def test_concept_checks_give_each_choices_feedback_and_count_in_progress(page, live_server, slug):
    open_checks(page, live_server, slug)
    concepts = page.locator(".concept").all()
    progress = lambda: json.loads(page.evaluate("localStorage.getItem('quatlab.lessons.progress') || '{}'"))
    registered = [k for k in progress().get(slug, {}) if k.startswith("concept:")]
    assert sorted(registered) == sorted(f"concept:{c.get_attribute('data-id')}" for c in concepts), \
        "each concept check is known to the progress as soon as the lesson is open"
    for c in concepts:
        key = f"concept:{c.get_attribute('data-id')}"
        buttons = c.locator(".choices button").all()
        right = [n for n, b in enumerate(buttons) if b.get_attribute("data-correct") is not None]
        wrong = [n for n, b in enumerate(buttons) if b.get_attribute("data-correct") is None]
        buttons[wrong[0]].click()
        assert c.get_attribute("data-answered") == "wrong"
        assert feedback_matches_template(page, c, wrong[0]), "the wrong choice's own feedback"
        assert buttons[wrong[0]].get_attribute("aria-pressed") == "true"
        assert progress()[slug][key] == {"solved": [], "tried": 1}, "a wrong choice is a try, not solved"
        buttons[right[0]].click()
        assert c.get_attribute("data-answered") == "right"
        assert feedback_matches_template(page, c, right[0]), "the right choice's own feedback"
        assert [b.get_attribute("aria-pressed") for b in buttons].count("true") == 1
        assert progress()[slug][key] == {"solved": [right[0]], "tried": 2}
    # The index counts them: with every exercise solved, the lesson is done only now.
    exercises = page.evaluate(f"""import('/lessons/js/catalog.js').then((m) =>
        m.LESSONS.find((l) => l.slug === {json.dumps(slug)}).exercises)""")
    page.evaluate("""([slug, suites]) => {
        const p = JSON.parse(localStorage.getItem('quatlab.lessons.progress'));
        for (const s of suites) p[slug][s] = {solved: [1], tried: 1};
        localStorage.setItem('quatlab.lessons.progress', JSON.stringify(p)); }""", [slug, exercises])
    page.goto(f"{live_server.url}/lessons/")
    item = page.locator("#lesson-list li").nth(LESSONS.index(slug))
    wait_js(page, "(i) => document.querySelectorAll('#lesson-list li')[i] !== undefined", LESSONS.index(slug))
    assert item.get_attribute("data-status") == "done"
    page.evaluate("""(slug) => { const p = JSON.parse(localStorage.getItem('quatlab.lessons.progress'));
        const key = Object.keys(p[slug]).find((k) => k.startsWith('concept:'));
        p[slug][key] = {solved: [], tried: 1}; localStorage.setItem('quatlab.lessons.progress', JSON.stringify(p)); }""", slug)
    page.reload()
    wait_js(page, "(i) => document.querySelectorAll('#lesson-list li')[i] !== undefined", LESSONS.index(slug))
    assert item.get_attribute("data-status") == "tried", "an unsolved concept check keeps the lesson from done"


def fitted(page) -> bool:
    return page.evaluate("""() => { const s = document.querySelector('section.step.current');
        return s.getBoundingClientRect().height <= innerHeight; }""")


def answer_all(page) -> None:
    """Every prediction guessed and every concept check answered right: their longest state."""
    page.evaluate("""() => {
        for (const p of document.querySelectorAll('.predict')) p.querySelector('.choices button').click();
        for (const c of document.querySelectorAll('.concept')) c.querySelector('.choices button[data-correct]').click(); }""")


@pytest.mark.parametrize("slug", LESSONS)
def test_the_widgets_answered_have_no_accessibility_violations(browser, live_server, slug):
    context = browser.new_context(viewport={"width": 1100, "height": 760})
    page = context.new_page()
    page.context.add_init_script(path=str(AXE))
    try:
        open_checks(page, live_server, slug)
        wait_js(page, "() => typeof axe === 'object'")
        assert violations(page) == [], "the widgets unanswered"
        answer_all(page)
        page.evaluate("() => { const c = document.querySelector('.concept'); "
                      "c.querySelector('.choices button:not([data-correct])').click(); }")
        page.locator(".concept .choices button").first.focus()  # the focus ring is part of the audit
        assert violations(page) == [], "predictions revealed, concept checks answered (one wrong)"
    finally:
        context.close()


@pytest.mark.parametrize("slug", LESSONS)
def test_every_step_fits_a_1920x1080_projector(browser, live_server, slug):
    """A clicker cannot scroll: in projector mode each step, with its predictions revealed, its
    concept checks answered and its pictures drawn, is at most 1080 px tall and 1920 px wide. The
    page may scale a step down to fit, but never below a laptop's text size."""
    w, h = PROJECTOR
    context = browser.new_context(viewport={"width": w, "height": h})
    page = context.new_page()
    try:
        open_checks(page, live_server, slug, "?mode=projector")
        answer_all(page)
        n = page.locator("main section.step").count()
        too_big, too_small = [], []
        for k in range(n):
            if k:
                page.keyboard.press("PageDown")
            wait_js(page, "(n) => document.body.dataset.step === String(n)", k + 1)
            settle(page)
            wait_js(page, """() => [...document.querySelectorAll('section.step.current img.panels')]
                .every((i) => i.complete && i.naturalWidth > 0)""")
            # The page scales a tall step down (CSS zoom) once its pictures arrived: wait for that.
            eventually(lambda: fitted(page), "the step scaled to fit", 10)
            box = page.evaluate("""() => { const s = document.querySelector('section.step.current');
                const r = s.getBoundingClientRect();
                const text = parseFloat(getComputedStyle(s.querySelector('p') || s).fontSize);
                return {h: r.height, w: s.scrollWidth > s.clientWidth + 1 ? Infinity : r.width,
                        page: document.documentElement.scrollWidth,
                        id: s.id, zoom: Number(s.style.zoom || 1), text}; }""")
            if box["h"] > h or box["w"] > w or box["page"] > w:
                too_big.append(f"step {k + 1} ({box['id']}): {box['w']:.0f}×{box['h']:.0f} px, page {box['page']} px wide")
            if box["zoom"] * box["text"] < LAPTOP_TEXT:
                too_small.append(f"step {k + 1} ({box['id']}): text at {box['zoom'] * box['text']:.1f} px "
                                 f"(scaled by {box['zoom']:.2f} to fit)")
        assert too_big == [], f"steps larger than {w}×{h}: " + "; ".join(too_big)
        assert too_small == [], f"steps whose text is smaller than a laptop's {LAPTOP_TEXT} px: " + "; ".join(too_small)
    finally:
        context.close()

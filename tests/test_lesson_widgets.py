"""Each lesson's widgets, moved as a reader moves them, against quat_core.

A widget keeps the exact numbers it shows in ``data-value``; each test moves a
slider, drags, or clicks, then asserts those numbers equal quat_core's answer
for the same input (quat_core is the oracle here: the pages get every number
from the server, and the server must be quat_core's answer, so a page that
re-did the math wrongly, or showed stale numbers, fails).
"""

from __future__ import annotations

import base64
import json
import math

import numpy as np
import pytest

from quat_core import interpolation, motion, quat, rbt
from quat_core.arcball import arcball, arcball_quat

from .conftest import eventually
from .test_lessons import (as_rbt, open_lesson, query_of, same, set_range, set_select, settle, value,
                           wait_js, wait_query)


@pytest.fixture(autouse=True)
def formulas_still_parse(page):
    """After every interaction, every formula a widget typeset still parsed (KaTeX marks failures)."""
    yield
    if not page.is_closed():
        assert page.locator(".katex-error").count() == 0


def neg(q):
    return [-c for c in q]


def rot_deg(q, p) -> float:
    """The angle of the rotation between unit quaternions q and p, by quat_core."""
    _, angle = quat.to_axis_angle(quat.normalize(quat.multiply(p, quat.inverse(q))))
    return min(angle, 360 - angle)


# --- 1 and 2: the live view and the motion callback ---------------------------

def scene_of(page) -> dict:
    raw = query_of(page)["scene"]
    return json.loads(base64.urlsafe_b64decode(raw + "=" * (-len(raw) % 4)))


def test_hello_world_modelview_follows_the_view(page, live_server):
    open_lesson(page, live_server, "01-hello-world-3d")
    wait_js(page, "() => document.getElementById('mvm').dataset.value !== undefined")
    wait_js(page, "() => new URLSearchParams(location.search).has('scene')", timeout=5)
    state = scene_of(page)

    def expected(name, s=state):
        return rbt.to_matrix(rbt.multiply(rbt.inverse(as_rbt(s[s["eye"]])), as_rbt(s[name])))

    assert same(value(page, "#mvm"), expected("cube1"))
    assert same(value(page, "#nmvm"), np.asarray(quat.to_matrix(as_rbt(state["cube1"]).r))[:3, :3])
    set_select(page, "which", "cube2")
    assert same(value(page, "#mvm"), expected("cube2"))

    # Drag cube 1 in the view: the modelview of cube 1 changes, and still is E^-1 O.
    set_select(page, "which", "cube1")
    before = value(page, "#mvm")
    canvas = page.locator("#view canvas")
    canvas.scroll_into_view_if_needed()
    box = canvas.bounding_box()
    x, y = box["x"] + box["width"] * 0.3, box["y"] + box["height"] * 0.5
    page.mouse.move(x, y)
    page.mouse.down()
    for k in range(1, 6):
        page.mouse.move(x + 8 * k, y + 3 * k)
    page.mouse.up()
    wait_js(page, "(b) => document.getElementById('mvm').dataset.value !== b", json.dumps(before))
    settle(page)
    # The URL is written 150 ms after the last state: the scene it holds catches up.
    eventually(lambda: same(value(page, "#mvm"), expected("cube1", scene_of(page))), "the URL's scene")
    assert not same(value(page, "#mvm"), before)


def test_hello_world_lighting_terms(page, live_server):
    open_lesson(page, live_server, "01-hello-world-3d", "?light=40&viewer=-35&shine=10")
    t = value(page, "#light-values")
    assert math.isclose(t["diffuse"], math.cos(math.radians(40)), abs_tol=1e-12)
    # The mirror of a light at +40 degrees is at -40: the viewer at -35 is 5 degrees off it.
    assert math.isclose(t["specular"], math.cos(math.radians(5)) ** 10, abs_tol=1e-12)
    set_range(page, "light", -90)
    assert value(page, "#light-values") == {"diffuse": 0, "specular": 0} or \
        abs(value(page, "#light-values")["diffuse"]) < 1e-12


def test_moving_things_the_slides_modes_beside_the_live_views(page, live_server):
    """The slides' code (object, eye about the object, eye about the world, ego with inv(M)) computed
    with rbt.*, beside /motion's live view: they agree for a rotation; for a translation the ego rows
    differ (the slides invert M, the live view only its rotation)."""
    open_lesson(page, live_server, "02-moving-things", "?dx=25&dy=-15")
    eye, cube = rbt.RigTForm((0.0, 0.25, 4.0), (1.0, 0, 0, 0)), rbt.RigTForm((-1.0, 0, 0), (1.0, 0, 0, 0))
    cell = lambda mode, col: page.locator(f'#modes-table tr[data-mode="{mode}"] td.{col}-col')  # noqa: E731
    for button, m in (("left", rbt.RigTForm((0, 0, 0), quat.multiply(quat.make_x_rotation(15), quat.make_y_rotation(25)))),
                      ("right", rbt.RigTForm((0.25, -0.15, 0), (1.0, 0, 0, 0)))):
        set_select(page, "button", button)
        a_obj, a_world = rbt.mixed_frame(cube, eye), rbt.mixed_frame(rbt.RigTForm((0, 0, 0), (1.0, 0, 0, 0)), eye)
        slides = {"object": rbt.do_m_to_o_wrt_a(m, cube, a_obj),
                  "orbit-object": rbt.do_m_to_o_wrt_a(rbt.inverse(m), eye, a_obj),
                  "orbit-world": rbt.do_m_to_o_wrt_a(rbt.inverse(m), eye, a_world),
                  "ego": rbt.do_m_to_o_wrt_a(rbt.inverse(m), eye, eye)}
        for mode, ref in slides.items():
            got = as_rbt(json.loads(cell(mode, "slides").get_attribute("data-value")))
            assert same(got.t, ref.t) and same(got.r, ref.r), (button, mode)
        assert cell("orbit-object", "view").text_content() == "(no such mode)"
        for mode, name, target in (("object", "arcball_on_object", cube), ("orbit-world", "arcball_on_world", eye),
                                   ("ego", "ego", eye)):
            ref = motion.motion(640, 480, eye, target, name, button, (320, 240), (345, 255), arcball=False).result
            got = as_rbt(json.loads(cell(mode, "view").get_attribute("data-value")))
            assert same(got.t, ref.t) and same(got.r, ref.r), (button, mode)
        ego_slide = json.loads(cell("ego", "slides").get_attribute("data-value"))
        ego_view = json.loads(cell("ego", "view").get_attribute("data-value"))
        assert same(ego_slide["t"], ego_view["t"]) == (button == "left"), "ego differs only for a translation"


def test_moving_things_one_drag_is_a_m_a_inverse_o(page, live_server):
    open_lesson(page, live_server, "02-moving-things", "?dx=25&dy=-15")
    default = {"eye": rbt.RigTForm((0.0, 0.25, 4.0), (1.0, 0, 0, 0)), "cube1": rbt.RigTForm((-1.0, 0, 0), (1.0, 0, 0, 0))}
    for mode, target in (("arcball_on_object", default["cube1"]), ("arcball_on_world", default["eye"]),
                         ("ego", default["eye"])):
        set_select(page, "mode", mode)
        o, a, m = as_rbt(value(page, "#O")), as_rbt(value(page, "#A")), as_rbt(value(page, "#M"))
        assert same(o.t, target.t) and same(o.r, target.r)
        ref = motion.motion(640, 480, default["eye"], target, mode, "left", (320, 240), (345, 255), arcball=False)
        assert same(m.r, ref.m.r) and same(a.t, ref.a.t) and same(a.r, ref.a.r)
        if mode == "arcball_on_object":
            assert same(a.t, o.t) and same(a.r, default["eye"].r), "A = (O)_T (E)_R"
            assert same(m.r, quat.multiply(quat.make_x_rotation(15), quat.make_y_rotation(25)))
        else:
            # Eye motion: M is inverted.
            assert same(m.r, quat.inverse(quat.multiply(quat.make_x_rotation(15), quat.make_y_rotation(25))))
        moved = rbt.do_m_to_o_wrt_a(m, o, a)
        for sel in ("#result", "#check"):
            got = as_rbt(value(page, sel))
            assert same(got.t, moved.t) and same(got.r, moved.r)
        # Each frame is shown whole (M with negative components was once cut off at the right).
        for sel in ("O", "E", "A", "M"):
            assert page.evaluate(f"(e => e.scrollWidth <= e.clientWidth + 2)(document.getElementById('{sel}'))"), sel
    wait_query(page, "motion", "ego")

    # Object motion applied to the live view: its panel shows the moved frame, and the
    # M recovered from the frames before and after, A^-1 O' O^-1 A, is the M applied.
    set_select(page, "mode", "arcball_on_object")
    wait_js(page, "() => document.getElementById('live-O').dataset.value !== undefined")
    m = as_rbt(value(page, "#M"))
    moved = as_rbt(value(page, "#result"))
    page.click("#apply-drag")
    wait_js(page, "(t) => document.getElementById('live-O').dataset.value === t",
            json.dumps({"t": list(moved.t), "r": list(moved.r)}, separators=(",", ":")))
    wait_js(page, "() => document.getElementById('live-M').dataset.value !== undefined")
    settle(page)
    live_m = as_rbt(value(page, "#live-M"))
    assert same(live_m.t, m.t) and same(live_m.r, m.r)


# --- 3: units ------------------------------------------------------------------

def test_complex_plane_unit_table_quarter_turns_and_both_orders(page, live_server):
    open_lesson(page, live_server, "03-quaternion-units")
    units = {"1": (1, 0, 0, 0), "i": (0, 1, 0, 0), "j": (0, 0, 1, 0), "k": (0, 0, 0, 1)}
    for r, qr in units.items():
        for c, qc in units.items():
            cell = page.locator(f'#units-table button[data-row="{r}"][data-col="{c}"]')
            assert json.loads(cell.get_attribute("data-value")) == list(quat.multiply(qr, qc))
    assert page.locator('#units-table button[data-row="j"][data-col="i"]').text_content() == "−k"
    page.click('#units-table button[data-row="k"][data-col="j"]')
    assert value(page, "#cell-formula") == list(quat.multiply(units["k"], units["j"])) == [0, -1, 0, 0]
    wait_query(page, "cell", "k,j")

    # Complex numbers turn the plane: z p for z = cos φ + i sin φ, p = 2 + i.
    set_range(page, "phi", 90)
    shown = value(page, "#complex-values")
    assert same(shown["z"], (0, 1, 0, 0)) and same(shown["zp"], (-1, 2, 0, 0)), "i (2 + i) = -1 + 2i"
    # Each unit a quarter turn of 4D: u p, u² p = −p, u⁴ p = p, the length kept, u p ⟂ p.
    p = (1, 0.5, -1, 1.5)
    for u, qu in (("i", (0, 1, 0, 0)), ("j", (0, 0, 1, 0)), ("k", (0, 0, 0, 1))):
        set_select(page, "unit", u)
        shown = value(page, "#quarter-values")
        up = quat.multiply(qu, p)
        assert same(shown["up"], up) and same(shown["uup"], [-x for x in p]) and same(shown["u4p"], p), u
        assert same(shown["norm"], [quat.norm(p)] * 2) and abs(shown["dot"]) < 1e-12, u

    # The order of two rotations (lesson 6, after lesson 5 says unit quaternions are rotations).
    open_lesson(page, live_server, "06-operations")
    set_range(page, "a-angle", 60)
    set_select(page, "b-axis", "y")
    a, b = quat.make_rotation("z", 60), quat.make_rotation("y", 90)
    assert same(value(page, "#q-ab"), quat.multiply(a, b))
    assert same(value(page, "#q-ba"), quat.multiply(b, a))
    assert same(value(page, "#v-ab"), quat.apply(quat.multiply(a, b), (1, 0, 0, 0)))
    assert same(value(page, "#v-ba"), quat.apply(quat.multiply(b, a), (1, 0, 0, 0)))
    assert not same(value(page, "#v-ab"), value(page, "#v-ba"), 1e-3)


# --- 4: why not matrices or Euler ------------------------------------------------

def canvas_pixels(page) -> str:
    return page.evaluate("() => document.getElementById('panels').toDataURL()")


def test_why_not_panels_numbers_and_invariance(page, live_server):
    open_lesson(page, live_server, "04-why-not-matrices-or-euler")
    wait_js(page, "() => document.getElementById('panels').dataset.alpha === '0.5'")
    first = canvas_pixels(page)
    set_range(page, "alpha", 0.8)
    wait_js(page, "() => document.getElementById('panels').dataset.alpha === '0.8'")
    assert canvas_pixels(page) != first, "the server-rendered panels follow the slider"
    r0, r1 = quat.from_axis_angle((1, 0, 0), 0), quat.from_axis_angle((0, 1, 0), 160)
    for m in interpolation.METHODS:
        row = json.loads(page.locator(f'#methods-table tr[data-method="{m}"]').get_attribute("data-value"))
        ref = interpolation.interpolate(r0, r1, 0.8, m)
        assert same(row["matrix"], ref.matrix) and math.isclose(row["det"], ref.det, abs_tol=1e-12)
        assert math.isclose(row["orthogonality_error"], ref.orthogonality_error, abs_tol=1e-12)
        assert row["is_rotation"] == (m != "matrix_lerp")
    det_text = page.locator('#methods-table tr[data-method="matrix_lerp"] td.det').text_content()
    assert float(det_text) == round(interpolation.interpolate(r0, r1, 0.8, "matrix_lerp").det, 4)

    set_range(page, "left", 50)
    set_range(page, "right", -30)
    L, S = quat.make_rotation("y", 50), quat.make_rotation("x", -30)
    moved = {}
    for m in ("euler_xyz", "slerp", "lerp"):
        row = json.loads(page.locator(f'#invariance-table tr[data-method="{m}"]').get_attribute("data-value"))
        # Each change on its own, so the table says which invariance fails.
        assert same(row["left"], interpolation.interpolate(r0, r1, 0.8, m, left=L).quat)
        assert same(row["right"], interpolation.interpolate(r0, r1, 0.8, m, right=S).quat)
        moved[m] = (row["moved_left_deg"], row["moved_right_deg"])
    assert min(moved["euler_xyz"]) > 1, "Euler interpolation depends on the world frame and on the object frame"
    assert max(moved["slerp"] + moved["lerp"]) < 1e-5, "slerp and lerp are left and right invariant"


# --- 5, 6, 7: representation, operations, power ------------------------------

def test_representation_half_angle_and_antipodes(page, live_server):
    open_lesson(page, live_server, "05-representation")
    set_range(page, "kx", 0.5)
    set_range(page, "theta", 250)
    axis = (0.5, 0, 1)
    q = quat.from_axis_angle(axis, 250)
    assert same(value(page, "#q"), q)
    assert same(value(page, "#q360"), neg(q)), "theta + 360 negates"
    assert same(value(page, "#q720"), q), "theta + 720 does not"
    assert math.isclose(value(page, "#norm"), 1, abs_tol=1e-12)
    assert same(value(page, "#m"), quat.to_matrix(q)) and same(value(page, "#m360"), quat.to_matrix(q))
    page.click("#flip")
    settle(page)
    assert page.input_value("#theta") == "180"
    assert abs(value(page, "#q")[0]) < 1e-12, "a half turn has w = 0"
    page.click("#identity")
    settle(page)
    assert same(value(page, "#q"), (1, 0, 0, 0))


def test_operations_composition_inverse_and_the_sandwich(page, live_server):
    open_lesson(page, live_server, "06-operations")
    set_range(page, "q1-deg", 70)
    set_select(page, "q2-axis", "z")
    q1, q2 = quat.make_rotation("y", 70), quat.make_rotation("z", 45)
    c = (1, 2, 3, 0)
    assert same(value(page, "#q12"), quat.multiply(q1, q2))
    comp = value(page, "#compose")
    assert same(comp["c21"], quat.apply(q1, quat.apply(q2, c))) and same(comp["c12"], quat.apply(quat.multiply(q1, q2), c))
    assert same(value(page, "#inv"), quat.inverse(q1))
    set_range(page, "cx", -1.5)
    page.check("#point")
    settle(page)
    chat = (-1.5, 2, 3)
    s1 = quat.multiply(q1, (0, *chat))
    assert same(value(page, "#s1"), s1)
    assert same(value(page, "#s2"), quat.multiply(s1, quat.inverse(q1)))
    assert same(value(page, "#s2")[1:], quat.apply(q1, (*chat, 1))[:3])
    assert value(page, "#s3")[3] == 1, "the fourth coordinate is copied"
    assert same(value(page, "#s3"), quat.apply(q1, (*chat, 1)))
    wait_query(page, "point", "1")
    # The conjugate is not the inverse of a non-unit q.
    shown = value(page, "#inv-nonunit")
    assert same(shown["bar"], quat.conjugate((1, 1, 0, 1))) and same(shown["qbar"], (3, 0, 0, 0))
    assert same(shown["inv"], quat.inverse((1, 1, 0, 1)))
    # Why the half angle: q [0, c] leaves the pure quaternions and is turned by θ/2; the sandwich comes back.
    set_range(page, "half-theta", 100)
    shown = value(page, "#half-values")
    q = quat.make_rotation("z", 100)
    assert same(shown["left"], quat.multiply(q, (0, 1, 0, 1))) and abs(shown["left"][0]) > 0.5
    assert same(shown["both"], quat.multiply(quat.multiply(q, (0, 1, 0, 1)), quat.inverse(q)))
    assert abs(shown["both"][0]) < 1e-12 and same(shown["both"][1:], quat.apply(q, (1, 0, 1, 0))[:3])
    assert abs(shown["cos"] - np.cos(np.radians(50))) < 1e-12, "turned by θ/2 in 4D"


def test_power_atan2_and_cn(page, live_server):
    open_lesson(page, live_server, "07-power-and-cycles")
    set_range(page, "theta", 300)
    set_range(page, "alpha", 0.4)
    q = quat.from_axis_angle((1, 1, 0), 300)
    assert same(value(page, "#qa"), quat.pow(q, 0.4))
    _, half2 = quat.to_axis_angle(q)
    assert math.isclose(value(page, "#phi"), half2 / 2, abs_tol=1e-9)
    assert value(page, "#phi") > 90, "w < 0 puts the half angle past 90 degrees"

    set_range(page, "z0", 20)
    set_range(page, "z1", 290)
    set_range(page, "beta", 0.3)
    q0, q1 = quat.make_rotation("z", 20), quat.make_rotation("z", 290)
    t = quat.multiply(q1, quat.inverse(q0))
    tr = value(page, "#transition")
    assert same(tr["t"], t) and same(tr["cn"], quat.cn(t)) and t[0] < 0
    assert same(value(page, "#long"), quat.multiply(quat.pow(t, 0.3), q0))
    assert same(value(page, "#short"), quat.multiply(quat.pow(quat.cn(t), 0.3), q0))
    assert same(value(page, "#short"), quat.slerp(q0, q1, 0.3))
    # The long way turns 270 * 0.3 degrees, the short way 90 * 0.3 the other way.
    assert math.isclose(rot_deg(q0, value(page, "#long")), 81, abs_tol=1e-6)
    assert math.isclose(rot_deg(q0, value(page, "#short")), 27, abs_tol=1e-6)
    page.click("#play")
    wait_js(page, "() => document.getElementById('beta').value === '1'", timeout=10)
    settle(page)
    assert same(value(page, "#short"), quat.slerp(q0, q1, 1.0))


# --- 8, 9: slerp and lerp ------------------------------------------------------

def test_slerp_forms_agree_on_a_great_circle_at_constant_speed(page, live_server):
    open_lesson(page, live_server, "08-slerp", "?ax0=z&deg0=40&ax1=xy&deg1=-120")
    set_range(page, "alpha", 0.65)
    q0, q1 = quat.from_axis_angle((0, 0, 1), 40), quat.from_axis_angle((1, 1, 0), -120)
    assert same(value(page, "#slerp-power"), quat.slerp(q0, q1, 0.65))
    assert same(value(page, "#slerp-formula"), quat.slerp(q0, q1, 0.65, method="formula"))
    assert same(value(page, "#slerp-power"), value(page, "#slerp-formula"), 1e-12)
    transition = quat.cn(quat.multiply(q1, quat.inverse(q0)))
    _, angle = quat.to_axis_angle(transition)
    assert math.isclose(value(page, "#omega")["omega_deg"], angle / 2, abs_tol=1e-9)
    speeds = [s for _, s in value(page, "#speed-plot")]
    assert max(speeds) - min(speeds) < 1e-4, "slerp turns at a constant rate"
    assert math.isclose(speeds[0], angle, rel_tol=1e-6), "at the transition's angle per unit alpha"
    # The plot's samples: rot_deg (quat_core) of neighbours over the step equals the plotted speed.
    path = [quat.slerp(q0, q1, k / 40) for k in range(41)]
    assert math.isclose(rot_deg(path[10], path[11]) * 40, speeds[10], rel_tol=1e-6)
    # In the plane of q0 and q1 the samples alpha = 0, 0.1, ... lie on the unit circle at angles alpha * Omega.
    pts = value(page, "#circle-plot")
    assert len(pts) == 11
    for k, (x, y) in enumerate(pts):
        assert math.isclose(math.hypot(x, y), 1, abs_tol=1e-9)
        assert math.isclose(math.degrees(math.atan2(y, x)), k / 10 * angle / 2, abs_tol=1e-6)


def test_lerp_against_slerp_and_blending(page, live_server):
    open_lesson(page, live_server, "09-lerp", "?deg1=170")
    q0, q1 = quat.from_axis_angle((1, 0, 0), 30), quat.from_axis_angle((1, 1, 1), 170)
    set_range(page, "alpha", 0.3)
    assert same(value(page, "#lerp-q"), quat.lerp(q0, q1, 0.3))
    assert same(value(page, "#slerp-q"), quat.slerp(q0, q1, 0.3))
    assert math.isclose(value(page, "#gap"), rot_deg(quat.lerp(q0, q1, 0.3), quat.slerp(q0, q1, 0.3)), abs_tol=1e-6)
    speeds = value(page, "#speed-plot")
    lerp_speed = [s for _, s in speeds["lerp"]]
    assert max(lerp_speed) - min(lerp_speed) > 10, "lerp's speed varies"
    assert lerp_speed[len(lerp_speed) // 2] > lerp_speed[0], "fastest in the middle"
    circle = value(page, "#circle-plot")
    gaps = [math.dist(a, b) for a, b in zip(circle["lerp"], circle["lerp"][1:])]
    assert gaps[5] > gaps[0] * 1.2, "lerp's samples bunch up at the ends of the arc"
    assert all(math.isclose(math.hypot(*p), 1, abs_tol=1e-9) for p in circle["lerp"] + circle["slerp"])

    set_range(page, "w1", 0.2)
    set_range(page, "w3", 0.9)
    quats = [quat.make_rotation(a, 90) for a in "xyz"]
    assert same(value(page, "#blend-q"), quat.blend(quats, [0.2, 0.5, 0.9]))
    for w in ("w1", "w2", "w3"):
        set_range(page, w, 0)
    assert "out_of_range" in page.locator("#blend-status").text_content() or \
        "weight" in page.locator("#blend-status").text_content()


# --- 10: RBTs ---------------------------------------------------------------

def test_rbt_interpolation_is_left_but_not_right_invariant(page, live_server):
    open_lesson(page, live_server, "10-rigid-body-transforms")
    set_range(page, "turn", 150)
    set_range(page, "alpha", 0.7)
    a0 = rbt.RigTForm((-2.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0))
    a1 = rbt.RigTForm((2.0, 0.0, 1.0), quat.make_rotation("y", 150))
    got = as_rbt(value(page, "#a-alpha"))
    ref = rbt.interpolate(a0, a1, 0.7)
    assert same(got.t, ref.t) and same(got.r, ref.r)
    gaps = value(page, "#gaps")
    assert gaps["left"] < 1e-9, "left-invariant"
    assert gaps["right"] > 0.1, "not right-invariant"
    paths = value(page, "#top-view")
    R = rbt.RigTForm((1.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0))
    ref_right = rbt.multiply(rbt.interpolate(rbt.multiply(a0, R), rbt.multiply(a1, R), 0.5), rbt.inverse(R))
    assert same(paths["right"][10], ref_right.t)
    set_range(page, "rho", 0)
    assert value(page, "#gaps")["right"] < 1e-9, "with the same object frame nothing changes"


# --- 11: arcball --------------------------------------------------------------

EYE = rbt.RigTForm((0.0, 0.0, 4.0), (1.0, 0.0, 0.0, 0.0))


def test_arcball_drag_twice_the_arc_and_a_closed_loop(page, live_server):
    open_lesson(page, live_server, "11-arcball")
    ball = page.locator("#ball")
    ball.scroll_into_view_if_needed()
    box = ball.bounding_box()
    x0, y0 = box["x"] + 180, box["y"] + 210
    page.mouse.move(x0, y0)
    page.mouse.down()
    for k in range(1, 9):
        page.mouse.move(x0 + 7 * k, y0 - 4 * k)
    page.mouse.up()
    settle(page)
    vs = value(page, "#vs")
    assert same(vs["from"], (180, 210), 1.0) and same(vs["to"], (236, 178), 1.0)
    ref = arcball(400, 400, EYE, (0, 0, 0), vs["from"], vs["to"])
    assert same(vs["v0"], ref.v0) and same(vs["v1"], ref.v1)
    assert same(value(page, "#arc-q"), ref.quat)
    assert same(value(page, "#product"), arcball_quat(ref.v0, ref.v1))
    angles = value(page, "#angles")
    assert math.isclose(angles["angle_deg"], 2 * angles["arc_deg"], rel_tol=1e-6), "twice the arc"
    # The steps composed equal the one rotation from start to end (they telescope).
    assert rot_deg(value(page, "#ball"), ref.quat) < 1e-6
    # URL writes are gathered for 150 ms.
    eventually(lambda: same([float(c) for c in query_of(page)["q"].split(",")], value(page, "#ball"), 1e-5),
               "the URL's q")

    # Back to the start: the orientation returns (up to rounding).
    before = value(page, "#ball")
    page.click("#run-loop")
    settle(page)
    loop = value(page, "#loop-result")
    assert same(loop["before"], before) and loop["diff_deg"] < 1e-6
    assert loop["plain_diff_deg"] > 1, "the plain 1-degree-per-pixel rule drifts around the same loop"
    # Keyboard: arrow keys drag too.
    ball.focus()
    page.keyboard.press("ArrowRight")
    page.keyboard.press("ArrowRight")
    settle(page)
    assert rot_deg(before, value(page, "#ball")) > 1


def test_arcball_orientation_is_restored_from_the_url(page, live_server):
    q = quat.make_rotation("x", 40)
    open_lesson(page, live_server, "11-arcball", "?q=" + ",".join(repr(float(c)) for c in q))
    assert same(value(page, "#ball"), q, 1e-6)


# --- 12: the code ------------------------------------------------------------

def test_code_lesson_python_prints_what_the_rest_calls_return(page, live_server, capsys):
    open_lesson(page, live_server, "12-the-code", "?alpha=0.6")
    page.fill("#in-q2", "0.8, 0, 0.6, 0")
    page.locator("#in-q2").dispatch_event("change")
    settle(page)
    code = page.locator("#python-code").text_content()
    assert "alpha = 0.6" in code
    exec(compile(code, "lesson-12", "exec"), {})
    printed = [json.loads(line.replace("(", "[").replace(")", "]")) for line in capsys.readouterr().out.splitlines()]
    rows = page.locator("#code-table tbody tr")
    assert rows.count() == len(printed) == 7
    for k in range(rows.count()):
        shown = json.loads(rows.nth(k).locator("td.result").get_attribute("data-value"))
        assert same(shown, printed[k], 1e-12), rows.nth(k).get_attribute("data-op")
    # The curl lines are real requests: run the first one's body through the API.
    curl = page.locator("#curl-code").text_content()
    body = json.loads(curl.split("-d '", 1)[1].split("'", 1)[0])
    import httpx

    reply = httpx.post(f"{live_server.url}/api/v1/quat/multiply", json=body).json()["result"]
    assert same(reply, printed[0], 1e-12)
    batch = json.loads(curl.rsplit("-d '", 1)[1].rsplit("'", 1)[0])
    replies = httpx.post(f"{live_server.url}/api/v1/batch", json=batch).json()["results"]
    assert [r["result"] for r in replies] == [json.loads(rows.nth(k).locator("td.result").get_attribute("data-value"))
                                              for k in range(rows.count())]
    # A non-unit q1 makes pow and slerp refuse, with the API's own reason, and the rest still answer.
    page.fill("#in-q1", "1, 1, 0, 0")
    page.locator("#in-q1").dispatch_event("change")
    settle(page)
    pow_row = page.locator('#code-table tr[data-op="quat.pow"] td.result')
    assert "not_unit" in pow_row.text_content()
    assert page.locator('#code-table tr[data-op="quat.multiply"] td.result').get_attribute("data-value")


def test_code_lesson_copy_button_copies_the_script(page, live_server):
    page.context.grant_permissions(["clipboard-read", "clipboard-write"], origin=live_server.url)
    open_lesson(page, live_server, "12-the-code")
    page.click('button[data-copy="grade-code"]')
    wait_js(page, "() => document.getElementById('copy-status').textContent.length > 0", timeout=5)
    assert page.locator("#copy-status").text_content() == "Copied."
    assert page.evaluate("navigator.clipboard.readText()") == page.locator("#grade-code").text_content()


# --- lessons 5 to 10: a server-rendered picture of each formula ---------------------------

PICTURES = [  # (lesson, canvas, slider moved, its new value)
    ("05-representation", "rep-view", "theta", 250),
    ("06-operations", "product-view", "q1-deg", 120),
    ("06-operations", "sandwich-view", "cx", -2),
    ("07-power-and-cycles", "power-view", "alpha", 0.3),
    ("07-power-and-cycles", "cycles-view", "beta", 0.8),
    ("08-slerp", "slerp-view", "alpha", 0.9),
    ("09-lerp", "lerp-view", "alpha", 0.2),
    ("10-rigid-body-transforms", "rbt-view", "alpha", 0.9),
]


def drawn(page, canvas: str) -> tuple:
    """(times drawn, the panels sent, the pixels) of a lesson picture."""
    return page.evaluate("""(id) => { const c = document.getElementById(id);
        return [Number(c.dataset.drawn || 0), c.dataset.panels || "", c.toDataURL()]; }""", canvas)


@pytest.mark.parametrize("slug,canvas,slider_id,v", PICTURES)
def test_lesson_pictures_are_server_rendered_and_follow_their_sliders(page, live_server, slug, canvas, slider_id, v):
    open_lesson(page, live_server, slug, exercises=False)
    wait_js(page, "(id) => Number(document.getElementById(id).dataset.drawn || 0) > 0", canvas)
    n0, panels0, pixels0 = drawn(page, canvas)
    panels = json.loads(panels0)
    assert panels and all(p["cubes"] for p in panels)
    assert any(c.get("style", "solid") == "solid" for p in panels for c in p["cubes"]), "the cube itself"
    assert len(pixels0) > 5000, "an image, not a blank canvas"
    set_range(page, slider_id, v)
    wait_js(page, "([id, n]) => Number(document.getElementById(id).dataset.drawn) > n", [canvas, n0])
    settle(page)
    _, panels1, pixels1 = drawn(page, canvas)
    assert panels1 != panels0 and pixels1 != pixels0, "the picture changed with the slider"


def test_lesson_pictures_show_the_axis_angle_keyframes_and_both_ways(page, live_server):
    open_lesson(page, live_server, "05-representation", "?kx=1&ky=0&kz=0&theta=90", exercises=False)
    wait_js(page, "() => Number(document.getElementById('rep-view').dataset.drawn || 0) > 0")
    [p] = json.loads(drawn(page, "rep-view")[1])
    assert same(p["axis"], [1, 0, 0]) and p["angle_deg"] == 90
    assert same(p["cubes"][-1]["r"], quat.from_axis_angle([1, 0, 0], 90))
    open_lesson(page, live_server, "07-power-and-cycles", "?z0=0&z1=300&beta=0.5", exercises=False)
    wait_js(page, "() => Number(document.getElementById('cycles-view').dataset.drawn || 0) > 0")
    long_way, short_way = json.loads(drawn(page, "cycles-view")[1])
    assert "long" in long_way["label"] and "short" in short_way["label"]
    assert long_way["angle_deg"] == pytest.approx(150) and short_way["angle_deg"] == pytest.approx(-30)
    for p in (long_way, short_way):
        styles = [c.get("style", "solid") for c in p["cubes"]]
        assert styles.count("keyframe") == 2 and styles.count("ghost") == 7 and styles[-1] == "solid"


# --- 11 to 13: the staged arcball, your own pow and slerp, Catmull-Rom ---------------

def stage(page, name: str):
    return page.locator(f'#arcball-stages .stage[data-stage="{name}"]')


def answer_stage(page, name: str, numbers) -> str:
    s = stage(page, name)
    s.locator(".feedback").evaluate("el => { el.textContent = ''; }")
    s.locator("input").fill(", ".join(repr(float(x)) for x in numbers))
    s.locator("button.check").click()
    wait_js(page, "(n) => document.querySelector(`#arcball-stages .stage[data-stage='${n}'] .feedback`).textContent", name)
    return s.locator(".feedback").text_content()


def visible_stages(page) -> list:
    return [s.get_attribute("data-stage") for s in page.locator("#arcball-stages .stage").all() if s.is_visible()]


def test_arcball_exercise_in_graded_stages_c_gl_v0_v1_then_q(page, live_server):
    open_lesson(page, live_server, "11-arcball")
    q_ex = page.locator('.exercise[data-suite="arcball"]')
    case = json.loads(q_ex.get_attribute("data-case"))["input"]
    w, h = case["viewport"]["width"], case["viewport"]["height"]
    ref = arcball(w, h, as_rbt(case["eye"]), case["center"], case["from"], case["to"])
    c_gl = (ref.center_px[0], h - 1 - ref.center_px[1])
    assert visible_stages(page) == ["c_gl"], "one stage at a time"
    # Stage 1: the pixel counted from the top is named as the slip it is; the right c_gl opens stage 2.
    told = answer_stage(page, "c_gl", ref.center_px)
    assert told.startswith("Not yet") and "h − 1 − y" in told
    assert visible_stages(page) == ["c_gl"]
    assert answer_stage(page, "c_gl", c_gl).startswith("Right")
    assert visible_stages(page) == ["c_gl", "v0"]
    # Stage 2: the mouse's y left unflipped, and a v not normalized, each get their own message.
    flip = lambda p: (p[0], h - 1 - p[1])  # noqa: E731
    unflipped = arcball(w, h, as_rbt(case["eye"]), case["center"], flip(case["from"]), flip(case["to"]))
    if not same(unflipped.v0, ref.v0, 1e-3):
        assert "not flipped" in answer_stage(page, "v0", unflipped.v0)
    assert "normalize" in answer_stage(page, "v0", [2 * c for c in ref.v0])
    assert answer_stage(page, "v0", ref.v0).startswith("Right")
    # Stage 3 shown by the tutor: the server's v1, not counted, and stage 4 opens.
    stage(page, "v1").locator("button.show-me").click()
    wait_js(page, "() => document.querySelector('#arcball-stages').dataset.stage === 'q'")
    shown = stage(page, "v1").locator(".feedback").text_content()
    assert all(f"{c:.4g}"[:5] in shown for c in ref.v1) and stage(page, "v1").get_attribute("data-passed") == "0"
    assert visible_stages(page) == ["c_gl", "v0", "v1", "q"]
    # Stage 4 is the arcball suite's exercise itself, graded by the server.
    from .test_lessons import feedback, fill_answer
    fill_answer(q_ex, ", ".join(repr(c) for c in ref.quat))
    assert feedback(page, q_ex).startswith("Right")
    # A new question gives the stages its case, from stage 1 again.
    q_ex.locator("button.new-question").click()
    wait_js(page, "(c) => { const s = document.querySelector('#arcball-stages');"
                  " return s.dataset.ready === '1' && s.dataset.case !== c; }", json.dumps({"input": case}))
    new = json.loads(q_ex.get_attribute("data-case"))["input"]
    assert new != case and json.loads(page.locator("#arcball-stages").get_attribute("data-case"))["input"] == new
    assert visible_stages(page) == ["c_gl"]
    ref2 = arcball(new["viewport"]["width"], new["viewport"]["height"], as_rbt(new["eye"]), new["center"],
                   new["from"], new["to"])
    assert same(json.loads(page.locator("#arcball-stages").get_attribute("data-reference"))["v1"], ref2.v1)


def test_code_lesson_grades_your_own_pow_and_slerp(page, live_server, tmp_path):
    import subprocess
    import sys

    open_lesson(page, live_server, "12-the-code")
    assert page.locator("#check-code").text_content() == "quatlab check quaternion.py pow slerp"
    script = page.locator("#grade-code").text_content()
    (tmp_path / "grade.py").write_text(script)

    def run(slerp_body: str) -> str:
        (tmp_path / "quaternion.py").write_text(
            "from quat_core import quat as Q\n\n"
            "def pow(q, alpha):\n    return Q.pow(q, alpha)\n\n"
            f"def slerp(q0, q1, alpha):\n    {slerp_body}\n")
        done = subprocess.run([sys.executable, "grade.py"], cwd=tmp_path, capture_output=True, text=True, timeout=60)
        assert done.returncode == 0, done.stderr
        return done.stdout

    out = run("return Q.slerp(q0, q1, alpha)")
    assert "pow 10 / 10" in out and "slerp 10 / 10" in out, out
    # Without cn (the long way): the server's cases catch it, with the grader's hint.
    out = run("return Q.multiply(Q.pow(Q.multiply(q1, Q.conjugate(q0)), alpha), q0)")
    assert "pow 10 / 10" in out and "slerp 10 / 10" not in out and "long way" in out, out
    # The ends of slerp, by the server, for the inputs of step 1: q1 at 0 and ±q2 at 1.
    ends = value(page, "#ends-value")
    q1 = [float(c) for c in page.locator("#in-q1").input_value().split(",")]
    q2 = [float(c) for c in page.locator("#in-q2").input_value().split(",")]
    assert same(ends["start"], q1, 1e-12) and same(ends["start"], quat.slerp(q1, q2, 0), 1e-12)
    assert same(ends["finish"], quat.slerp(q1, q2, 1), 1e-12)
    assert same(ends["finish"], [-c for c in q2] if ends["negated"] else q2, 1e-9)
    page.fill("#in-q2", "-0.5, -0.5, -0.5, -0.5")  # the same rotation as q2, the other sign: cn negates
    page.locator("#in-q2").dispatch_event("change")
    settle(page)
    assert value(page, "#ends-value")["negated"] is True


def test_a_prepared_animation_opens_playing_and_its_button_says_stop(page, live_server):
    open_lesson(page, live_server, "13-keyframe-animation", exercises=False)
    href = page.locator("#open-live").get_attribute("href")
    state, k = href.split("&k=")
    anim = json.loads(base64.urlsafe_b64decode(k + "=" * (-len(k) % 4)))
    assert anim["play"] is True and len(anim["frames"]) == 5 and anim["method"] == "catmull_rom"
    half = [math.cos(math.pi / 4), 0, math.sin(math.pi / 4), 0]  # cube 2: 90 degrees about y a keyframe
    assert same(anim["frames"][1][2]["r"], half)
    anim["ms"] = 10000  # slow, so that the checks below meet it still playing
    page.goto(live_server.url + state + "&k=" + base64.urlsafe_b64encode(json.dumps(anim).encode()).decode().rstrip("="))
    panel = "document.querySelector('[data-testid=\"keyframes\"]')"
    wait_js(page, f"() => {panel} && {panel}.dataset.playing === 'true'", timeout=30)
    play = page.locator('[data-testid="play"]')
    assert play.get_attribute("aria-pressed") == "true" and play.text_content().startswith("Stop")
    play.click()  # stops it (before the fix it started a second playback)
    wait_js(page, f"() => {panel}.dataset.playing === 'false'")
    assert play.get_attribute("aria-pressed") == "false" and play.text_content().startswith("Play")
    assert page.evaluate("() => window.__animator.stats.ended") == 0, "stopped by the button, not played out"


def keyframe_positions(page) -> list:
    k2 = [float(page.locator("#k2x").input_value()), 0.0, float(page.locator("#k2z").input_value())]
    return [[-3, 0, 1.5], [-1.8, 0, -0.4], k2, [1.8, 0, 0.4], [3, 0, 2]]


def test_keyframes_control_points_and_an_animated_de_casteljau(page, live_server):
    from quat_core import keyframes as K

    open_lesson(page, live_server, "13-keyframe-animation", "?ct=2.3", exercises=False)
    set_range(page, "k2x", 1.2)
    c = np.array(keyframe_positions(page), float)
    shown = value(page, "#controls")
    assert shown["i"] == 2 and math.isclose(shown["alpha"], 0.3, abs_tol=1e-9)
    assert same(shown["d"], c[2] + (c[3] - c[1]) / 6) and same(shown["e"], c[3] - (c[4] - c[2]) / 6)
    check = value(page, "#casteljau-check")
    [[server]] = K.sample([[(tuple(p), (1, 0, 0, 0))] for p in c], [2.3], "catmull_rom")
    assert same(check["server"], server.t) and same(check["casteljau"], server.t), "de Casteljau is the curve"
    assert [len(level) for level in check["levels"]] == [4, 3, 2, 1]
    # The linear path's velocity jumps at k_2, Catmull-Rom's does not.
    jumps = value(page, "#speeds")
    assert jumps["linear"] > 1 and jumps["catmull_rom"] < 1e-3
    # Animate: t sweeps the segment's samples to t = 3, where the point is c_3.
    page.click("#animate")
    assert page.locator("#construction").get_attribute("data-animating") == "true"
    wait_js(page, "() => document.getElementById('construction').dataset.animating === 'false'", timeout=30)
    end = value(page, "#casteljau-check")
    assert same(end["casteljau"], c[3]) and same(end["server"], c[3])
    assert page.locator("#animate").get_attribute("aria-pressed") == "false"


def test_rotations_control_points_angular_speed_and_matrix_lerp(page, live_server):
    from quat_core import keyframes as K

    open_lesson(page, live_server, "13-keyframe-animation", exercises=False)
    set_range(page, "q2deg", -100)
    keys = [quat.from_axis_angle(a, d) for a, d in
            [((0, 1, 0), 0), ((0, 1, 0), 40), ((1, 0, 0), -100), ((0, 0, 1), 90), ((0, 0, 1), 150)]]
    q0, q1, q2, q3, _ = keys
    d = quat.multiply(quat.pow(quat.cn(quat.multiply(q2, quat.inverse(q0))), 1 / 6), q1)
    e = quat.multiply(quat.inverse(quat.pow(quat.cn(quat.multiply(q3, quat.inverse(q1))), 1 / 6)), q2)
    assert same(value(page, "#rot-d"), d) and same(value(page, "#rot-e"), e)
    sixth = value(page, "#rot-sixth")
    assert math.isclose(sixth["d_angle_deg"] * 6, sixth["transition_deg"], rel_tol=1e-9)
    wait_js(page, "() => Number(document.getElementById('rot-view').dataset.drawn || 0) > 0")
    panels = json.loads(page.locator("#rot-view").get_attribute("data-panels"))
    assert [same(p["cubes"][0]["r"], q) for p, q in zip(panels, [q1, d, e, q2])] == [True] * 4
    # De Casteljau with slerp (every slerp the server's) is the animator's Catmull-Rom rotation.
    set_range(page, "ra", 0.3)
    rc = value(page, "#rot-casteljau-value")
    [[frame]] = K.sample([[((0, 0, 0), q)] for q in keys], [1.3], "catmull_rom")
    assert same(rc["server"], frame.r) and same(rc["result"], frame.r)
    assert same(rc["levels"][1][0], quat.slerp(q1, d, 0.3)) and same(rc["levels"][0], [q1, d, e, q2])
    # Angular speed: linear jumps at t = 2, Catmull-Rom does not; both against quat_core's frames.
    plot = value(page, "#speed-plot")
    times = plot["t"]
    for method in ("linear", "catmull_rom"):
        rs = [row[0].r for row in K.sample([[((0, 0, 0), q)] for q in keys], times, method)]
        speeds = [rot_deg(a, b) / (times[1] - times[0]) for a, b in zip(rs, rs[1:])]
        assert same([s for _, s in plot[method]], speeds, 1e-6), method
    # Across t = 2 a jump is a step much larger than its neighbours' (a smooth speed changes by about as much).
    mid = (len(times) - 1) // 2
    steps = {m: [abs(b - a) for (_, a), (_, b) in zip(plot[m][mid - 3:mid + 3], plot[m][mid - 2:mid + 3])]
             for m in ("linear", "catmull_rom")}
    assert steps["linear"][2] > 10 and max(steps["linear"][:2] + steps["linear"][3:]) < 1e-6
    assert steps["catmull_rom"][2] < 1.5 * max(steps["catmull_rom"][1], steps["catmull_rom"][3])
    jump = value(page, "#speed-jump")
    assert [jump[m] for m in ("linear", "catmull_rom")] == [[plot[m][mid - 1][1], plot[m][mid][1]] for m in ("linear", "catmull_rom")]
    # Matrix lerp halfway through a 90-degree turn: det 0.5 (cos^2 45), not flat; flat only at 180.
    squash = value(page, "#squash")
    ry = lambda deg: np.asarray(quat.to_matrix(quat.make_rotation("y", deg)))[:3, :3]  # noqa: E731
    assert math.isclose(squash["quarter"], np.linalg.det((ry(0) + ry(90)) / 2), abs_tol=1e-12)
    assert math.isclose(squash["quarter"], 0.5, abs_tol=1e-12) and abs(squash["half"]) < 1e-12
    assert same(np.linalg.svd(np.asarray(squash["quarter_matrix"]))[1], [1, math.cos(math.pi / 4), math.cos(math.pi / 4)])


def test_control_point_exercise_and_your_own_catmull_rom(page, live_server):
    from quat_core import keyframes as K

    open_lesson(page, live_server, "13-keyframe-animation")
    host = page.locator("#d-exercise")
    seed = host.get_attribute("data-seed")
    [case] = httpx_get(live_server, f"/api/v1/grade/keyframes/cases?seed={seed}&n=1")["cases"]
    q0, q1, q2 = (k[0]["r"] for k in case["input"]["keyframes"][:3])
    sixth = quat.pow(quat.cn(quat.multiply(q2, quat.inverse(q0))), 1 / 6)
    d = quat.multiply(sixth, q1)

    def check(host, text: str) -> str:
        host.locator(".feedback").evaluate("el => { el.textContent = ''; }")
        host.locator("input, textarea").first.fill(text)
        host.locator("button.check").click()
        wait_js(page, "(id) => document.querySelector(`#${id} .feedback`).textContent", host.get_attribute("id"))
        return host.locator(".feedback").text_content()

    assert "wrong side" in check(host, ", ".join(map(repr, quat.multiply(q1, sixth))))
    assert "−d₁" in check(host, ", ".join(repr(-c) for c in d))
    assert check(host, ", ".join(map(repr, d))).startswith("Right")
    host.locator("button.show-me").click()
    wait_js(page, "() => document.getElementById('d-exercise').dataset.solution === '1'")
    rows = host.locator(".solution .value").all()
    assert same(json.loads(rows[-1].get_attribute("data-value")), d) and same(json.loads(rows[-2].get_attribute("data-value")), sixth)
    # Your own Catmull-Rom: the suite's case, graded by the server.
    cr = page.locator("#cr-exercise")
    [case] = httpx_get(live_server, f"/api/v1/grade/keyframes/cases?seed={cr.get_attribute('data-seed')}&n=1")["cases"]
    assert json.loads(cr.locator(".case-json").text_content()) == case["input"]
    assert case["input"]["method"] == "catmull_rom", "the first question is a Catmull-Rom one"
    frames = [[(a["t"], a["r"]) for a in k] for k in case["input"]["keyframes"]]

    def playback(method):
        return [[{"t": list(a.t), "r": list(a.r)} for a in row] for row in K.sample(frames, case["input"]["t"], method)]

    assert "not JSON" in check(cr, "[[{t: 1}]")
    assert "linear interpolation" in check(cr, json.dumps(playback("linear")))
    assert check(cr, json.dumps(playback("catmull_rom"))).startswith("Right")


def httpx_get(server, path: str):
    import httpx

    return httpx.get(server.url + path).json()

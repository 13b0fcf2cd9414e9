"""POST /render/lesson (server/render/lesson_views.py): the lessons' pictures, real HTTP, real EGL.

The geometry is checked against quat_core: each lesson cube's modelview is
E⁻¹ O with O the RBT of its (t, r). The pixels: an orange arrow and arc where
an axis and angle are given, dark wire keyframes, different pictures for
different rotations; the cost is bounded before anything is drawn.
"""

from __future__ import annotations

import io
import json
import math

import numpy as np
import pytest
from PIL import Image

from quat_core import quat as Q
from quat_core import rbt
from quatlab.render import drawlist
from quatlab.render.lesson_views import MAX_CUBES, MAX_PANELS

URL = "/api/v1/render/lesson"
Q60Z = [math.cos(math.radians(30)), 0.0, 0.0, math.sin(math.radians(30))]


def image(client, panels, width=320, height=240):
    r = client.post(URL, json={"panels": panels, "width": width, "height": height})
    assert r.status_code == 200, r.text
    assert r.headers["content-type"] == "image/png"
    return np.asarray(Image.open(io.BytesIO(r.content)).convert("RGB")).astype(int)


def orange(img) -> int:
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return int(((r > 150) & (g > 40) & (g < 140) & (b < 60)).sum())


def test_cube_modelviews_are_e_inverse_o():
    panels = [{"cubes": [{"r": Q60Z, "t": [1.0, 0.5, -2.0], "style": "solid"},
                         {"r": [1, 0, 0, 0], "t": [0, 0, 0], "style": "keyframe"}], "vectors": []}]
    frame = drawlist.lesson_frame(panels, 320, 240)
    eye, _ = drawlist._lesson_eye(panels)
    eye_inv = np.array(rbt.to_matrix(rbt.inverse(eye)))
    solid, wire = frame.views[0].draws
    o = np.array(rbt.to_matrix(rbt.RigTForm((1.0, 0.5, -2.0), tuple(Q60Z))))
    assert np.allclose(solid.modelview, eye_inv @ o) and solid.mesh == "face_cube"
    assert wire.mesh == "cube_edges" and wire.shading == "solid"


def test_the_picture_changes_with_the_rotation_and_shows_axis_and_angle(rclient):
    plain = image(rclient, [{"cubes": [{"r": Q60Z}]}])
    turned = image(rclient, [{"cubes": [{"r": [0, 1, 0, 0]}]}])
    assert np.abs(plain - turned).sum() > 1000, "another rotation, another picture"
    with_axis = image(rclient, [{"cubes": [{"r": Q60Z}], "axis": [0, 0, 1], "angle_deg": 60}])
    assert orange(plain) == 0 and orange(with_axis) > 50, "the axis arrow and the angle's dots are orange"
    more = image(rclient, [{"cubes": [{"r": Q60Z}], "axis": [0, 0, 1], "angle_deg": 700}])
    assert orange(more) > orange(with_axis), "700° draws more of the spiral than 60°"
    ghosts = image(rclient, [{"cubes": [{"r": [1, 0, 0, 0], "style": "keyframe"}]}])
    assert (ghosts.sum(axis=2) < 150).sum() > 50, "a keyframe is a dark wire cube"


def test_panels_side_by_side_with_labels(rclient):
    two = image(rclient, [{"label": "long", "cubes": [{"r": Q60Z}]}, {"label": "short", "cubes": [{"r": Q60Z}]}],
                width=480)
    left, right = two[:, :240], two[:, 240:]
    assert np.abs(left - right).sum() < 0.05 * np.abs(left).sum() + 10_000, "the same cube in each panel"
    assert (two[:14, :40].sum(axis=2) < 200).any(), "a label at the panel's top left"


@pytest.mark.parametrize("panels,loc", [
    ([{"cubes": [{"r": [0, 0, 0, 0]}]}], "panels"),
    ([], "panels"),
    ([{"cubes": []}] * (MAX_PANELS + 1), "panels"),
    ([{"cubes": [{"r": [1, 0, 0, 0]}] * (MAX_CUBES + 1)}], "panels"),
    ([{"cubes": [{"r": [1, 0, 0, 0], "t": [11, 0, 0]}]}], "panels"),
    ([{"cubes": [], "axis": [0, 0, 1], "angle_deg": 721}], "panels"),
    ([{"cubes": [], "vectors": [[7, 0, 0]]}], "panels"),
    ([{"cubes": [{"r": [1, 0, 0, 0], "style": "glass"}]}], "panels"),
    ([{"cubes": [{"r": [1, 0, 0, "x"]}]}], "panels"),
])
def test_bad_input_is_a_clear_422(rclient, panels, loc):
    r = rclient.post(URL, json={"panels": panels, "width": 100, "height": 100})
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"][:2] == ["body", loc]


@pytest.mark.parametrize("width,height,status", [(15, 100, 422), (100, 15, 422), (100, 4096, 413), (16, 16, 200)])
def test_sizes_are_bounded_like_post_render(rclient, width, height, status):
    r = rclient.post(URL, json={"panels": [{"cubes": [{"r": [1, 0, 0, 0]}]}], "width": width, "height": height})
    assert r.status_code == status, r.text


def test_the_cost_is_bounded_before_drawing():
    """The largest body allowed draws a bounded number of meshes: 4 panels x (16 cubes + an arrow's two
    boxes + 97 arc dots + 4 vectors' two boxes each)."""
    panel = {"cubes": [{"r": [1, 0, 0, 0], "t": [0, 0, 0], "style": "solid"}] * MAX_CUBES,
             "axis": [1, 1, 1], "angle_deg": 720.0, "vectors": [[1, 2, 3]] * 4}
    frame = drawlist.lesson_frame([panel] * MAX_PANELS, 64, 64)
    assert sum(len(v.draws) for v in frame.views) == MAX_PANELS * (MAX_CUBES + 2 + 97 + 8)


# --- the camera: two vectors seen square on, or from the lesson's eye -------------------------

def _screen(frame_eye_inv, projection, p):
    """Pixel-free screen coordinates (NDC) of the world point ``p``."""
    x = projection @ frame_eye_inv @ np.array([*p, 1.0])
    return x[:2] / x[3]


def test_two_vectors_are_drawn_at_their_true_lengths():
    """Lesson 6's c and q c q⁻¹ have one length; seen from the usual oblique camera c′ came out longer.
    The camera now looks square onto their plane, so the two arrows have the same length on screen."""
    from quatlab.render.lesson_views import LessonViewBody, eye_direction

    c = [1.0, 2.0, 3.0]
    c2 = list(Q.apply(Q.make_rotation("y", 120), (*c, 0))[:3])
    panels = [{"label": "", "cubes": [{"r": [1, 0, 0, 0], "t": [0, 0, 0], "style": "solid"}], "axis": [0, 1, 0],
               "angle_deg": 120, "vectors": [c, c2]}]
    body = LessonViewBody(panels=panels, width=640, height=360)
    body_panels = [p.model_dump() for p in body.panels]
    frame = drawlist.lesson_frame(body_panels, 640, 360, eye_direction(body, body_panels))
    projection = frame.views[0].projection

    def ratio(direction):
        _, eye_inv = drawlist._lesson_eye(body_panels, direction)
        o = _screen(eye_inv, projection, (0, 0, 0))
        return (np.linalg.norm(_screen(eye_inv, projection, c2) - o)
                / np.linalg.norm(_screen(eye_inv, projection, c) - o))

    assert abs(ratio(None) - 1) > 0.05, "the usual oblique camera foreshortens one of them"
    assert ratio(eye_direction(body, body_panels)) == pytest.approx(1, abs=1e-9), "square on: lengths read true"
    n = np.array(eye_direction(body, body_panels))
    assert abs(n @ c) < 1e-9 and abs(n @ c2) < 1e-9 and n @ np.array(drawlist.PANEL_EYE_POSITION) > 0
    # lesson_frame draws with that camera: the arrows' shafts, centred at c/2 and c′/2, are as far from the centre.
    shafts = [d.modelview[:3, 3] for d in frame.views[0].draws if d.colour in drawlist.VECTOR_COLOURS[:2]][::2]
    ndc = [projection @ np.array([*m, 1.0]) for m in shafts]
    centre = projection @ np.array([*frame.views[0].draws[0].modelview[:3, 3], 1.0])
    lengths = [np.linalg.norm(x[:2] / x[3] - centre[:2] / centre[3]) for x in ndc]
    assert lengths[0] == pytest.approx(lengths[1], rel=1e-9)


@pytest.mark.parametrize("eye,status", [([0, 0, 0], 422), ([0, 1, 0], 200), ([0, -5, 0], 200), ([1e300, 1e300, 0], 200),
                                        ([1, 2, 3], 200)])
def test_the_lesson_may_choose_the_eye(rclient, eye, status):
    r = rclient.post(URL, json={"panels": [{"cubes": [{"r": Q60Z}], "axis": [0, 0, 1], "angle_deg": 60}],
                                "eye": eye, "width": 120, "height": 90})
    assert r.status_code == status, r.text
    if status == 422:
        assert r.json()["detail"][0]["loc"][:2] == ["body", "eye"]


def test_the_eye_changes_the_picture(rclient):
    a = image(rclient, [{"cubes": [{"r": Q60Z}]}])
    r = rclient.post(URL, json={"panels": [{"cubes": [{"r": Q60Z}]}], "eye": [0, 0, 1], "width": 320, "height": 240})
    b = np.asarray(Image.open(io.BytesIO(r.content)).convert("RGB")).astype(int)
    assert np.abs(a - b).sum() > 1000


# --- labels: a font with every glyph they use (no tofu) ------------------------------------

#: A code point no font here has: Pillow draws the font's .notdef box for it (tofu).
MISSING = "\U0010fffd"


def has_glyph(font, ch: str) -> bool:
    """Whether ``font`` draws ``ch`` itself: its bitmap is not the .notdef box drawn for a missing glyph."""
    box = font.getmask(MISSING)
    mask = font.getmask(ch)
    return not (mask.size == box.size and bytes(mask) == bytes(box))


def label_texts() -> list[str]:
    """Every label string the server draws, with the numbers' characters: the lessons' panel labels
    (their template text, from static/lessons/js/), the interpolation panels' (drawlist), and what
    fmt.num puts in a number."""
    import re
    from pathlib import Path

    from quat_core.interpolation import METHODS

    js = Path(__file__).resolve().parent.parent / "static" / "lessons" / "js"
    texts = []
    for f in sorted(js.glob("*.js")):
        for m in re.finditer(r"""label:\s*(`[^`]*`|"[^"]*")""", f.read_text()):
            texts.append(re.sub(r"\$\{[^}]*\}", "", m.group(1)[1:-1]))
    frame = drawlist.interpolation_frame(Q.IDENTITY, Q60Z, 0.5, list(METHODS), 400, 100)
    texts += [t for _, _, t, _ in drawlist.interpolation_labels(frame[0], list(METHODS), frame[1])]
    texts += ["NOT a rotation", "0123456789.-−+e—,:=°"]
    return texts


def test_every_label_glyph_is_in_the_vendored_font():
    from quatlab.assets import STATIC_DIR
    from quatlab.render import encode

    assert encode.LABEL_FONT.is_file() and encode.LABEL_FONT.is_relative_to(STATIC_DIR)
    assert (encode.LABEL_FONT.parent / "LICENSE").is_file(), "vendored with its licence"
    font = encode._font(15)
    assert not has_glyph(font, MISSING) and not has_glyph(font, "中"), "the check tells a missing glyph"
    texts = label_texts()
    assert any("α" in t for t in texts) and any("θ" in t for t in texts), "the lessons' Greek labels were found"
    missing = sorted({ch for t in texts for ch in t if not ch.isspace() and not has_glyph(font, ch)})
    assert missing == [], f"labels use characters the font lacks: {missing}"


def test_a_greek_label_is_drawn_not_a_box(rclient):
    def label(text):
        return image(rclient, [{"label": text, "cubes": []}], width=200, height=120)[:20, :60]

    theta, tofu = label("θ α Ω"), label(MISSING * 3)
    assert (theta.sum(axis=2) < 300).sum() > 20, "dark text on its light box"
    assert np.abs(theta - tofu).sum() > 2000, "the Greek letters are not the missing-glyph box"


# --- lessons 7-10: the pictures at their defaults show the idea; the claims, by computation ------

def _panels(page, canvas):
    from .test_lessons import wait_js

    wait_js(page, "(id) => Number(document.getElementById(id).dataset.drawn || 0) > 0", canvas)
    return json.loads(page.evaluate("(id) => document.getElementById(id).dataset.panels", canvas))


def _angle(u, v) -> float:
    u, v = np.asarray(u, float), np.asarray(v, float)
    return math.degrees(math.acos(np.clip(u @ v / np.linalg.norm(u) / np.linalg.norm(v), -1, 1)))


def test_lesson_7_default_fans_tell_the_long_way_from_the_short_way(page, live_server):
    """At the defaults (0° and 270° about z, α = 0.5) the frame's x axis at α = 1/4, 1/2, 3/4 spans
    135° the long way and 45° the short way (the wire ghosts alone look alike: a cube's 90° symmetry)."""
    from .test_lessons import open_lesson

    open_lesson(page, live_server, "07-power-and-cycles", exercises=False)
    long_way, short_way = _panels(page, "cycles-view")
    q0, q1 = Q.make_rotation("z", 0), Q.make_rotation("z", 270)
    t = Q.multiply(q1, Q.inverse(q0))
    for p, transition in ((long_way, t), (short_way, Q.cn(t))):
        want = [Q.apply(Q.multiply(Q.pow(transition, a), q0), (1.7, 0, 0, 0))[:3] for a in (0.25, 0.5, 0.75)]
        assert np.allclose(p["vectors"], want, atol=1e-9)
    assert _angle(long_way["vectors"][0], long_way["vectors"][2]) == pytest.approx(135)
    assert _angle(short_way["vectors"][0], short_way["vectors"][2]) == pytest.approx(45)


def test_lesson_8_default_turn_is_seen_from_the_side_and_its_s3_labels_read(page, live_server):
    from .test_lessons import open_lesson

    open_lesson(page, live_server, "08-slerp", exercises=False)
    [p] = _panels(page, "slerp-view")
    off = _angle(p["axis"], drawlist.PANEL_EYE_POSITION)
    assert 60 < off < 120, f"the slerp axis is {off:.0f}° from the line of sight: the ghosts spread out"
    q0, q1 = Q.from_axis_angle((1, 0, 0), 90), Q.from_axis_angle((0, 0, 1), 90)
    _, angle = Q.to_axis_angle(Q.cn(Q.multiply(q1, Q.inverse(q0))))
    assert 90 <= angle <= 150, "a turn large enough to fan out, small enough to read"
    page.evaluate("location.hash = '#step-7'")
    boxes = page.evaluate("""() => [...document.querySelectorAll('#s3-plot text')].map((t) => {
        const r = t.getBoundingClientRect(); return [t.textContent, r.left, r.top, r.width, r.height,
        parseFloat(getComputedStyle(t).fontSize) * t.getScreenCTM().a]; })""")
    assert {b[0] for b in boxes} >= {"q₀", "q₁", "−q₀", "−q₁", "1", "−1"}
    for text, x, y, w, h, px in boxes:
        assert px >= 14, f"{text!r} is drawn {px:.1f} px tall"
    for i, a in enumerate(boxes):
        for b in boxes[i + 1:]:
            apart = a[1] + a[3] <= b[1] or b[1] + b[3] <= a[1] or a[2] + a[4] <= b[2] or b[2] + b[4] <= a[2]
            assert apart, f"labels {a[0]!r} and {b[0]!r} overlap"


def test_lesson_8_long_way_ends_at_the_antipode_after_pi_minus_omega(page, live_server):
    """Issue 22: the long way does not pass through −q₀ or −q₁; it is the other arc of the same great
    circle, π − Ω long, ending at −q₁ (the antipode of the short way's end)."""
    from .test_lessons import open_lesson, value

    open_lesson(page, live_server, "08-slerp", "?ax0=z&deg0=40&ax1=xy&deg1=-120", exercises=False)
    q0, q1 = Q.from_axis_angle((0, 0, 1), 40), Q.from_axis_angle((1, 1, 0), -120)
    t = Q.cn(Q.multiply(q1, Q.inverse(q0)))
    paths = value(page, "#s3-plot")
    longs = np.array(paths["long"])
    assert np.allclose(longs, [Q.multiply(Q.pow([-c for c in t], k / 40), q0) for k in range(41)], atol=1e-9)
    q1n = np.array(q1) * np.sign(np.dot(q0, q1))  # q1 on q0's side, as cn takes it
    omega = math.acos(np.dot(q0, q1n))
    assert np.allclose(longs[-1], -q1n, atol=1e-9), "ends at −q₁"
    assert math.acos(np.clip(np.dot(q0, longs[-1]), -1, 1)) == pytest.approx(math.pi - omega)
    basis = np.linalg.qr(np.array([q0, q1n]).T)[0]
    assert np.allclose(basis @ (basis.T @ longs.T), longs.T, atol=1e-9), "on the great circle of q₀ and q₁"
    steps = [math.acos(np.clip(np.dot(a, b), -1, 1)) for a, b in zip(longs, longs[1:])]
    assert sum(steps) == pytest.approx(math.pi - omega), "an arc π − Ω long"
    for bad in (-np.array(q0), -q1n):
        assert min(np.linalg.norm(longs[:-1] - bad, axis=1)) > 0.05, "passes through neither −q₀ nor −q₁"
    # Each component of slerp is A cos(αΩ) + B sin(αΩ): a least-squares fit leaves nothing.
    alphas = np.linspace(0, 1, 41)
    short = np.array(paths["short"])
    basis_fn = np.column_stack([np.cos(alphas * omega), np.sin(alphas * omega)])
    coef, *_ = np.linalg.lstsq(basis_fn, short, rcond=None)
    assert np.allclose(basis_fn @ coef, short, atol=1e-9)
    # Ω is half the transition's angle.
    _, angle = Q.to_axis_angle(t)
    assert math.degrees(omega) == pytest.approx(angle / 2)


def test_lesson_8_circle_and_sphere_projections(page, live_server):
    """The pure geometry the page draws: a circle's antipodes land at x and −1/x (the prediction's
    2 and −1/2), a sphere's at f and −f/|f|²."""
    from .test_lessons import open_lesson, set_range, value

    open_lesson(page, live_server, "08-slerp", exercises=False)
    s1 = value(page, "#s1-value")
    a = math.radians(37)
    assert s1["fP"] == pytest.approx(math.cos(a) / (1 - math.sin(a))) and s1["fP"] == pytest.approx(2, abs=0.01)
    assert s1["fP"] * s1["fM"] == pytest.approx(-1)
    set_range(page, "s2-lat", -50)
    s2 = value(page, "#s2-value")
    lon, lat = math.radians(30), math.radians(-50)
    p = np.array([math.cos(lat) * math.cos(lon), math.cos(lat) * math.sin(lon), math.sin(lat)])
    assert np.allclose(s2["fP"], p[:2] / (1 - p[2])) and np.allclose(s2["fM"], -p[:2] / (1 + p[2]))
    assert np.allclose(s2["fM"], s2["check"])


def test_the_claims_of_lessons_7_9_and_10_by_computation():
    """Issue 22's corrections, computed with quat_core."""
    k = np.array([1.0, 1.0, 0.0]) / math.sqrt(2)
    # Lesson 7: −q has half angle π − φ about −k̂ (the axis flips); q^0.5 of 120° turns 60°.
    q = Q.from_axis_angle(k, 100)
    axis, angle = Q.to_axis_angle([-c for c in q])
    assert np.allclose(axis, -k) and angle == pytest.approx(360 - 100)
    assert Q.to_axis_angle(Q.pow(Q.from_axis_angle(k, 120), 0.5))[1] == pytest.approx(60)
    # A quaternion carries the cycle n only mod 2: θ + 2πn gives (−1)ⁿ q.
    for n in range(-3, 4):
        assert np.allclose(Q.from_axis_angle(k, 100 + 360 * n), np.array(q) * (-1) ** n)
    # (−q)^α turns α(θ − 2π) about k̂: the other cycle.
    turned = Q.pow([-c for c in q], 0.5)
    assert np.allclose(turned, Q.from_axis_angle(k, 0.5 * (100 - 360)))
    # Lesson 9: the blend aligns signs, so −q₂ (the same rotation) gives the same blend.
    qs = [Q.make_rotation(a, 90) for a in "xyz"]
    flipped = [qs[0], [-c for c in qs[1]], qs[2]]
    assert np.allclose(Q.blend(qs, [0.2, 0.5, 0.9]), Q.blend(flipped, [0.2, 0.5, 0.9]))
    unaligned = np.array(qs[0]) * 0.2 - np.array(qs[1]) * 0.5 + np.array(qs[2]) * 0.9
    assert not np.allclose(unaligned / np.linalg.norm(unaligned), Q.blend(qs, [0.2, 0.5, 0.9]), atol=1e-3)
    # Lesson 10: a non-unit r with the true inverse rotates without scaling ...
    s, u = 1.01, Q.from_axis_angle((0, 1, 0), 70)
    r = [s * c for c in u]
    c = (1.0, 2.0, 3.0, 0.0)
    assert np.allclose(Q.apply(r, c), Q.apply(u, c))
    # ... conj(r) as the inverse scales by |r|² ...
    sandwich = Q.multiply(Q.multiply(r, (0.0, *c[:3])), Q.conjugate(r))
    assert np.linalg.norm(sandwich[1:]) == pytest.approx(s * s * np.linalg.norm(c[:3]))
    # ... lesson 4's unit-only matrix formula gives (1 − s²)I + s²R ...
    w, x, y, z = r
    unit_only = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                          [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                          [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    rot = np.array(Q.to_matrix(u))[:3, :3]
    assert np.allclose(unit_only, (1 - s * s) * np.eye(3) + s * s * rot)
    assert not np.allclose(unit_only @ unit_only.T, np.eye(3)), "not a rotation"
    # ... and pow and slerp refuse a non-unit quaternion.
    from quat_core.errors import NotUnitError

    with pytest.raises(NotUnitError):
        Q.pow(r, 0.5)
    with pytest.raises(NotUnitError):
        Q.slerp(r, u, 0.5)


def test_lesson_10_drift_stretches_only_with_the_conjugate_as_inverse(page, live_server):
    from .test_lessons import open_lesson, set_range, value

    open_lesson(page, live_server, "10-rigid-body-transforms", exercises=False)
    set_range(page, "drift", 1.15)
    d = value(page, "#drift-value")
    r = [1.15 * c for c in Q.make_rotation("y", 70)]
    c = np.array([2.0, 0.0, 1.0])
    assert np.allclose(d["true_inverse"], Q.apply(r, (*c, 0))[:3]) and np.linalg.norm(d["true_inverse"]) == pytest.approx(np.linalg.norm(c))
    bar = Q.multiply(Q.multiply(r, (0.0, *c)), Q.conjugate(r))[1:]
    assert np.allclose(d["conjugate"], bar) and np.linalg.norm(bar) == pytest.approx(1.15 ** 2 * np.linalg.norm(c))
    assert np.allclose(np.cross(d["conjugate"], d["true_inverse"]), 0, atol=1e-9), "the same direction"


def test_lesson_9_blend_picture_follows_the_weights(page, live_server):
    from .test_lessons import open_lesson, set_range, wait_js

    open_lesson(page, live_server, "09-lerp", exercises=False)
    n0 = len(_panels(page, "blend-view"))
    set_range(page, "w3", 0.8)
    wait_js(page, "() => JSON.parse(document.getElementById('blend-view').dataset.panels)[2].label.endsWith('0.80')")
    panels = _panels(page, "blend-view")
    quats = [Q.make_rotation(a, 90) for a in "xyz"]
    assert n0 == len(panels) == 4
    assert np.allclose(panels[3]["cubes"][-1]["r"], Q.blend(quats, [1, 0.5, 0.8]))
    axis, angle = Q.to_axis_angle(Q.blend(quats, [1, 0.5, 0.8]))
    assert np.allclose(panels[3]["axis"], axis) and panels[3]["angle_deg"] == pytest.approx(angle)


def test_lesson_10_applies_a_frame_to_a_vector_and_a_point(page, live_server):
    from .test_lessons import open_lesson, value

    open_lesson(page, live_server, "10-rigid-body-transforms", exercises=False)
    [p] = _panels(page, "apply-view")
    a = rbt.RigTForm((1.5, 0.0, -1.0), Q.make_rotation("y", 60))
    got = value(page, "#apply-view")
    assert np.allclose(got["vector"], rbt.apply(a, (1.2, 0.6, 0.0, 0.0)))
    assert np.allclose(got["point"], rbt.apply(a, (1.2, 0.6, 0.0, 1.0)))
    assert np.allclose(np.array(got["point"][:3]) - got["vector"][:3], a.t), "the point moves by t, the vector does not"
    assert np.allclose(p["vectors"], [a.t, got["vector"][:3], got["point"][:3]])

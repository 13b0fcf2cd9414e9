"""The renderer, through real HTTP and real EGL renders (Mesa's llvmpipe in CI).

Geometry is checked against quat_core, not against the renderer's own code:
each cube's centre is carried to eye coordinates with ``rbt`` and projected
with ``projection.screen_space_coord``; the pixel there must have that cube's
colour. Images are small so the whole file runs in a couple of seconds.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import io
import math
import time
import zlib

import httpx
import numpy as np
import pytest
from fastapi.testclient import TestClient
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from quat_core import quat as Q
from quat_core import rbt
from quat_core import scene as S
from quat_core.projection import course_fovy, make_projection, screen_space_coord, screen_to_eye_scale
from quatlab.app import create_app
from quatlab.render.service import FairQueue, RenderBusy, RenderService, RenderUnavailable
from quatlab.settings import Settings
from tests.conftest import need

W, H = 160, 120


def run_async(coro):
    """asyncio.run on a thread of its own: Playwright's sync API (the session-wide
    browser of other tests in this worker) keeps an event loop running on this one."""
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        return pool.submit(asyncio.run, coro).result()


@pytest.fixture(scope="module")
def egl():
    """Skip locally (fail in CI) without EGL; probes with a service of its own, then closes it."""
    svc = RenderService(Settings())
    ok, reason = svc.available, svc.reason
    run_async(svc.close())
    need("egl")
    assert ok, f"EGL is installed, yet rendering is unavailable: {reason}"


def state_dict(**changes) -> dict:
    d = S.state_to_dict(S.default_state())
    d.update(changes)
    return d


def rbt_dict(t, r=Q.IDENTITY) -> dict:
    return {"t": [float(c) for c in t], "r": [float(c) for c in r]}


def render(client, state, width=W, height=H, **extra) -> np.ndarray:
    reply = client.post("/api/v1/render", json={"state": state, "width": width, "height": height, **extra})
    assert reply.status_code == 200, reply.text
    return np.asarray(Image.open(io.BytesIO(reply.content)).convert("RGB"))


def pixel_of(state: dict, world_point, width=W, height=H):
    """Top-left (column, row) where quat_core's camera puts a world point."""
    core = S.state_from_dict(state)
    eye = S.frame(core, core.eye)
    p = rbt.apply(rbt.inverse(eye), (*world_point, 1.0))[:3]
    proj = make_projection(course_fovy(width, height), width / height)
    x_gl, y_gl = screen_space_coord(p, proj, width, height)
    return int(round(x_gl)), int(round(height - 1 - y_gl))


def is_red(px) -> bool:
    r, g, b = (int(c) for c in px)
    return r > 40 and r > 2.5 * g and r > 2.5 * b


def is_blue(px) -> bool:
    r, g, b = (int(c) for c in px)
    return b > 40 and b > 2.5 * r and b > 2.5 * g


def is_arcball(px) -> bool:
    return min(int(c) for c in px) > 215  # near white: nothing else in the scene is


def at(img, col_row):
    c, r = col_row
    return img[r, c]


# ------------------------------------------------------------ the draw list, without GL

def test_normal_matrix_keeps_normals_perpendicular_to_the_surface():
    """The inverse transpose N of M: for a tangent t and normal n (t.n = 0), (M t).(N n) = 0."""
    from quatlab.render.drawlist import normal_matrix

    rng = np.random.default_rng(7)
    for _ in range(50):
        m = rng.normal(size=(3, 3))
        n = rng.normal(size=3)
        t = np.cross(n, rng.normal(size=3))  # perpendicular to n
        assert abs(np.dot(m @ t, normal_matrix(m) @ n)) < 1e-9 * np.linalg.norm(m @ t) * np.linalg.norm(
            normal_matrix(m) @ n) + 1e-12
        assert np.allclose(normal_matrix(m).T @ m, np.eye(3))  # it is the inverse transpose, sign and all
    singular = np.diag([0.0, 0.0, 1.0])  # matrix lerp halfway to a half turn about z
    assert np.all(np.isfinite(normal_matrix(singular)))


def test_scene_modelview_is_e_inverse_o():
    from quatlab.render.drawlist import scene_frame

    state = S.state_from_dict(state_dict(sky=rbt_dict((1, 2, 5), Q.make_x_rotation(-15)),
                                         cube2=rbt_dict((1, 0.5, -1), Q.make_z_rotation(40))))
    frame = scene_frame(state, W, H)
    (view,) = frame.views
    cubes = [d for d in view.draws if d.mesh == "cube"]
    want = np.array(rbt.to_matrix(rbt.multiply(rbt.inverse(state.sky), state.cube2)))
    assert np.allclose(cubes[1].modelview, want)
    assert np.allclose(view.projection, make_projection(60.0, W / H))
    light = rbt.apply(rbt.inverse(state.sky), (*S.LIGHTS[0], 1.0))[:3]
    assert np.allclose(view.lights[0], light)


# ------------------------------------------------------------ format and size

def test_png_has_the_requested_size_and_is_deterministic(rclient):
    body = {"state": state_dict(), "width": 97, "height": 61}
    a = rclient.post("/api/v1/render", json=body)
    b = rclient.post("/api/v1/render", json=body)
    assert a.status_code == 200 and a.headers["content-type"] == "image/png"
    im = Image.open(io.BytesIO(a.content))
    assert im.format == "PNG" and im.size == (97, 61) and im.mode == "RGB"
    assert a.content == b.content  # same input, same bytes


def test_a_still_drawn_into_a_target_cleared_ahead_is_the_same_picture(rclient):
    """The render thread clears the last multisampled target while idle (gl.preclear); the
    next still of that size skips its clear. Whatever was drawn there before, and whatever
    clear colour it was cleared with (the scene's sky, the interpolation panels' grey), the
    picture is the one a fresh clear gives."""
    size = {"width": 120, "height": 90}
    requests = {
        "scene": ("/api/v1/render", {"state": state_dict(), **size}),
        "other eye": ("/api/v1/render", {"state": state_dict(eye="cube1"), **size}),
        "panels": ("/api/v1/render/interpolation",
                   {"r0": [1, 0, 0, 0], "r1": [0, 0, 1, 0], "alpha": 0.5, "methods": ["slerp"], **size}),
    }

    def png(name):
        path, body = requests[name]
        reply = rclient.post(path, json=body)
        assert reply.status_code == 200, reply.text
        return reply.content

    first = {name: png(name) for name in requests}
    for before in requests:
        for name in requests:
            png(before)
            time.sleep(0.05)  # the render thread is idle: it clears ahead
            assert png(name) == first[name], (before, name)


def test_jpeg_with_quality(rclient):
    body = {"state": state_dict(), "width": 128, "height": 96, "format": "jpeg"}
    low = rclient.post("/api/v1/render", json={**body, "quality": 10})
    high = rclient.post("/api/v1/render", json={**body, "quality": 95})
    for reply in (low, high):
        assert reply.status_code == 200 and reply.headers["content-type"] == "image/jpeg"
        im = Image.open(io.BytesIO(reply.content))
        assert im.format == "JPEG" and im.size == (128, 96)
    assert len(low.content) < len(high.content)


@pytest.mark.parametrize("width, height, status", [
    (15, 100, 422), (100, 15, 422), (0, 100, 422), (-5, 100, 422),
    (2049, 100, 413), (100, 5000, 413), (16, 16, 200),
])
def test_size_limits(rclient, width, height, status):
    reply = rclient.post("/api/v1/render", json={"state": state_dict(), "width": width, "height": height})
    assert reply.status_code == status, reply.text
    if status == 422:
        assert reply.json()["detail"][0]["loc"][-1] in ("width", "height")


@pytest.mark.parametrize("body", [
    {"state": state_dict(eye="moon"), "width": 64, "height": 64},
    {"state": state_dict(cube1=rbt_dict((0, 0, 0), (2, 0, 0, 0))), "width": 64, "height": 64},
    {"state": {"version": 1}, "width": 64, "height": 64},
    {"state": state_dict(), "width": 64, "height": 64, "format": "gif"},
    {"state": state_dict(), "width": 64, "height": 64, "format": "jpeg", "quality": 0},
    {"state": state_dict(), "width": 64.5, "height": 64},
    {"width": 64, "height": 64},
])
def test_bad_input_is_a_422(rclient, body):
    reply = rclient.post("/api/v1/render", json=body)
    assert reply.status_code == 422, reply.text
    assert reply.json()["detail"][0]["msg"]


def test_nan_in_the_state_is_a_422(rclient):
    text = ('{"state": {"version": 1, "sky": {"t": [0, 0.25, NaN], "r": [1, 0, 0, 0]}, '
            '"cube1": {"t": [-1, 0, 0], "r": [1, 0, 0, 0]}, "cube2": {"t": [1, 0, 0], "r": [1, 0, 0, 0]}, '
            '"eye": "sky", "object": "cube1", "sky_frame": "world-sky"}, "width": 64, "height": 64}')
    reply = rclient.post("/api/v1/render", content=text, headers={"content-type": "application/json"})
    assert reply.status_code == 422


def test_msaa_smooths_edges_and_can_be_turned_off(rclient):
    state = state_dict(arcball=False)
    smooth, sharp = render(rclient, state), render(rclient, state, msaa=False)
    assert is_red(at(sharp, pixel_of(state, (-1, 0, 0))))
    n_colours = [len(np.unique(img.reshape(-1, 3), axis=0)) for img in (smooth, sharp)]
    assert n_colours[0] > n_colours[1]  # the blended edge pixels are new colours
    assert np.mean(np.any(smooth != sharp, axis=-1)) < 0.1  # only edges differ


def test_raw_rgb_from_the_service_is_top_down_and_matches_the_png(rclient):
    svc = rclient.app.state.renderer
    state = S.default_state()
    raw = rclient.portal.call(lambda: svc.render(state, W, H, fmt="rgb"))
    img = np.frombuffer(raw, np.uint8).reshape(H, W, 3)
    assert tuple(img[0, 0]) == (128, 200, 255)  # the sky at the top
    assert img[-1, 0, 1] > 2 * img[-1, 0, 0]  # the ground at the bottom
    assert np.array_equal(img, render(rclient, state_dict()))


@pytest.mark.parametrize("changes", [
    {"sky": rbt_dict((0, 0.25, 1e300)), "cube2": rbt_dict((1e300, 0, 0))},
    {"sky": rbt_dict((1.7e308, -1.7e308, 1.7e308)), "cube1": rbt_dict((-1.7e308, 0, 0)), "object": "sky"},
    {"sky": rbt_dict((0, 0, 0)), "cube1": rbt_dict((0, 0, 0))},  # eye inside a cube
    {"cube1": rbt_dict((1e-300, 0, 4.0))},  # the arcball centre at the eye
])
def test_extreme_but_finite_states_still_render(rclient, changes):
    img = render(rclient, state_dict(**changes), 32, 32)
    assert img.shape == (32, 32, 3)


@pytest.mark.parametrize("alpha, status", [(1e308, 422), (-1e10, 200), (1e6, 200)])
def test_huge_alpha_in_the_panels_is_refused_or_drawn(rclient, alpha, status):
    body = {"r0": [1, 0, 0, 0], "r1": [0.6, 0.8, 0, 0], "alpha": alpha,
            "methods": ["matrix_lerp", "euler_xyz", "slerp", "lerp"], "width": 128, "height": 32}
    reply = rclient.post("/api/v1/render/interpolation", json=body)
    assert reply.status_code == status, reply.text
    if status == 422:
        assert reply.json()["detail"][0]["loc"] == ["body", "alpha"]


# ------------------------------------------------------------ geometry against quat_core

def test_each_cube_centre_has_its_colour(rclient):
    state = state_dict(arcball=False)
    img = render(rclient, state)
    assert is_red(at(img, pixel_of(state, (-1, 0, 0))))
    assert is_blue(at(img, pixel_of(state, (1, 0, 0))))
    # and between them (x = 0: the gap of width 1) is neither
    assert not is_red(at(img, pixel_of(state, (0, 0, 0)))) and not is_blue(at(img, pixel_of(state, (0, 0, 0))))


def test_a_moved_cube_moves_its_pixel(rclient):
    before = state_dict(arcball=False)
    after = state_dict(arcball=False, cube2=rbt_dict((0.3, 1.1, -1.5), Q.make_x_rotation(30)))
    old_px, new_px = pixel_of(before, (1, 0, 0)), pixel_of(after, (0.3, 1.1, -1.5))
    assert math.dist(old_px, new_px) > 20
    img = render(rclient, after)
    assert is_blue(at(img, new_px))
    assert not is_blue(at(img, old_px))


def test_a_moved_sky_camera_moves_both_cubes(rclient):
    # the sky camera 2 units to the right, turned 20 degrees left (about y): E changes, O does not
    sky = rbt_dict((2, 0.25, 4), Q.make_y_rotation(20))
    state = state_dict(arcball=False, sky=sky)
    img = render(rclient, state)
    assert is_red(at(img, pixel_of(state, (-1, 0, 0))))
    assert is_blue(at(img, pixel_of(state, (1, 0, 0))))
    assert pixel_of(state, (1, 0, 0)) != pixel_of(state_dict(), (1, 0, 0))


def test_portrait_window_keeps_the_horizontal_field_of_view(rclient):
    state = state_dict(arcball=False)
    img = render(rclient, state, width=90, height=160)
    assert course_fovy(90, 160) > 60
    assert is_red(at(img, pixel_of(state, (-1, 0, 0), 90, 160)))
    assert is_blue(at(img, pixel_of(state, (1, 0, 0), 90, 160)))


def test_eye_at_a_cube_sees_the_other_cube(rclient):
    # cube 1 turned -90 degrees about y looks down +x, at cube 2 two units away
    state = state_dict(cube1=rbt_dict((-1, 0, 0), Q.make_y_rotation(-90)), eye="cube1", object="cube1")
    img = render(rclient, state)
    centre = pixel_of(state, (1, 0, 0))
    assert abs(centre[0] - (W - 1) / 2) <= 1  # straight ahead
    assert is_blue(at(img, centre))
    assert np.mean([is_blue(p) for p in img.reshape(-1, 3)]) > 0.15  # it fills a good part of the view
    assert not any(is_red(p) for p in img.reshape(-1, 3))  # its own cube is not in the way
    # and cube 2, looking back the other way, sees cube 1
    back = state_dict(cube2=rbt_dict((1, 0, 0), Q.make_y_rotation(90)), eye="cube2", object="cube2")
    assert is_red(at(render(rclient, back), pixel_of(back, (-1, 0, 0))))


# ------------------------------------------------------------ the arcball

def arcball_fraction(img, centre_px, radius_px, lo, hi) -> float:
    """Share of arcball-coloured pixels among those at distance in [lo, hi] * radius from the centre."""
    rows, cols = np.mgrid[0:img.shape[0], 0:img.shape[1]]
    d = np.hypot(cols - centre_px[0], rows - centre_px[1]) / radius_px
    mask = (d >= lo) & (d <= hi)
    if not mask.any():
        return 0.0
    return float(np.mean([is_arcball(p) for p in img[mask]]))


def test_arcball_is_drawn_where_the_course_draws_it(rclient):
    radius = 0.25 * min(W, H)
    cases = {
        # a cube moved from the sky: around the cube
        "object": (state_dict(), (-1, 0, 0)),
        # the sky orbiting the world (world-sky): around the world origin
        "world": (state_dict(object="sky"), (0, 0, 0)),
    }
    for name, (state, centre) in cases.items():
        assert S.arcball_center(S.state_from_dict(state)) == pytest.approx(centre)
        img = render(rclient, state)
        px = pixel_of(state, centre)
        inside = arcball_fraction(img, px, radius, 0.0, 0.97)
        # (perspective stretches an off-centre sphere's outline by up to ~17% here)
        outside = arcball_fraction(img, px, radius, 1.25, 3.0)
        assert inside > 0.08, name  # wireframe lines across the disc
        assert outside == 0.0, name  # nothing beyond its outline


def test_arcball_radius_is_the_arcball_scale_times_a_quarter_of_the_window(rclient):
    # seen from further away, the ball's world radius grows, its screen radius stays 0.25 min(w, h)
    state = state_dict(sky=rbt_dict((0, 0.25, 9)))
    core = S.state_from_dict(state)
    z = rbt.apply(rbt.inverse(core.sky), (-1.0, 0.0, 0.0, 1.0))[2]
    assert S.arcball_radius(core, W, H) == pytest.approx(screen_to_eye_scale(z, 60, H) * 0.25 * H)
    img = render(rclient, state)
    px = pixel_of(state, (-1, 0, 0))
    assert arcball_fraction(img, px, 0.25 * H, 0.85, 0.99) > 0.05
    assert arcball_fraction(img, px, 0.25 * H, 1.12, 3.0) == 0.0


def test_a_kept_arcball_scale_keeps_the_balls_world_size(rclient):
    # the course keeps the scale a z-drag started with: twice the scale, twice the screen radius
    svc = rclient.app.state.renderer
    state = S.default_state()
    z = rbt.apply(rbt.inverse(state.sky), (-1.0, 0.0, 0.0, 1.0))[2]
    scale = 2 * screen_to_eye_scale(z, 60, H)
    raw = rclient.portal.call(lambda: svc.render(state, W, H, fmt="rgb", arcball_scale=scale))
    img = np.frombuffer(raw, np.uint8).reshape(H, W, 3)
    px = pixel_of(state_dict(), (-1, 0, 0))
    assert arcball_fraction(img, px, 0.5 * H, 1.4, 3.0) == 0.0  # (a big ball: more perspective)
    assert arcball_fraction(img, px, 0.25 * H, 1.25, 1.7) > 0.02  # beyond the usual ball


@pytest.mark.parametrize("changes", [
    {"arcball": False},                                   # switched off
    {"object": "cube1", "eye": "cube1"},                  # ego motion: no arcball
    {"object": "sky", "sky_frame": "sky-sky"},            # the sky in ego motion
    {"object": "sky", "eye": "cube1"},                    # the sky cannot be moved from a cube
    {"cube1": {"t": [-1, 0, 6], "r": [1, 0, 0, 0]}},      # the centre behind the eye
])
def test_no_arcball_where_the_course_has_none(rclient, changes):
    state = state_dict(**changes)
    assert S.arcball_center(S.state_from_dict(state)) is None
    img = render(rclient, state)
    assert not any(is_arcball(p) for p in img.reshape(-1, 3))


# ------------------------------------------------------------ interpolation panels

def panel_pixels(img, n_panels, clear):
    """Per panel: how many pixels (below the label) differ from the background."""
    h, w, _ = img.shape
    pw = w // n_panels
    below = img[h // 4:]
    return [int(np.sum(np.any(below[:, i * pw:(i + 1) * pw] != clear, axis=-1))) for i in range(n_panels)]


def test_matrix_lerp_halfway_to_a_half_turn_collapses(rclient):
    body = {"r0": [1, 0, 0, 0], "r1": list(Q.make_z_rotation(180)), "alpha": 0.5,
            "methods": ["matrix_lerp", "slerp", "lerp", "euler_xyz"], "width": 480, "height": 160}
    reply = rclient.post("/api/v1/render/interpolation", json=body)
    assert reply.status_code == 200 and reply.headers["content-type"] == "image/png"
    img = np.asarray(Image.open(io.BytesIO(reply.content)).convert("RGB"))
    assert img.shape == (160, 480, 3)
    from quatlab.render.drawlist import PANEL_CLEAR_COLOUR
    clear = np.array([round(c * 255) for c in PANEL_CLEAR_COLOUR])
    lerp_m, slerp, lerp, euler = panel_pixels(img, 4, clear)
    assert slerp > 1500 and lerp > 1500 and euler > 1500
    assert 0 < lerp_m < 0.1 * slerp  # a segment (det 0), drawn, not repaired
    assert abs(slerp - lerp) < 0.02 * slerp  # same path: at 0.5 the very same rotation


def test_matrix_lerp_squash_is_visible_between_nearby_rotations(rclient):
    body = {"r0": [1, 0, 0, 0], "r1": list(Q.make_z_rotation(120)), "alpha": 0.5,
            "methods": ["matrix_lerp", "slerp"], "width": 240, "height": 120}
    img = np.asarray(Image.open(io.BytesIO(
        rclient.post("/api/v1/render/interpolation", json=body).content)).convert("RGB"))
    from quatlab.render.drawlist import PANEL_CLEAR_COLOUR
    clear = np.array([round(c * 255) for c in PANEL_CLEAR_COLOUR])
    squashed, rigid = panel_pixels(img, 2, clear)
    assert 0.2 * rigid < squashed < 0.8 * rigid  # det = cos^2(60) = 0.25 in the xy-plane


@pytest.mark.parametrize("body, status", [
    ({"r0": [1, 0, 0, 0], "r1": [0, 0, 0, 2], "alpha": 0.5, "methods": ["slerp"]}, 422),  # not unit
    ({"r0": [1, 0, 0, 0], "r1": [0, 0, 0, 1], "alpha": 0.5, "methods": ["bogus"]}, 422),
    ({"r0": [1, 0, 0, 0], "r1": [0, 0, 0, 1], "alpha": 0.5, "methods": []}, 422),
    ({"r0": [1, 0, 0], "r1": [0, 0, 0, 1], "alpha": 0.5, "methods": ["slerp"]}, 422),
    ({"r0": [1, 0, 0, 0], "r1": [0, 0, 0, 1], "alpha": 0.5, "methods": ["slerp"] * 8, "width": 100}, 422),
    ({"r0": [1, 0, 0, 0], "r1": [0, 0, 0, 1], "alpha": 0.5, "methods": ["slerp"], "width": 4096}, 413),
    ({"r0": [1, 0, 0, 0], "r1": [0, 0, 0, 1], "alpha": 0.5, "methods": ["slerp"], "format": "jpeg"}, 200),
])
def test_interpolation_input_checks(rclient, body, status):
    reply = rclient.post("/api/v1/render/interpolation", json={"width": 200, "height": 80, **body})
    assert reply.status_code == status, reply.text


# ------------------------------------------------------------ concurrency and fairness

def test_sixteen_concurrent_renders_are_all_correct():
    app = create_app(Settings())
    need("egl")
    assert app.state.renderer.available, f"EGL is installed, yet rendering is unavailable: {app.state.renderer.reason}"
    states = [state_dict(arcball=False, cube2=rbt_dict((0.3 + 0.15 * i, 0.8 * math.sin(i), -0.25 * i)))
              for i in range(16)]

    async def main():
        transport = httpx.ASGITransport(app=app)
        async with httpx.AsyncClient(transport=transport, base_url="http://testserver") as c:
            replies = await asyncio.gather(*(c.post("/api/v1/render", json={"state": s, "width": 96, "height": 72})
                                             for s in states))
            alone = [await c.post("/api/v1/render", json={"state": s, "width": 96, "height": 72}) for s in states]
        await app.state.renderer.close()
        return replies, alone

    replies, alone = run_async(main())
    for state, reply, single in zip(states, replies, alone):
        assert reply.status_code == 200
        assert reply.content == single.content  # no mix-up between concurrent jobs
        img = np.asarray(Image.open(io.BytesIO(reply.content)).convert("RGB"))
        assert is_blue(at(img, pixel_of(state, state["cube2"]["t"], 96, 72)))


def test_full_queue_answers_503_with_retry_after(egl):
    app = create_app(Settings(render_queue=1))
    body = {"state": state_dict(), "width": 256, "height": 256}

    async def main():
        async with httpx.AsyncClient(transport=httpx.ASGITransport(app=app), base_url="http://t") as c:
            replies = await asyncio.gather(*(c.post("/api/v1/render", json=body) for _ in range(10)))
        await app.state.renderer.close()
        return replies

    replies = run_async(main())
    busy = [r for r in replies if r.status_code == 503]
    ok = [r for r in replies if r.status_code == 200]
    assert busy and ok and len(busy) + len(ok) == 10
    assert all(int(r.headers["retry-after"]) >= 1 for r in busy)
    assert all(Image.open(io.BytesIO(r.content)).size == (256, 256) for r in ok)


@pytest.mark.parametrize("busy, backlog, n", [
    ("dragger", None, 4),                            # a live view dragging: its whole backlog
    (("http", "10.0.0.7"), "http", 12),              # a script firing a dozen HTTP renders
])
def test_a_busy_client_does_not_starve_another(egl, busy, backlog, n):
    """A client with many frames queued, then one frame from another: the other's frame is
    drawn second, not last (the GL thread starts by opening its context, so all are queued).
    The frames are of one quantum each (640x480, no MSAA): smaller ones would share a turn."""
    from quatlab.render.service import HTTP_BACKLOG

    svc = RenderService(Settings())
    limit = HTTP_BACKLOG if backlog == "http" else None
    done = []

    async def one(client, tag, state, limit=None):
        await svc.render(state, 640, 480, fmt="jpeg", msaa=False, client=client, backlog=limit)
        done.append(tag)

    async def main():
        try:
            s = S.default_state()
            await asyncio.gather(*(one(busy, f"b{i}", s, limit) for i in range(n)), one("viewer", "v", s))
        finally:
            await svc.close()

    run_async(main())
    assert sorted(done) == sorted([f"b{i}" for i in range(n)] + ["v"])
    assert done.index("v") <= 1


def test_fair_queue_takes_clients_in_turn():
    q = FairQueue(capacity=10, per_client=3)
    for i in range(3):
        q.put("dragger", f"d{i}")
    q.put("viewer", "v0")
    q.put("grader", "g0")
    with pytest.raises(RenderBusy):
        q.put("dragger", "d3")  # its own backlog is full; the others are not affected
    q.put("viewer", "v1")
    order = [q.get(0.1) for _ in range(6)]
    assert order == ["d0", "v0", "g0", "d1", "v1", "d2"]
    assert q.get(0.01) is None
    for i in range(5):  # a larger backlog for one put (the HTTP routes' per-host one)
        q.put("host", i, backlog_limit=5)
    with pytest.raises(RenderBusy):
        q.put("host", 5, backlog_limit=5)


class _Costly:
    def __init__(self, tag, cost):
        self.tag, self.cost = tag, cost


def test_fair_queue_shares_by_cost_not_by_jobs():
    """Deficit round robin: a client of huge stills and one of small frames, both always
    waiting, get about the same pixels, not the same number of jobs."""
    q = FairQueue(capacity=1000, per_client=500, quantum=100)
    for i in range(20):
        q.put("stills", _Costly("s", 1000))  # ten quanta each
    for i in range(400):
        q.put("dragger", _Costly("d", 50))
    spent = {"s": 0, "d": 0}
    for _ in range(200):
        job = q.get(0.1)
        spent[job.tag] += job.cost
    assert 0.8 < spent["s"] / spent["d"] < 1.25, spent
    # the small client is never kept waiting more than one big job's worth of turns
    q = FairQueue(capacity=10, per_client=5, quantum=100)
    q.put("stills", _Costly("s", 1000))
    q.put("stills", _Costly("s", 1000))
    q.put("dragger", _Costly("d", 50))
    assert q.get(0.1).tag == "d"


def test_fair_queue_is_bounded():
    q = FairQueue(capacity=3, per_client=3)
    for client in "abc":
        q.put(client, client)
    with pytest.raises(RenderBusy) as exc:
        q.put("d", "d")
    assert exc.value.retry_after >= 1


# ------------------------------------------------------------ failure: no EGL, a lost context, a hang

def test_without_egl_the_server_serves_math_and_render_says_what_to_install(monkeypatch, caplog):
    def no_egl(self):
        raise OSError("libEGL.so.1: cannot open shared object file")

    monkeypatch.setattr(RenderService, "_open", no_egl)
    app = create_app(Settings())
    with TestClient(app) as c:
        assert app.state.renderer.available is False
        for _ in range(2):
            reply = c.post("/api/v1/render", json={"state": state_dict(), "width": 64, "height": 64})
            assert reply.status_code == 503
            assert "libegl1 libegl-mesa0 libgl1-mesa-dri" in reply.json()["install"]
            assert "EGL" in reply.json()["detail"][0]["msg"]
        assert c.get("/openapi.json").status_code == 200
        math_reply = c.post("/api/v1/quat/multiply", json={"a": [1, 0, 0, 0], "b": [0, 1, 0, 0]})
        assert math_reply.status_code in (200, 404)  # 404 only while the math router is not there
    assert sum("rendering unavailable" in r.getMessage() for r in caplog.records) == 1  # logged once


_NO_EGL_SCRIPT = """
import json
from fastapi.testclient import TestClient
from quatlab.app import create_app
from quat_core import scene as S
with TestClient(create_app()) as c:
    body = {"state": S.state_to_dict(S.default_state()), "width": 32, "height": 32}
    r = c.post("/api/v1/render", json=body)
    m = c.post("/api/v1/quat/multiply", json={"a": [1, 0, 0, 0], "b": [0, 1, 0, 0]})
    print(json.dumps({"render": [r.status_code, r.json()], "math": [m.status_code, m.json()]}))
"""


def test_a_process_whose_egl_finds_no_device_still_serves_math():
    """A real EGL failure, not a simulated one: glvnd pointed at no vendor library."""
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    env = {**os.environ, "__EGL_VENDOR_LIBRARY_FILENAMES": "/nonexistent/egl_vendor.json"}
    out = subprocess.run([sys.executable, "-c", _NO_EGL_SCRIPT], env=env, capture_output=True, text=True,
                         timeout=60, cwd=Path(__file__).resolve().parents[1])
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout.strip().splitlines()[-1])
    status, body = result["render"]
    assert status == 503 and "EGL" in body["detail"][0]["msg"]
    assert body["install"] == "apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri"
    assert result["math"] == [200, {"result": [0.0, 1.0, 0.0, 0.0]}]
    assert out.stderr.count("rendering unavailable") == 1  # logged once


def fail_first_render(monkeypatch, error: BaseException) -> dict:
    """GLRenderer.render raises ``error`` on its first call and renders from then on;
    the returned ``{"n": calls}`` counts the calls."""
    from quatlab.render.gl import GLRenderer

    real = GLRenderer.render
    calls = {"n": 0}

    def render(self, frame, buffer, msaa=True):
        calls["n"] += 1
        if calls["n"] == 1:
            raise error
        return real(self, frame, buffer, msaa)

    monkeypatch.setattr(GLRenderer, "render", render)
    return calls


def test_a_failed_render_resets_the_context_and_the_next_one_works(monkeypatch):
    calls = fail_first_render(monkeypatch, RuntimeError("context lost"))
    svc = RenderService(Settings())
    need("egl")
    assert svc.available, f"EGL is installed, yet rendering is unavailable: {svc.reason}"
    state = S.default_state()

    async def main():
        try:
            with pytest.raises(RenderUnavailable):
                await svc.render(state, 32, 32)
            return await svc.render(state, 32, 32, fmt="rgb")
        finally:
            await svc.close()

    data = run_async(main())
    assert len(data) == 32 * 32 * 3 and calls["n"] == 2


def test_a_dead_render_thread_is_replaced(monkeypatch):
    import time

    # SystemExit is not an Exception: the render thread itself ends.
    fail_first_render(monkeypatch, SystemExit("the thread goes down"))
    svc = RenderService(Settings())
    need("egl")
    assert svc.available, f"EGL is installed, yet rendering is unavailable: {svc.reason}"
    first_thread = svc._thread

    async def main():
        try:
            t0 = time.monotonic()
            with pytest.raises(RenderUnavailable, match="thread died"):
                await svc.render(S.default_state(), 32, 32)
            assert time.monotonic() - t0 < 5  # failed at once, not by the timeout
            first_thread.join(5)
            return await svc.render(S.default_state(), 32, 32, fmt="rgb")
        finally:
            await svc.close()

    assert len(run_async(main())) == 32 * 32 * 3
    assert svc._thread is not first_thread


def test_a_hung_renderer_times_out_instead_of_hanging(monkeypatch):
    import time

    from quatlab.render.gl import GLRenderer

    monkeypatch.setattr(GLRenderer, "render", lambda self, frame, buffer, msaa=True: time.sleep(0.6))
    svc = RenderService(Settings())
    need("egl")
    assert svc.available, f"EGL is installed, yet rendering is unavailable: {svc.reason}"
    svc.timeout_s = 0.1

    async def main():
        t0 = time.monotonic()
        try:
            with pytest.raises(RenderUnavailable, match="did not answer"):
                await svc.render(S.default_state(), 32, 32)
            return time.monotonic() - t0
        finally:
            await svc.close()

    assert run_async(main()) < 0.5


def test_the_service_is_cheap_until_used():
    svc = RenderService(Settings())
    assert svc._thread is None and svc.reason is None
    run_async(svc.close())
    assert svc._thread is None  # closing an unused service starts nothing either


def test_a_closed_service_starts_again_on_the_next_render():
    svc = RenderService(Settings())
    need("egl")
    assert svc.available, f"EGL is installed, yet rendering is unavailable: {svc.reason}"

    async def main():
        first = await svc.render(S.default_state(), 24, 24, fmt="rgb")
        await svc.close()
        assert svc._thread is None
        again = await svc.render(S.default_state(), 24, 24, fmt="rgb")
        await svc.close()
        return first, again

    first, again = run_async(main())
    assert first == again


@pytest.mark.parametrize("width, height", [(16, 16), (17, 5), (301, 2), (1001, 500), (250_000, 2)])
def test_png_writer_gives_back_the_pixels_of_any_size(width, height):
    """encode.png_bytes writes PNG itself (filter "none", one zlib stream; from
    PNG_SPLIT_PIXELS on, deflated in two halves at once): Pillow, an independent decoder,
    reads back exactly the pixels, top row first, alpha dropped; the same pixels give the
    same bytes."""
    from quatlab.render import encode

    gl_rows = np.random.default_rng(width).integers(0, 256, (height, width, 4), dtype=np.uint8)
    data = encode.encode(gl_rows.tobytes(), width, height, "png")
    decoded = Image.open(io.BytesIO(data))
    assert decoded.mode == "RGB" and decoded.size == (width, height)
    assert (np.asarray(decoded) == gl_rows[::-1, :, :3]).all()  # GL's rows are bottom-up
    assert encode.encode(gl_rows.tobytes(), width, height, "png") == data
    rgb = np.ascontiguousarray(gl_rows[::-1, :, :3])  # the labelled frames' path: a Pillow image
    assert encode.encode_image(Image.fromarray(rgb), "png") == data


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=300), st.binary(max_size=300))
def test_adler32_combine_is_the_checksum_of_the_two_parts_together(first, second):
    """The zlib trailer of a PNG deflated in two halves: zlib's own adler32 is the oracle."""
    from quatlab.render.encode import adler32_combine

    assert adler32_combine(zlib.adler32(first), zlib.adler32(second), len(second)) == zlib.adler32(first + second)


def test_adler32_combine_holds_for_parts_longer_than_its_modulus():
    from quatlab.render.encode import adler32_combine

    a, b = bytes(range(256)) * 300, b"\xff" * 200_003
    assert adler32_combine(zlib.adler32(a), zlib.adler32(b), len(b)) == zlib.adler32(a + b)

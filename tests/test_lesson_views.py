"""POST /render/lesson (server/render/lesson_views.py): the lessons' pictures, real HTTP, real EGL.

The geometry is checked against quat_core: each lesson cube's modelview is
E⁻¹ O with O the RBT of its (t, r). The pixels: an orange arrow and arc where
an axis and angle are given, dark wire keyframes, different pictures for
different rotations; the cost is bounded before anything is drawn.
"""

from __future__ import annotations

import io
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

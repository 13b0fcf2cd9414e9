"""The Hello World 3D scene: modes, keys, drags, and the JSON state."""

from __future__ import annotations

import copy
import json
import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quat_core import motion as Mo
from quat_core import projection as P
from quat_core import quat as Q
from quat_core import rbt as R
from quat_core import scene as S
from quat_core.errors import NonFiniteError, NotUnitError, OutOfRangeError, QuatError, ShapeError
from tests.quat_strategies import units, vec3

W, H = 640, 480
names = st.sampled_from(S.FRAMES)
rbts = st.builds(R.RigTForm, vec3, units)
states = st.builds(S.SceneState, sky=rbts, cube1=rbts, cube2=rbts, eye=names, object=names,
                   sky_frame=st.sampled_from(S.SKY_FRAMES), arcball=st.booleans())


def test_default_state_is_the_courses_opening_scene():
    s = S.default_state()
    assert s == S.SceneState()
    assert s.sky == R.RigTForm((0.0, 0.25, 4.0), Q.IDENTITY)
    assert s.cube1.t == (-1.0, 0.0, 0.0) and s.cube2.t == (1.0, 0.0, 0.0)
    assert (s.eye, s.sky_frame, s.arcball, s.version) == ("sky", "world-sky", True, 1)
    # Both cubes are in front of the sky camera, looking down -z.
    for cube in (s.cube1, s.cube2):
        assert R.apply(R.inverse(s.sky), (*cube.t, 1.0))[2] < 0


# ---------------------------------------------------------------- modes

# The contract's rule, one line per case: (object, eye, sky_frame) -> mode.
def contract_mode(obj, eye, sky_frame):
    if obj != "sky" and obj != eye:
        return "arcball_on_object"
    if obj == eye == "sky":
        return "arcball_on_world" if sky_frame == "world-sky" else "ego"
    if obj == eye:
        return "ego"
    return None  # the sky while the eye is a cube


@pytest.mark.parametrize("obj", S.FRAMES)
@pytest.mark.parametrize("eye", S.FRAMES)
@pytest.mark.parametrize("sky_frame", S.SKY_FRAMES)
def test_drag_mode_is_chosen_as_the_course_does(obj, eye, sky_frame):
    s = replace(S.default_state(), object=obj, eye=eye, sky_frame=sky_frame)
    assert S.drag_mode(s) == contract_mode(obj, eye, sky_frame)


def test_arcball_center_is_the_object_or_world_origin_when_in_front():
    s = S.default_state()
    assert S.arcball_center(s) == s.cube1.t
    assert S.arcball_center(replace(s, object="sky")) == (0.0, 0.0, 0.0)
    assert S.arcball_center(replace(s, arcball=False)) is None
    assert S.arcball_center(replace(s, object="sky", sky_frame="sky-sky")) is None  # ego
    behind = replace(s, cube1=R.RigTForm((0.0, 0.0, 9.0), Q.IDENTITY))
    assert S.arcball_center(behind) is None
    assert S.arcball_center(replace(s, eye="cube1")) is None  # ego motion of cube 1


def test_arcball_radius_makes_the_drawn_sphere_cover_the_grab_disc():
    s = S.default_state()
    r_world = S.arcball_radius(s, W, H)
    c_eye = np.array(s.cube1.t) - np.array(s.sky.t)  # the sky camera is unrotated
    proj = P.make_projection(P.course_fovy(W, H), W / H)
    c = P.screen_space_coord(c_eye, proj, W, H)
    edge = P.screen_space_coord(c_eye + [r_world, 0, 0], proj, W, H)
    assert edge[0] - c[0] == pytest.approx(0.25 * min(W, H))
    assert S.arcball_radius(replace(s, arcball=False), W, H) is None


@pytest.mark.parametrize("changes, text", [
    (dict(object="sky", arcball=False), "Editing sky eye w.r.t. world-sky frame"),
    (dict(object="sky"), "Editing sky eye w.r.t. world-sky frame (arcball)"),
    (dict(), "Editing cube 1 w.r.t. sky eye (arcball)"),
    (dict(object="cube2", arcball=False), "Editing cube 2 w.r.t. sky eye"),
    (dict(object="sky", sky_frame="sky-sky"), "Editing sky eye w.r.t. sky-sky frame (ego motion)"),
    (dict(object="cube2", eye="cube2"), "Editing cube 2 eye w.r.t. itself (ego motion)"),
    # Cube 1 looks down -z from x = -1: cube 2, at z = 0, is level with it, not in front.
    (dict(object="cube2", eye="cube1"), "Editing cube 2 w.r.t. cube 1 eye"),
    (dict(object="cube2", eye="cube1", cube1=R.RigTForm((1.0, 0.0, 3.0), Q.IDENTITY)),
     "Editing cube 2 w.r.t. cube 1 eye (arcball)"),
])
def test_describe_says_what_a_drag_will_do(changes, text):
    assert S.describe(replace(S.default_state(), **changes)) == text


def test_describe_explains_a_refused_sky_move():
    text = S.describe(replace(S.default_state(), object="sky", eye="cube2"))
    assert "cube 2" in text and "press v" in text


# ---------------------------------------------------------------- keys

@pytest.mark.parametrize("k, field", [("v", "eye"), ("o", "object")])
def test_keys_v_and_o_cycle_sky_cube1_cube2(k, field):
    s = replace(S.default_state(), **{field: "sky"})
    seen = []
    for _ in range(3):
        s, message = S.key(s, k)
        seen.append(getattr(s, field))
        assert message.endswith(S.describe(s))
    assert seen == ["cube1", "cube2", "sky"]


def test_key_m_toggles_the_sky_frame_and_a_the_arcball():
    s0 = S.default_state()
    s1, msg = S.key(s0, "m")
    assert s1.sky_frame == "sky-sky" and "sky-sky" in msg
    assert S.key(s1, "m")[0] == s0
    s2, msg = S.key(s0, "a")
    assert s2.arcball is False and "off" in msg
    assert S.key(s2, "a")[0] == s0


def test_keys_change_nothing_else():
    s = S.default_state()
    for k in "voma":
        new, _ = S.key(s, k)
        assert (new.sky, new.cube1, new.cube2) == (s.sky, s.cube1, s.cube2)


@pytest.mark.parametrize("k", ["x", "V", "", "vv", None])
def test_unknown_keys_are_refused_with_the_list_of_keys(k):
    with pytest.raises(OutOfRangeError, match="the keys are"):
        S.key(S.default_state(), k)


# ---------------------------------------------------------------- drags

@settings(max_examples=30)
@given(states, st.sampled_from(Mo.BUTTONS), st.tuples(st.floats(0, W), st.floats(0, H)),
       st.tuples(st.floats(0, W), st.floats(0, H)))
def test_drag_moves_only_the_object_by_the_modes_motion(s, button, p0, p1):
    mode = S.drag_mode(s)
    out = S.drag(s, W, H, button, p0, p1)
    if mode is None:
        assert out.state == s and out.motion is None
        return
    eye, obj = S.frame(s, s.eye), S.frame(s, s.object)
    expected = Mo.motion(W, H, eye, obj, mode, button, p0, p1, arcball=s.arcball)
    assert out.motion == expected
    assert S.frame(out.state, s.object) == expected.result
    for name in S.FRAMES:
        if name != s.object:
            assert S.frame(out.state, name) == S.frame(s, name)
    assert replace(out.state, **{s.object: obj}) == s  # modes and names untouched


def test_refused_sky_move_leaves_the_state_and_says_what_to_do():
    s = replace(S.default_state(), object="sky", eye="cube1")
    out = S.drag(s, W, H, "left", (10, 10), (200, 100))
    assert out.state == s and out.motion is None
    assert "cube 1" in out.message and "press v" in out.message


def test_dragging_cube1_from_the_sky_turns_it_about_its_own_centre():
    s = S.default_state()
    out = S.drag(s, W, H, "left", (100, 200), (180, 150))
    assert out.state.cube1.t == pytest.approx(s.cube1.t)
    assert not np.allclose(out.state.cube1.r, s.cube1.r)
    assert out.message == "Editing cube 1 w.r.t. sky eye (arcball)"


def test_sky_sky_drag_is_ego_motion_with_the_translation_scale_given():
    s = replace(S.default_state(), object="sky", sky_frame="sky-sky")
    out = S.drag(s, W, H, "right", (10, 10), (20, 10), translation_scale=0.02)
    assert out.motion.arcball is None
    assert out.state.sky.t == pytest.approx((0.2, 0.25, 4.0))  # the eye moves right


def test_drag_uses_the_field_of_view_it_is_given():
    # A narrower view magnifies: fewer eye units per pixel at the cube's depth.
    s = S.default_state()
    wide = S.drag(s, W, H, "right", (0, 0), (10, 0))
    narrow = S.drag(s, W, H, "right", (0, 0), (10, 0), fovy_deg=30.0)
    ratio = math.tan(math.radians(15)) / math.tan(math.radians(30))
    assert narrow.motion.translation_scale == pytest.approx(wide.motion.translation_scale * ratio)


def test_drag_refuses_bad_buttons_and_viewports():
    with pytest.raises(OutOfRangeError):
        S.drag(S.default_state(), W, H, "both", (0, 0), (1, 1))
    with pytest.raises(OutOfRangeError):
        S.drag(S.default_state(), 0, H, "left", (0, 0), (1, 1))


# ---------------------------------------------------------------- JSON state

@settings(max_examples=50)
@given(states)
def test_state_dict_round_trips_through_json(s):
    d = json.loads(json.dumps(S.state_to_dict(s)))
    assert S.state_from_dict(d) == s


def test_state_dict_is_the_contracts_object():
    d = S.state_to_dict(S.default_state())
    assert d == {"version": 1,
                 "sky": {"t": [0.0, 0.25, 4.0], "r": [1.0, 0.0, 0.0, 0.0]},
                 "cube1": {"t": [-1.0, 0.0, 0.0], "r": [1.0, 0.0, 0.0, 0.0]},
                 "cube2": {"t": [1.0, 0.0, 0.0], "r": [1.0, 0.0, 0.0, 0.0]},
                 "eye": "sky", "object": "cube1", "sky_frame": "world-sky", "arcball": True}


def test_missing_arcball_defaults_to_on():
    d = S.state_to_dict(replace(S.default_state(), arcball=False))
    del d["arcball"]
    assert S.state_from_dict(d).arcball is True


def _bad(mutate):
    d = S.state_to_dict(S.default_state())
    mutate(d)
    return d


@pytest.mark.parametrize("mutate, error, match", [
    (lambda d: d.pop("sky"), ShapeError, "missing"),
    (lambda d: d.pop("version"), ShapeError, "missing"),
    (lambda d: d.update(version=2), OutOfRangeError, "version"),
    (lambda d: d.update(version=True), OutOfRangeError, "version"),
    (lambda d: d.update(extra=1), OutOfRangeError, "unknown fields"),
    (lambda d: d.update(eye="cube3"), OutOfRangeError, "state.eye"),
    (lambda d: d.update(object=1), OutOfRangeError, "state.object"),
    (lambda d: d.update(sky_frame="world"), OutOfRangeError, "state.sky_frame"),
    (lambda d: d.update(arcball="yes"), ShapeError, "arcball"),
    (lambda d: d["cube1"].update(r=[2.0, 0.0, 0.0, 0.0]), NotUnitError, "cube1.r"),
    (lambda d: d["cube1"].update(r=[1.0, 0.0, 0.0]), ShapeError, "cube1.r"),
    (lambda d: d["cube2"].update(t=[0.0, math.nan, 0.0]), NonFiniteError, "cube2.t"),
    (lambda d: d["cube2"].update(t=["0", 0, 0]), ShapeError, "cube2.t"),
    (lambda d: d["cube2"].pop("t"), ShapeError, "cube2"),
    (lambda d: d["sky"].update(s=1), ShapeError, "sky"),
    (lambda d: d.update(sky=[[0, 0, 0], [1, 0, 0, 0]]), ShapeError, "sky"),
])
def test_bad_states_are_refused_with_a_message(mutate, error, match):
    with pytest.raises(error, match=match) as info:
        S.state_from_dict(_bad(mutate))
    assert isinstance(info.value, QuatError)


def test_state_from_dict_does_not_modify_its_input():
    d = S.state_to_dict(S.default_state())
    before = copy.deepcopy(d)
    S.state_from_dict(d)
    assert d == before


def test_state_from_dict_refuses_a_non_object():
    with pytest.raises(ShapeError):
        S.state_from_dict([1, 2, 3])


def test_frame_refuses_unknown_names():
    with pytest.raises(OutOfRangeError):
        S.frame(S.default_state(), "cube3")


@pytest.mark.parametrize("module", ["projection", "arcball", "motion", "scene"])
def test_docstring_examples_are_true(module):
    import doctest
    import importlib

    result = doctest.testmod(importlib.import_module(f"quat_core.{module}"))
    assert result.attempted > 0 and result.failed == 0

"""Big and tiny numbers: quat_core scales before it squares.

A finite input of any magnitude gets the right answer (``normalize([1e155, 0, 0, 0])``
is ``[1, 0, 0, 0]``), or an ``OutOfRangeError`` where the answer itself is beyond
double precision; never an inf, a NaN or a wrong number (shared/API.md, "Big
numbers"). The oracle is exact rational arithmetic (``fractions.Fraction``) on the
very doubles given, so no rounding of the test's own hides an error.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from fastapi.testclient import TestClient
from hypothesis import given, settings
from hypothesis import strategies as st

from quat_core import euler as E
from quat_core import interpolation as I
from quat_core import quat as Q
from quat_core import rbt as R
from quat_core.errors import OutOfRangeError, QuatError, ZeroNormError
from quatlab.app import create_app
from quatlab.settings import Settings

from .quat_strategies import close, quats, same_rotation, units, vec3

# quat_core squares first and scales only where that overflowed (formulas.norm, normalize):
# numpy warns of the overflow it then corrects. The answers are what these tests check.
pytestmark = pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")

#: A power of ten from 1e-300 to 1e300: how far the inputs are scaled.
exponent = st.integers(-300, 300)
huge_exponent = st.integers(155, 300)  # where w^2 + x^2 + ... overflows
FAST = settings(max_examples=150)


def exact_unit(v):
    """v / |v| from exact rational arithmetic on the given doubles (then rounded once)."""
    f = [Fraction(c) for c in v]
    m = max(abs(c) for c in f)
    s = [c / m for c in f]  # |s|_max = 1: its float norm is exact to rounding
    n = math.sqrt(float(sum(c * c for c in s)))
    return [float(c) / n for c in s]


def scaled(q, k):
    return tuple(c * 10.0 ** k for c in q)


# ---------------------------------------------------------------- the contract's examples

def test_the_contracts_examples():
    assert Q.normalize([1e155, 0, 0, 0]) == (1.0, 0.0, 0.0, 0.0)
    assert close(Q.normalize([0, 3e200, 4e200, 0]), [0, 0.6, 0.8, 0], 1e-15)
    assert close(Q.normalize(np.array([[1e155, 0, 0, 0], [0, 3e200, 4e200, 0]])),
                 [[1, 0, 0, 0], [0, 0.6, 0.8, 0]], 1e-15)


# ---------------------------------------------------------------- properties over magnitudes

@FAST
@given(quats, exponent)
def test_normalize_is_right_at_any_magnitude(q, k):
    s = scaled(q, k)
    if math.hypot(*s) <= Q.ZERO_NORM:
        with pytest.raises(ZeroNormError):
            Q.normalize(s)
        return
    assert close(Q.normalize(s), exact_unit(s), 1e-15)
    assert close(Q.normalize(np.array(s)), exact_unit(s), 1e-15)


@FAST
@given(quats, exponent)
def test_norm_is_right_at_any_magnitude(q, k):
    s = scaled(q, k)
    exact = math.sqrt(float(sum(Fraction(c) ** 2 for c in s) / Fraction(10.0 ** k) ** 2)) * 10.0 ** k
    assert Q.norm(s) == pytest.approx(exact, rel=1e-14)
    assert Q.norm(np.array([s, s])) == pytest.approx([exact, exact], rel=1e-14)


@FAST
@given(quats, huge_exponent)
def test_inverse_of_a_huge_quaternion_is_tiny_and_right(q, k):
    s = scaled(q, k)
    got = Q.inverse(s)
    n2 = sum(Fraction(c) ** 2 for c in s)
    exact = [float(Fraction(c) / n2) for c in (s[0], -s[1], -s[2], -s[3])]
    assert got == pytest.approx(exact, rel=1e-13, abs=1e-320)
    assert np.allclose(Q.inverse(np.array(s)), got, rtol=1e-15, atol=0)


@FAST
@given(quats, huge_exponent, st.sampled_from([0.0, 1.0]), vec3)
def test_a_huge_quaternion_rotates_as_its_unit_does(q, k, w, v):
    s = scaled(q, k)
    u = exact_unit(s)
    assert close(Q.to_matrix(s), Q.to_matrix(u), 1e-14)
    assert close(Q.apply(s, (*v, w)), Q.apply(u, (*v, w)), 1e-12)
    assert close(Q.to_matrix(np.array([s])), [Q.to_matrix(u)], 1e-14)


@FAST
@given(units, huge_exponent, vec3)
def test_a_huge_vector_is_rotated_without_overflow(q, k, v):
    big = tuple(c * 10.0 ** (k - 2) for c in v)  # up to 1e299: 2 q x v would overflow past ~1e307
    got = Q.apply(q, (*big, 0.0))
    want = Q.apply(q, (*v, 0.0))
    assert all(math.isfinite(c) for c in got)
    assert close(np.array(got[:3]) / 10.0 ** (k - 2), want[:3], 1e-12)


@FAST
@given(vec3.filter(lambda v: max(map(abs, v)) > 0.1), exponent, st.floats(-720, 720))
def test_an_axis_of_any_length_gives_the_same_rotation(axis, k, angle):
    big = scaled(axis, k)
    if math.hypot(*big) <= Q.ZERO_NORM:
        return
    assert close(Q.from_axis_angle(big, angle), Q.from_axis_angle(exact_unit(axis), angle), 1e-14)


@FAST
@given(units, units, st.floats(-1e308, 1e308))
def test_lerp_with_any_alpha_points_along_the_exact_blend(q0, q1, alpha):
    if sum(a * b for a, b in zip(q0, q1)) < 0:
        q1 = tuple(-c for c in q1)
    a, f0, f1 = Fraction(alpha), [Fraction(c) for c in q0], [Fraction(c) for c in q1]
    exact = [(1 - a) * u + a * v for u, v in zip(f0, f1)]
    m = max(abs(c) for c in exact)
    try:
        got = Q.lerp(q0, q1, alpha)
    except ZeroNormError:
        # only where the blend truly (nearly) vanishes, relative to alpha's size
        assert m <= 1e-8 * max(1, abs(a)) * 4
        return
    assert m > 0
    assert close(got, exact_unit([float(c / m) for c in exact]), 1e-9)
    assert close(Q.lerp(np.array([q0]), np.array([q1]), np.array([alpha]))[0], got, 1e-15)


@FAST
@given(units, units, st.floats(-1e308, 1e308), st.sampled_from(["power", "formula"]))
def test_slerp_with_any_alpha_is_a_rotation_or_out_of_range(q0, q1, alpha, method):
    try:
        got = Q.slerp(q0, q1, alpha, method)
    except OutOfRangeError:
        return
    assert all(math.isfinite(c) for c in got)
    assert Q.norm(got) == pytest.approx(1.0, abs=1e-8)
    arr = Q.slerp(np.array([q0]), np.array([q1]), alpha, method)[0]
    assert close(arr, got, 1e-8)  # numpy's sin and libm's may part in the last digits


@FAST
@given(st.lists(units, min_size=1, max_size=5), st.data(), exponent)
def test_blend_weights_of_any_size_give_the_same_blend(qs, data, k):
    ws = data.draw(st.lists(st.floats(0.5, 2.0), min_size=len(qs), max_size=len(qs)))
    base = Q.blend(qs, ws)
    big = [w * 10.0 ** k for w in ws]
    if k < -290:  # tiny weights make a tiny sum: zero_norm is the contract's answer there
        return
    try:
        got = Q.blend(qs, big)
    except ZeroNormError:
        assert k < -7
        return
    assert same_rotation(got, base, 1e-12)


@FAST
@given(units, huge_exponent)
def test_not_unit_messages_tell_the_norm_as_it_is(q, k):
    with pytest.raises(QuatError, match=r"norm is 1e\+\d+|norm is \d\.\d+e\+\d+"):
        Q.pow(scaled(q, k), 0.5)


@FAST
@given(units, units, st.floats(-1e308, 1e308))
def test_no_function_answers_inf_or_nan(q0, q1, alpha):
    calls = [
        lambda: E.euler_lerp(q0, q1, alpha),
        lambda: Q.pow(q0, alpha),
        lambda: R.interpolate(R.RigTForm((1e300, 0.0, 0.0), q0), R.RigTForm((-1e300, 0.0, 0.0), q1), alpha),
        lambda: I.interpolate(q0, q1, alpha, "matrix_lerp"),
        lambda: I.interpolate(q0, q1, alpha, "lerp"),
        lambda: I.interpolate(q0, q1, alpha, "euler_xyz"),
    ]
    for call in calls:
        try:
            out = call()
        except OutOfRangeError:
            continue
        flat = np.concatenate([np.ravel(np.asarray(x, dtype=float)) for x in _numbers(out)])
        assert np.isfinite(flat).all()


def _numbers(out):
    if isinstance(out, I.InterpolationResult):
        return [out.matrix, out.det, out.orthogonality_error] + ([out.quat] if out.quat else [])
    if isinstance(out, R.RigTForm):
        return [out.t, out.r]
    return [out]


def test_huge_turns_in_degrees_are_reduced_exactly():
    assert close(Q.make_z_rotation(1e300), Q.make_z_rotation(math.fmod(1e300, 720.0)), 1e-15)
    assert close(Q.make_x_rotation(720.0 * 2 ** 40 + 90), Q.make_x_rotation(90), 1e-15)
    assert close(E.from_euler_xyz(1e300, 0, 0), Q.make_x_rotation(math.fmod(1e300, 720.0)), 1e-15)


def test_overflowing_results_are_out_of_range_not_inf():
    with pytest.raises(OutOfRangeError):
        Q.multiply([1e200, 0, 0, 0], [1e200, 0, 0, 0])
    with pytest.raises(OutOfRangeError):
        Q.multiply(np.array([1e200, 0, 0, 0]), [1e200, 0, 0, 0])
    with pytest.raises(OutOfRangeError):
        R.apply(R.RigTForm((1e308, 0.0, 0.0)), [1e308, 0, 0, 1])
    with pytest.raises(OutOfRangeError):
        E.euler_lerp(Q.IDENTITY, Q.make_x_rotation(90), 1e308)


def test_integers_beyond_double_range_are_out_of_range():
    for bad in ([10 ** 400, 0, 0, 0], np.array([10 ** 400, 0, 0, 0], dtype=object)):
        with pytest.raises(OutOfRangeError, match="too large for a double"):
            Q.normalize(bad)
    with pytest.raises(OutOfRangeError):
        Q.pow(Q.IDENTITY, 10 ** 400)


# ---------------------------------------------------------------- over HTTP

@pytest.fixture(scope="module")
def api():
    with TestClient(create_app(Settings()), raise_server_exceptions=False) as c:
        yield c


@pytest.mark.parametrize("q, want", [
    ([1e155, 0, 0, 0], [1, 0, 0, 0]),
    ([0, 3e200, 4e200, 0], [0, 0.6, 0.8, 0]),
    ([0, 0, -1.7e308, 1.7e308], [0, 0, -math.sqrt(0.5), math.sqrt(0.5)]),
    ([1e-150, 1e-150, 0, 0], None),  # |q| <= 1e-8: zero_norm
])
def test_api_normalize_of_big_and_tiny_quaternions(api, q, want):
    r = api.post("/api/v1/quat/normalize", json={"q": q})
    if want is None:
        assert r.status_code == 422 and r.json()["detail"][0]["type"] == "zero_norm"
        return
    assert r.status_code == 200, r.text
    assert r.json()["result"] == pytest.approx(want, abs=1e-15)


def test_api_inverse_norm_and_matrix_of_a_huge_quaternion(api):
    r = api.post("/api/v1/quat/norm", json={"q": [0, 3e200, 4e200, 0]})
    assert r.status_code == 200 and r.json()["result"] == pytest.approx(5e200, rel=1e-15)
    r = api.post("/api/v1/quat/inverse", json={"q": [2e200, 0, 0, 0]})
    assert r.status_code == 200 and r.json()["result"] == pytest.approx([5e-201, 0, 0, 0], rel=1e-15)
    r = api.post("/api/v1/quat/to_matrix", json={"q": [0, 0, 0, 1e300]})
    assert r.status_code == 200
    assert r.json()["result"] == [[-1, 0, 0, 0], [0, -1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]

"""Golden images of the renderer: a few frames whose look is checked by eye once, then kept.

Each case is a name and a request body of ``POST /api/v1/render`` or
``/render/interpolation``. ``tests/test_render_golden.py`` renders every case
and compares it with ``<name>.png`` here by PSNR (peak signal-to-noise ratio):
a frame must stay within :data:`MIN_PSNR_DB` of its golden image. That
tolerates the last-bit differences of another Mesa or LLVM version on a
anti-aliased edge, but not a cube that moved or turned, a changed colour or a
missing arcball.

Regenerate them (after a deliberate change of the picture; look at them!) with
``make golden`` or ``python -m tests.golden.regenerate``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from quat_core import quat as Q
from quat_core import scene as S

DIR = Path(__file__).resolve().parent
#: The least PSNR a frame may have against its golden image (identical images: infinite).
MIN_PSNR_DB = 32.0


def _state(**changes) -> dict:
    d = S.state_to_dict(S.default_state())
    d.update(changes)
    return d


def _rbt(t, r=Q.IDENTITY) -> dict:
    return {"t": list(t), "r": list(r)}


#: name -> (endpoint, body)
CASES = {
    # the initial scene: both cubes, the arcball around cube 1
    "default_160x120": ("/render", {"state": _state(), "width": 160, "height": 120}),
    # a portrait window: the vertical field of view widens, the arcball stays round
    "portrait_90x160": ("/render", {"state": _state(), "width": 90, "height": 160}),
    # turned cubes, seen from the sky, arcball off
    "turned_cubes": ("/render", {"state": _state(
        cube1=_rbt((-1, 0.3, 0), Q.from_axis_angle((1, 1, 0), 35)),
        cube2=_rbt((1.2, -0.4, -0.5), Q.make_y_rotation(50)),
        arcball=False), "width": 160, "height": 120}),
    # the view from cube 1, turned to look at cube 2
    "eye_cube1": ("/render", {"state": _state(
        cube1=_rbt((-1, 0, 0), Q.make_y_rotation(-90)), eye="cube1", object="cube1"),
        "width": 160, "height": 120}),
    # the sky camera orbiting the world: the arcball around the world origin
    "arcball_on_world": ("/render", {"state": _state(object="sky"), "width": 160, "height": 120}),
    # the four interpolation methods halfway from the identity to a 180-degree turn about z
    "interpolation_half_turn": ("/render/interpolation", {
        "r0": [1, 0, 0, 0], "r1": list(Q.make_z_rotation(180)), "alpha": 0.5,
        "methods": ["matrix_lerp", "euler_xyz", "slerp", "lerp"], "width": 320, "height": 100}),
    # a sheared, shrunk cube (matrix lerp a third of the way through a 150-degree turn): its
    # shading depends on the normal matrix being the inverse transpose
    "interpolation_shear": ("/render/interpolation", {
        "r0": [1, 0, 0, 0], "r1": list(Q.from_axis_angle((1, 1, 0), 150)), "alpha": 0.35,
        "methods": ["matrix_lerp", "slerp"], "width": 200, "height": 120}),
}


def path(name: str) -> Path:
    return DIR / f"{name}.png"


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    """PSNR in dB of two same-shaped uint8 images (inf when equal)."""
    if a.shape != b.shape:
        return -math.inf
    mse = float(np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2))
    return math.inf if mse == 0 else 10.0 * math.log10(255.0 ** 2 / mse)

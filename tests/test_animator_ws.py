"""The live view's playback messages (docs/view-protocol.md, "Playback frames"), by a plain client.

A playback frame is a ``state`` message with ``"moving": true`` (drawn as a quick JPEG, a
still PNG once the frames stop) and, for the matrix lerp, ``"matrices"``: the cubes'
non-rigid object matrices, drawn instead of their RBTs until the scene changes otherwise.
"""

from __future__ import annotations

import io

import numpy as np
from PIL import Image

from quat_core import scene
from tests.test_view_ws import JPEG, PNG, view  # noqa: F401 - the fixture

STATE = {**scene.state_to_dict(scene.default_state()), "arcball": False}  # no ball in front of cube 1
# Cube 1 (at x = -1) flattened to a sheet in its x direction: what matrix lerp does halfway
# between a cube and its half turn about y.
FLAT = [[0.0, 0, 0, -1], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]


def pixels(image: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(image)).convert("RGB"), dtype=float)


def red(image: bytes) -> int:
    """How many pixels are cube 1's red."""
    p = pixels(image)
    return int(((p[..., 0] > 100) & (p[..., 1] < 60) & (p[..., 2] < 60)).sum())


def test_a_playback_frame_is_quick_then_still_and_draws_the_matrices(view):  # noqa: F811
    i = view.send(type="state", state=STATE)
    _, normal = view.until(lambda r, im: r["type"] == "state" and (r["input"] or 0) >= i and im is not None)
    i = view.send(type="state", state=STATE, moving=True, matrices={"cube1": FLAT})
    reply, quick = view.until(lambda r, im: r["type"] == "state" and (r["input"] or 0) >= i and im is not None)
    assert not reply["image"]["still"] and quick.startswith(JPEG)
    reply, still = view.until(lambda r, im: r["type"] == "state" and im is not None and r["image"]["still"])
    assert still.startswith(PNG)
    assert red(still) < red(normal) / 3  # the squashed cube shows (almost) no face to the camera
    # Any other change of the scene drops the override: cube 1 is whole again.
    i = view.send(type="key", key="m")
    _, back = view.until(lambda r, im: r["type"] == "state" and (r["input"] or 0) >= i and im is not None)
    assert abs(red(back) - red(normal)) < 0.05 * red(normal)


def test_bad_matrices_are_refused_and_the_connection_stays(view):  # noqa: F811
    for bad, words in ((["no"], "matrices must be an object"),
                       ({"sky": FLAT}, "keys among cube1, cube2"),
                       ({"cube1": [[1, 0, 0]]}, "4x4"),
                       ({"cube1": [[1e9, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}, "[-1e+06, 1e+06]"),
                       ({"cube1": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [1, 0, 0, 1]]}, "bottom row")):
        view.send(type="state", state=STATE, matrices=bad)
        reply, _ = view.until(lambda r, im: r["type"] == "error")
        assert words in reply["error"]["msg"], (bad, reply)
    view.send(type="state", state=STATE, moving="yes")
    reply, _ = view.until(lambda r, im: r["type"] == "error")
    assert "moving must be true or false" in reply["error"]["msg"]
    i = view.send(type="key", key="v")
    reply, _ = view.state_for(i)
    assert reply["state"]["eye"] == "cube1"

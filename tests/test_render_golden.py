"""Golden images: each case of ``tests/golden`` rendered again must match its PNG within
``MIN_PSNR_DB``. After a deliberate change of the picture, regenerate them with
``make golden`` (and look at them before committing)."""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

from tests import golden


def decode(data: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))


@pytest.mark.parametrize("name", sorted(golden.CASES))
def test_frame_matches_its_golden_image(rclient, name):
    endpoint, body = golden.CASES[name]
    stored = golden.path(name)
    assert stored.exists(), f"{stored} is missing: run `make golden`"
    reply = rclient.post("/api/v1" + endpoint, json=body)
    assert reply.status_code == 200, reply.text
    got, want = decode(reply.content), decode(stored.read_bytes())
    assert got.shape == want.shape
    score = golden.psnr(got, want)
    assert score >= golden.MIN_PSNR_DB, (
        f"{name}: PSNR {score:.1f} dB < {golden.MIN_PSNR_DB} dB against {stored}; if the change is "
        f"deliberate, run `make golden` and look at the new images")


def test_psnr_tolerance_catches_a_small_move(rclient):
    """The tolerance is not so loose that a cube nudged by 0.1 units would pass."""
    endpoint, body = golden.CASES["default_160x120"]
    moved = {**body, "state": {**body["state"], "cube2": {"t": [1.1, 0.0, 0.0], "r": [1, 0, 0, 0]}}}
    got = decode(rclient.post("/api/v1" + endpoint, json=moved).content)
    assert golden.psnr(got, decode(golden.path("default_160x120").read_bytes())) < golden.MIN_PSNR_DB


def test_psnr():
    a = np.zeros((4, 4, 3), np.uint8)
    b = a.copy()
    assert golden.psnr(a, b) == float("inf")
    b[0, 0, 0] = 255  # one channel of 48 off by 255: mse = 255^2/48
    assert golden.psnr(a, b) == pytest.approx(10 * np.log10(48))

"""Costs measured, not guessed (server/api/costs.py): every estimate within 2x of the CPU time
it estimates, on the inputs that cost most, and heavy work leaves the event loop by it."""

from __future__ import annotations

import json

import pytest

from bench.costs import costly_inputs, estimate_and_time
from quatlab import pool
from quatlab.api import costs

CASES = costly_inputs(quick=True)


@pytest.mark.parametrize("label, estimate, run", CASES, ids=[c[0] for c in CASES])
def test_an_estimate_is_within_2x_of_the_measured_time(label, estimate, run):
    guess, got = estimate_and_time(estimate, run)
    if not 0.5 <= guess / got <= 2:
        guess, got = estimate_and_time(estimate, run, rounds=15)  # a disturbed measurement: more rounds
    assert 0.5 <= guess / got <= 2, f"{label}: estimated {guess:.0f} us, measured {got:.0f} us"


def test_a_short_body_of_many_samples_is_heavy_and_runs_in_a_worker(client):
    body = {"keyframes": [[{"t": [i, 0, 0], "r": [1, 0, 0, 0]}] for i in range(8)],
            "method": "euler_xyz", "t": [1] * 2048}
    raw = json.dumps(body).encode()
    assert len(raw) < 8000 and costs.op_us("/keyframes/sample", raw) > pool.INLINE_US
    work = client.app.state.pool
    assert client.post("/api/v1/quat/norm", json={"q": [3, 4, 0, 0]}).status_code == 200
    assert work._executor is None  # cheap: inline
    reply = client.post("/api/v1/keyframes/sample", content=raw, headers={"content-type": "application/json"})
    assert reply.status_code == 200 and len(reply.json()["result"]) == 2048
    assert work._executor is not None  # it went to a worker process


def test_an_unreadable_sample_body_is_estimated_without_failing():
    for raw in (b"", b"[]", b'{"method": 3}', b'{"keyframes": [], "t": [], "method": "linear"}', b"x" * 100_000):
        assert costs.sample_us(raw) > 0

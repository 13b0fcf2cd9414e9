"""Heavy work off the event loop (server/pool.py): admitted by cost, bounded, fair between
addresses, refused at once with Retry-After when full, in processes of lower priority."""

from __future__ import annotations

import asyncio
import os
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import httpx
import pytest

from quatlab.errors import Refused
from quatlab.pool import WorkPool
from quatlab.settings import Settings
from .conftest import LiveServer


def _stamp(seconds: float) -> float:
    """Sleep, then say when it ended (in a worker process)."""
    time.sleep(seconds)
    return time.time()


def _niceness() -> int:
    return os.nice(0)


@pytest.fixture()
def pool():
    p = WorkPool(processes=1, queue=2, per_address=3)
    asyncio.run(p.warm())
    yield p
    p.close()


def test_workers_run_at_a_lower_priority_than_the_server(pool):
    assert asyncio.run(pool.run("a", _niceness)) >= os.nice(0) + 5


def test_a_full_queue_is_refused_at_once_with_retry_after(pool):
    async def main():
        jobs = [asyncio.ensure_future(pool.run(f"addr{i}", _stamp, 0.5)) for i in range(3)]  # 1 runs, 2 wait
        await asyncio.sleep(0.05)
        t0 = time.monotonic()
        with pytest.raises(Refused) as refused:
            await pool.run("late", _stamp, 0.5)
        waited = time.monotonic() - t0
        await asyncio.gather(*jobs)
        return refused.value, waited

    refused, waited = asyncio.run(main())
    assert refused.status == 503 and refused.headers["Retry-After"] and waited < 0.2
    assert refused.detail[0]["type"] == "busy"
    assert pool.running == 0 and pool.waiting == 0


def test_one_address_over_its_cap_gets_429_others_still_get_in():
    p = WorkPool(processes=1, queue=10, per_address=2)

    async def main():
        mine = [asyncio.ensure_future(p.run("hall", _stamp, 0.3)) for _ in range(2)]
        await asyncio.sleep(0.05)
        with pytest.raises(Refused) as refused:
            await p.run("hall", _stamp, 0.0)
        other = await p.run("elsewhere", _stamp, 0.0)
        await asyncio.gather(*mine)
        return refused.value, other

    try:
        refused, other = asyncio.run(main())
    finally:
        p.close()
    assert refused.status == 429 and refused.headers["Retry-After"]
    assert other > 0


def test_addresses_take_turns_a_busy_one_cannot_crowd_out_a_newcomer():
    p = WorkPool(processes=1, queue=10, per_address=10)

    async def main():
        await p.warm()
        greedy = [asyncio.ensure_future(p.run("greedy", _stamp, 0.2)) for _ in range(4)]
        await asyncio.sleep(0.05)  # greedy's first runs, three wait
        newcomer = await p.run("newcomer", _stamp, 0.0)
        return newcomer, await asyncio.gather(*greedy)

    try:
        newcomer, greedy = asyncio.run(main())
    finally:
        p.close()
    # The newcomer waited for at most two of greedy's jobs (the one running, one turn), not all four.
    assert sorted(greedy)[2] > newcomer


def test_over_http_the_pool_answers_503_with_retry_after_and_the_one_error_shape():
    settings = Settings(work_processes=1, work_queue=1)
    body = {"n": 1000, "answers": []}  # ~1.2 s of grading each on an idle machine: they overlap
    with LiveServer(settings) as server:
        pool = server.server.config.app.state.pool
        asyncio.run(pool.warm())  # the worker process started: only the grading takes time now
        clients = [httpx.Client(base_url=server.url, timeout=300) for _ in range(16)]
        for c in clients:  # connected beforehand, so the requests really arrive together
            assert c.get("/api/v1/version").status_code == 200

        def burst():
            start = threading.Barrier(len(clients))

            def post(c):
                start.wait()
                return c.post("/api/v1/grade/motion", json=body)

            with ThreadPoolExecutor(len(clients)) as threads:  # 1 runs, 1 waits, the others are refused
                return list(threads.map(post, clients))

        # A grading job lasts tens of milliseconds: on a busy machine a burst may be admitted
        # one by one; a few bursts show the refusal.
        for _ in range(5):
            replies = burst()
            if any(r.status_code == 503 for r in replies):
                break
        for c in clients:
            c.close()
        statuses = sorted(r.status_code for r in replies)
        assert set(statuses) <= {200, 503} and 200 in statuses and 503 in statuses, (statuses, pool._executor)
        for r in replies:
            if r.status_code == 503:
                assert r.headers["retry-after"] == "1"
                assert r.json()["detail"][0]["type"] == "busy"
                assert r.headers["x-content-type-options"] == "nosniff"
        # Afterwards the server answers as before.
        assert httpx.post(server.url + "/api/v1/grade/motion", json={"n": 20, "answers": []},
                          timeout=60).status_code == 200
        assert httpx.get(server.url + "/api/v1/version").status_code == 200


def test_cheap_requests_never_start_a_worker_heavy_ones_do(client):
    pool = client.app.state.pool
    assert client.post("/api/v1/quat/norm", json={"q": [3, 4, 0, 0]}).json() == {"result": 5.0}
    ops = [{"op": "quat.norm", "args": {"q": [3, 4, 0, 0]}}] * 3
    assert client.post("/api/v1/batch", json={"ops": ops}).status_code == 200
    assert pool._executor is None
    big = client.post("/api/v1/batch", json={"ops": ops * 1000})
    assert big.status_code == 200 and big.json()["results"][-1] == {"result": 5.0}
    assert pool._executor is not None
    quats = [[1, 0, 0, 0]] * 2000
    blend = client.post("/api/v1/quat/blend", json={"quats": quats, "weights": [1] * 2000})
    assert blend.json() == {"result": [1.0, 0.0, 0.0, 0.0]}


def _die() -> None:
    os._exit(1)  # a worker killed (out of memory, a signal)


def test_a_worker_that_dies_fails_its_job_with_503_and_the_next_job_gets_a_new_one(pool):
    with pytest.raises(Refused) as refused:
        asyncio.run(pool.run("a", _die))
    assert refused.value.status == 503 and refused.value.headers["Retry-After"]
    assert asyncio.run(pool.run("a", _stamp, 0.0)) > 0
    assert pool.running == 0 and pool.waiting == 0

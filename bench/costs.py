"""Every cost model of server/api/costs.py beside the time it estimates, on the inputs that cost most.

    .venv/bin/python bench/costs.py            # a line per input: estimate, measured, ratio
    .venv/bin/python bench/costs.py --quick    # smaller grading and batches (what the test runs)

Times are CPU time of this thread (``time.thread_time``), the best of a few runs, so
other programs on the machine change them little; the estimates are scaled by the
machine's speed against the one the constants were measured on, probed between the
runs (``estimate_and_time``).
``tests/test_costs.py`` runs the same inputs and fails on a ratio outside [1/2, 2].
"""

from __future__ import annotations

import argparse
import json
import random
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from bench._common import machine  # noqa: E402


def costly_inputs(quick: bool = False):
    """``(label, estimate_fn, run_fn)`` for the inputs that cost most, of every kind of request."""
    from quatlab.api import costs
    from quatlab.api._ops import OPS
    from quatlab.api.batch import batch_answer as run_batch
    from quatlab.api.grade import SUITES, GradeBody, cases, grade_reply
    from quatlab.api.pipeline import op_answer as execute

    rng = random.Random(7)
    out = []

    def op(label, path, body):
        raw = json.dumps(body).encode()
        out.append((label, lambda: costs.op_us(path, raw), lambda: execute(path, raw)))

    # Long sample lists, every method, few and many keyframes and objects.
    few = [[{"t": [i, 0, 0], "r": [1, 0, 0, 0]}] for i in range(8)]
    many = [[{"t": [i, j, 0], "r": [1, 0, 0, 0]} for j in range(16)] for i in range(64)]
    for method in ("linear", "catmull_rom", "euler_xyz", "matrix_lerp"):
        n = 2048 if method != "matrix_lerp" else 682
        op(f"sample {method} {n} times", "/keyframes/sample",
           {"keyframes": few, "method": method, "t": [1 + 5 * i / n for i in range(n)]})
        op(f"sample {method} {n} times t=1 (a short body)", "/keyframes/sample",
           {"keyframes": few, "method": method, "t": [1] * n})
        k = 128 if method != "matrix_lerp" else 42
        op(f"sample {method} 64 keyframes x 16 RBTs, {k} times", "/keyframes/sample",
           {"keyframes": many, "method": method, "t": [1 + 60 * i / k for i in range(k)]})
    quats = [[rng.uniform(-1, 1) for _ in range(4)] for _ in range(10_000)]
    op("blend of 10,000 quaternions", "/quat/blend", {"quats": quats, "weights": [1] * 10_000})
    # Big batches of every op.
    n_ops = 500 if quick else 5000
    for name, entry in OPS.items():
        raw = json.dumps({"ops": [{"op": name, "args": entry.example}] * n_ops}).encode()
        out.append((f"batch of {n_ops} {name}", lambda raw=raw: costs.batch_us(raw),
                    lambda raw=raw: run_batch(raw, 10_000)))
    # Grading with large n, every suite (answers given: every case compared).
    n = 100 if quick else 1000
    for name, suite in SUITES.items():
        answers = [{"id": c["id"], "output": suite.expected(c["input"])} for c in cases(suite, 0, n)]
        body = GradeBody(seed=0, n=n, answers=answers)
        out.append((f"grade {name} n={n}", lambda name=name: costs.grade_us(name, n),
                    lambda name=name, body=body: grade_reply(name, body)))
    return out


def estimate_and_time(estimate, run, rounds: int = 5) -> tuple[float, float]:
    """``(estimated, measured)`` microseconds, the speed probe and the run interleaved.

    A shared machine's speed changes from one moment to the next (a busy sibling
    hyperthread slows CPU time too), so a speed probed once, minutes before the run, once
    put an estimate at 2.6x a run that happened to be quick. Each round probes the speed
    and times the run back to back; the best of each is kept, so both are read at the
    machine's quietest.
    """
    from quatlab.api import costs

    probes, times = [], []
    for _ in range(rounds):
        probes.append(costs.probe_us())
        start = time.thread_time_ns()
        run()
        times.append((time.thread_time_ns() - start) / 1000)
    now = min(probes) / costs.PROBE_US
    return estimate() / costs.speed() * now, min(times)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    from quatlab.api import costs

    print(machine(f"speed {costs.speed():.2f}x the reference"))
    worst = 1.0
    for label, estimate, run in costly_inputs(args.quick):
        guess, got = estimate_and_time(estimate, run)
        ratio = guess / got
        worst = max(worst, ratio, 1 / ratio)
        print(f"{label:55s} estimate {guess / 1000:9.2f} ms  measured {got / 1000:9.2f} ms  ratio {ratio:5.2f}")
    print(f"worst ratio {worst:.2f} (target: at most 2)")
    return 0 if worst <= 2 else 1


if __name__ == "__main__":
    sys.exit(main())

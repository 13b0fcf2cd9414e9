"""Benchmark: quat_core against scipy.spatial.transform, numpy-quaternion and a plain loop.

    python bench/core.py            # N = 1, 10^3, 10^6 (about a minute)
    python bench/core.py --quick    # N = 1, 10^3 only
    python bench/core.py --wall     # wall-clock time instead of this process's CPU time

Prints nanoseconds per element (best of several runs) for the product, apply
(rotate a Cvec4), to/from matrix and slerp, and the ratio of each library's
time to quat_core's (above 1: quat_core is faster). What is timed:

* quat_core: single values as tuples (N = 1, the plain-Python path), arrays
  of shape (N, 4) otherwise. to_matrix builds the 4x4 matrix, the others 3x3.
* scipy: ``Rotation`` objects built beforehand (construction not timed, which
  favours scipy); slerp of N pairs is scipy's own Slerp formula
  ``r0 * Rotation.from_rotvec((r0.inv() * r1).as_rotvec() * alpha)``.
* numpy-quaternion: quaternion arrays built beforehand (views, not timed);
  apply is ``q v q*``, slerp ``np.slerp_vectorized``, from_matrix with
  ``nonorthogonal=False`` (its fast path).
* py loop: quat_core's single-value functions called in a Python loop over
  the N elements (at N = 10^6 timed on 10^4 of them): what arrays save you.

Timings on a shared machine are noisy (CPU time helps, but caches and memory bandwidth
are still shared); rerun before you trust a ratio.
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from bench._common import machine  # noqa: E402
from quat_core import quat as Q  # noqa: E402

try:
    from scipy.spatial.transform import Rotation
except ImportError:  # pragma: no cover - bench extra not installed
    Rotation = None
try:
    import quaternion as npq
except ImportError:  # pragma: no cover
    npq = None

OPS = ("product", "apply", "to_matrix", "from_matrix", "slerp")
LIBS = ("quat_core", "scipy", "numpy-quaternion", "py loop")
LOOP_CAP = 10_000  # the py loop runs on at most this many elements


def machine_line() -> str:
    """The machine, plus what numpy's speed depends on (its version, OpenBLAS overrides)."""
    blas = ", ".join(f"{k}={os.environ[k]}" for k in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")
                     if k in os.environ) or "no OPENBLAS_* override"
    return machine(f"numpy {np.__version__}", blas)


#: The clock: CPU time of this process by default, so that other programs on a shared
#: machine do not count (they still share caches and memory bandwidth); --wall for wall time.
CLOCK = time.process_time


def best_ns(fn, n_elements: int, budget_s: float) -> float:
    """Best time per element (ns) over repeated batches of calls of fn, about budget_s in all."""
    fn()  # warm up (imports, caches, allocator)
    start = CLOCK()
    fn()
    once = max(CLOCK() - start, 1e-7)
    number = max(1, int(0.02 / once))  # calls per timed batch: about 20 ms
    repeats = max(3, min(25, int(budget_s / (once * number))))
    best = float("inf")
    for _ in range(repeats):
        start = CLOCK()
        for _ in range(number):
            fn()
        best = min(best, (CLOCK() - start) / number)
    return best / n_elements * 1e9


def data(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    q0 = rng.normal(size=(n, 4))
    q0 /= np.linalg.norm(q0, axis=1, keepdims=True)
    q1 = rng.normal(size=(n, 4))
    q1 /= np.linalg.norm(q1, axis=1, keepdims=True)
    v = np.concatenate([rng.normal(size=(n, 3)), np.ones((n, 1))], axis=1)
    alpha = rng.uniform(0.0, 1.0, size=n)
    return q0, q1, v, alpha


def cases(n: int):
    """{op: {lib: (callable, elements it handles)}} for N = n."""
    q0, q1, v, alpha = data(n)
    m4 = Q.to_matrix(q0)
    m3 = np.ascontiguousarray(m4[:, :3, :3])
    out = {op: {} for op in OPS}
    if n == 1:
        # .tolist(): Python floats, as a caller has them (numpy scalars compute ~10x slower)
        a, b, c = tuple(q0[0].tolist()), tuple(q1[0].tolist()), tuple(v[0].tolist())
        s, mm = float(alpha[0]), tuple(tuple(r) for r in m3[0].tolist())
        out["product"]["quat_core"] = (lambda: Q.multiply(a, b), 1)
        out["apply"]["quat_core"] = (lambda: Q.apply(a, c), 1)
        out["to_matrix"]["quat_core"] = (lambda: Q.to_matrix(a), 1)
        out["from_matrix"]["quat_core"] = (lambda: Q.from_matrix(mm), 1)
        out["slerp"]["quat_core"] = (lambda: Q.slerp(a, b, s), 1)
    else:
        out["product"]["quat_core"] = (lambda: Q.multiply(q0, q1), n)
        out["apply"]["quat_core"] = (lambda: Q.apply(q0, v), n)
        out["to_matrix"]["quat_core"] = (lambda: Q.to_matrix(q0), n)
        out["from_matrix"]["quat_core"] = (lambda: Q.from_matrix(m3), n)
        out["slerp"]["quat_core"] = (lambda: Q.slerp(q0, q1, alpha), n)
        k = min(n, LOOP_CAP)
        la, lb = [tuple(r) for r in q0[:k].tolist()], [tuple(r) for r in q1[:k].tolist()]
        lv, ls = [tuple(r) for r in v[:k].tolist()], alpha[:k].tolist()
        lm = [tuple(tuple(r) for r in m) for m in m3[:k].tolist()]
        out["product"]["py loop"] = (lambda: [Q.multiply(x, y) for x, y in zip(la, lb)], k)
        out["apply"]["py loop"] = (lambda: [Q.apply(x, y) for x, y in zip(la, lv)], k)
        out["to_matrix"]["py loop"] = (lambda: [Q.to_matrix(x) for x in la], k)
        out["from_matrix"]["py loop"] = (lambda: [Q.from_matrix(x) for x in lm], k)
        out["slerp"]["py loop"] = (lambda: [Q.slerp(x, y, t) for x, y, t in zip(la, lb, ls)], k)
    if Rotation is not None:  # scipy is scalar-LAST: [x, y, z, w]
        one = n == 1
        r0 = Rotation.from_quat(q0[0, [1, 2, 3, 0]] if one else q0[:, [1, 2, 3, 0]])
        r1 = Rotation.from_quat(q1[0, [1, 2, 3, 0]] if one else q1[:, [1, 2, 3, 0]])
        sv, sm3, sal = (v[0, :3], m3[0], alpha[0]) if one else (v[:, :3], m3, alpha[:, None])
        out["product"]["scipy"] = (lambda: r0 * r1, n)
        out["apply"]["scipy"] = (lambda: r0.apply(sv), n)
        out["to_matrix"]["scipy"] = (lambda: r0.as_matrix(), n)
        out["from_matrix"]["scipy"] = (lambda: Rotation.from_matrix(sm3), n)
        out["slerp"]["scipy"] = (lambda: r0 * Rotation.from_rotvec((r0.inv() * r1).as_rotvec() * sal), n)
    if npq is not None:
        if n == 1:
            na, nb = npq.quaternion(*q0[0]), npq.quaternion(*q1[0])
            pv, ns = npq.quaternion(0.0, *v[0, :3]), float(alpha[0])
            nm3 = m3[0]
            out["product"]["numpy-quaternion"] = (lambda: na * nb, 1)
            out["apply"]["numpy-quaternion"] = (lambda: (na * pv * na.conjugate()).vec, 1)
            out["slerp"]["numpy-quaternion"] = (lambda: npq.slerp_evaluate(na, nb, ns), 1)
        else:
            na, nb = npq.as_quat_array(q0), npq.as_quat_array(q1)
            pv = npq.from_vector_part(v[:, :3])
            nm3, ns = m3, alpha
            out["product"]["numpy-quaternion"] = (lambda: na * nb, n)
            out["apply"]["numpy-quaternion"] = (
                lambda: npq.as_vector_part(na * pv * np.conjugate(na)), n)
            out["slerp"]["numpy-quaternion"] = (lambda: np.slerp_vectorized(na, nb, ns), n)
        out["to_matrix"]["numpy-quaternion"] = (lambda: npq.as_rotation_matrix(na), n)
        out["from_matrix"]["numpy-quaternion"] = (
            lambda: npq.from_rotation_matrix(nm3, nonorthogonal=False), n)
    return out


def run(sizes, budget_s=0.6):
    rows = []
    for n in sizes:
        for op, libs in cases(n).items():
            times = {lib: best_ns(fn, k, budget_s) for lib, (fn, k) in libs.items()}
            rows.append((op, n, times))
    return rows


def fmt(x):
    return "-" if x is None else (f"{x:,.0f}" if x >= 100 else f"{x:.1f}")


SHORT = {"quat_core": "quat_core", "scipy": "scipy", "numpy-quaternion": "npquat", "py loop": "py loop"}


def report(rows) -> str:
    head = (f"{'op':<12}{'N':>10} |" + "".join(f"{SHORT[lib]:>11}" for lib in LIBS)
            + " |" + "".join(f"{SHORT[lib] + '/qc':>12}" for lib in LIBS[1:]))
    lines = ["ns per element, best of several runs (lower is better); "
             "X/qc = time(X) / time(quat_core), above 1: quat_core is faster;",
             "npquat = numpy-quaternion; py loop = quat_core single calls in a loop", head,
             "-" * len(head)]
    for op, n, t in rows:
        qc = t.get("quat_core")
        ratios = [None if lib not in t or not qc else t[lib] / qc for lib in LIBS[1:]]
        lines.append(f"{op:<12}{n:>10,} |" + "".join(f"{fmt(t.get(lib)):>11}" for lib in LIBS)
                     + " |" + "".join(f"{'-' if r is None else f'{r:.2f}x':>12}" for r in ratios))
    return "\n".join(lines)


def targets(rows) -> str:
    """The issue's targets, each marked met or missed."""
    t = {(op, n): times for op, n, times in rows}
    checks = []

    def check(label, ok):
        checks.append(f"  [{'met' if ok else 'MISSED'}] {label}")

    big = 10 ** 6
    for op in ("product", "slerp"):
        if (op, big) in t and "scipy" in t[op, big]:
            r = t[op, big]["scipy"] / t[op, big]["quat_core"]
            check(f"{op} at N=10^6 at least 5x faster than scipy: {r:.1f}x", r >= 5)
    for op in ("apply", "slerp", "to_matrix", "from_matrix"):
        if (op, big) in t and "numpy-quaternion" in t[op, big]:
            r = t[op, big]["quat_core"] / t[op, big]["numpy-quaternion"]
            check(f"{op} at N=10^6 within 2x of numpy-quaternion: {r:.2f}x its time", r <= 2)
    if ("product", 1) in t:
        us = t["product", 1]["quat_core"] / 1000
        check(f"single product under 1 us: {us:.2f} us", us < 1)
    if ("slerp", 1) in t:
        us = t["slerp", 1]["quat_core"] / 1000
        check(f"single slerp under 5 us: {us:.2f} us", us < 5)
    return "targets (issue 2):\n" + "\n".join(checks)


def main(argv=None):
    global CLOCK
    argv = sys.argv[1:] if argv is None else argv
    sizes = (1, 10 ** 3) if "--quick" in argv else (1, 10 ** 3, 10 ** 6)
    if "--wall" in argv:
        CLOCK = time.perf_counter
    print("machine:", machine_line())
    print("clock:", "wall time (perf_counter)" if CLOCK is time.perf_counter
          else "CPU time of this process (process_time)")
    if Rotation is None or npq is None:
        print("note: install the bench extra (scipy, numpy-quaternion) for all columns")
    rows = run(sizes)
    print(report(rows))
    print(targets(rows))


if __name__ == "__main__":
    main()

"""Forward differences ("Spline Representations", section 15) against Horner's rule, side by side.

Run:  python bench/bench_forward_difference.py

1. Speed: a 100-key 3-D natural spline sampled at 1e6 uniform steps, motionpath's Horner path
   (`PiecewiseCubic.evaluate_sorted`, what `sampling` uses) vs
   `splines.forward_difference.forward_difference` re-anchored every 64 / 256 / 1024 steps.
   Ratio > 1 means forward differences are faster.
2. Error: the largest difference from Horner (relative to the curve's largest value) at 1e6
   steps, on that path and on one cubic segment spanning all 1e6 steps, for several re-anchoring
   intervals and for none (the chapter's plain method); the growth of the plain method's error
   with the number of steps on the one segment.

Times are medians of repeated runs in one process.
"""

from __future__ import annotations

import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from motionpath.splines import PiecewiseCubic, build_curve  # noqa: E402
from motionpath.splines.forward_difference import forward_difference  # noqa: E402

STEPS = 1_000_000
ANCHORS = (64, 256, 1024)


def median_time(fn, repeat: int = 7) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def path_curve() -> PiecewiseCubic:
    rng = np.random.default_rng(2024)
    return build_curve("natural", np.arange(100.0), rng.normal(size=(100, 3)) * 100.0)


def one_segment() -> PiecewiseCubic:
    return PiecewiseCubic([0.0, 1.0], np.array([[1.0], [-1.5], [0.6], [0.2]])[:, None, :])


def relative_error(curve: PiecewiseCubic, count: int, anchor: int | None) -> float:
    lo, hi = curve.interval
    step = (hi - lo) / (count - 1)
    ref = curve.evaluate_sorted(lo + np.arange(count) * step)
    ours = forward_difference(curve, lo, step, count, anchor_every=anchor)
    return float(np.max(np.abs(ours - ref)) / np.max(np.abs(ref)))


def main() -> None:
    print(f"machine: {platform.processor() or platform.machine()}, {platform.system()}, ", end="")
    print(f"python {platform.python_version()}, numpy {np.__version__}\n")
    curve = path_curve()
    lo, hi = curve.interval
    step = (hi - lo) / (STEPS - 1)
    horner = median_time(lambda: curve.evaluate_sorted(lo + np.arange(STEPS) * step))
    print(f"{STEPS:.0e} uniform steps of a 100-key 3-D natural spline (medians)")
    print(f"  Horner (evaluate_sorted)          {horner * 1e3:8.2f} ms")
    for anchor in ANCHORS:
        fd = median_time(lambda a=anchor: forward_difference(curve, lo, step, STEPS, a))
        print(
            f"  forward differences, anchor {anchor:5d}  {fd * 1e3:8.2f} ms   "
            f"ratio Horner/FD {horner / fd:5.2f}x"
        )
    print(f"\nlargest |FD - Horner| / max|x| at {STEPS:.0e} steps")
    print(f"  {'anchor every':>14} {'100-key path':>14} {'one segment':>14}")
    seg = one_segment()
    for anchor in (*ANCHORS, 4096, None):
        name = "none" if anchor is None else str(anchor)
        print(
            f"  {name:>14} {relative_error(curve, STEPS, anchor):14.2e} "
            f"{relative_error(seg, STEPS, anchor):14.2e}"
        )
    print("\nno re-anchoring, one segment: error against the number of steps")
    for count in (10**3, 10**4, 10**5, 10**6, 10**7):
        print(f"  {count:>10.0e} steps  {relative_error(seg, count, None):.2e}")


if __name__ == "__main__":
    main()

"""IK of 1e5 poses per rig model, vectorized, against a scalar loop of the same library calls.

Run:  python bench/bench_kinematics.py [--poses 100000]

For each model (pan/tilt/roll head, 2-axis slider + head, telescopic jib + head, UR5e as a DH
chain) random joints are turned into poses by FK, then timed:

* `ik(pose, reference)`: one vectorized call over all poses (the closed form, or for the DH
  chain damped least squares seeded 3 degrees away from the answer);
* `solve_path(...)` along a smooth path of the same length (branch choice and unwrapping
  included; for the DH chain the sequential grid seeding);
* a scalar reference: the same `ik` called pose by pose on 2 000 poses, scaled to the total
  (ratio = scalar time / vectorized time).

Also printed: the worst FK(IK(pose)) error (mm, deg) and how many poses miss by more than
0.01 mm (the DH solver, seeded with N(0, 3 deg) noise, can end on another branch or stall for a
rare seed). Times are medians of 3 runs (the path: one run).
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from motionpath.kinematics import (  # noqa: E402
    Frame,
    Jib,
    PanTiltHead,
    SerialChain,
    SliderHead,
    solve_path,
)

SCALAR = 2_000


def median_time(fn, repeat: int = 3) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def models():
    head = PanTiltHead(
        mount=Frame((0, 0, 150)), tilt_height=120, nodal_offset=(5, 90, 40), roll=True
    )
    yield (
        "pan/tilt/roll head",
        head,
        lambda rng, n: np.column_stack(
            [rng.uniform(-180, 180, n), rng.uniform(-80, 80, n), rng.uniform(-180, 180, n)]
        ),
    )
    slider = SliderHead(head=head, axes=((1, 0, 0), (0, 1, 0)))
    yield (
        "slider (2 axes) + head",
        slider,
        lambda rng, n: np.column_stack(
            [
                rng.uniform(-1000, 1000, (n, 2)),
                rng.uniform(-180, 180, n),
                rng.uniform(-80, 80, n),
                rng.uniform(-180, 180, n),
            ]
        ),
    )
    jib = Jib(head=head, pivot=(0, 0, 1500), arm_length=3000, telescopic=True)
    yield (
        "telescopic jib + head",
        jib,
        lambda rng, n: np.column_stack(
            [
                rng.uniform(-180, 180, n),
                rng.uniform(-60, 60, n),
                rng.uniform(0, 800, n),
                rng.uniform(-180, 180, n),
                rng.uniform(-80, 80, n),
                rng.uniform(-180, 180, n),
            ]
        ),
    )
    arm = SerialChain.ur5e(tool=Frame((0, 0, 120)))

    def ur(rng, n):
        q = rng.uniform(-170, 170, (n, 6))
        q[:, 2] = np.sign(q[:, 2]) * rng.uniform(30, 150, n)
        q[:, 4] = np.sign(q[:, 4]) * rng.uniform(30, 150, n)
        return q

    yield "UR5e (DH, numerical)", arm, ur


def path_joints(rig, n):
    t = np.linspace(0, 20, n)
    k = rig.joint_count
    q = np.column_stack([30 * np.sin(0.3 * t + i) for i in range(k)])
    if isinstance(rig, SerialChain):
        q = q + [20, -60, 90, -120, 70, 10]
    elif isinstance(rig, Jib):
        q[:, 2] += 400
    return t, q


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--poses", type=int, default=100_000)
    args = ap.parse_args()
    n = args.poses
    print(
        f"python {platform.python_version()}, numpy {np.__version__}, "
        f"{platform.machine()}, {n} poses"
    )
    print(
        f"{'model':26s} {'ik (s)':>9s} {'path (s)':>9s} {'scalar (s)':>11s} {'ratio':>7s} "
        f"{'max mm':>9s} {'max deg':>9s} {'>0.01mm':>8s}"
    )
    for name, rig, joints in models():
        rng = np.random.default_rng(1)
        q = joints(rng, n)
        if isinstance(rig, SerialChain):  # random arm poses: keep those 3 deg clear of singular
            q = np.vstack([q, joints(rng, n)])
            q = q[rig.singularity(q)[0] > 3.0][:n]
        pose = rig.fk(q)
        ref = q + (rng.normal(0, 3, q.shape) if isinstance(rig, SerialChain) else 0)
        res = rig.ik(pose, reference=ref)
        t_ik = median_time(lambda: rig.ik(pose, reference=ref))  # noqa: B023
        t, qp = path_joints(rig, n)
        ppose = rig.fk(qp)

        def run_path(rig=rig, ppose=ppose, t=t, seed=qp[0]):
            solve_path(rig, ppose, t, seed=seed, singular_margin_deg=0, refuse=False)

        t_path = median_time(run_path, 1)
        m = min(SCALAR, n)
        start = time.perf_counter()
        for i in range(m):
            rig.ik(pose[i], reference=ref[i])
        t_scalar = (time.perf_counter() - start) * n / m
        print(
            f"{name:26s} {t_ik:9.3f} {t_path:9.3f} {t_scalar:11.2f} {t_scalar / t_ik:7.0f} "
            f"{res.miss.max():9.2e} {res.miss_deg.max():9.2e} {int((res.miss > 0.01).sum()):8d}"
        )


if __name__ == "__main__":
    main()

"""The fastest time law against toppra (velocity + acceleration) and ruckig (with jerk).

Run:  python bench/bench_fastest.py [--repeat 5] [--before /tmp/fastest_before.py]

Needs the `bench` extra (toppra, ruckig). Four parts, each in one process, repeats interleaved
(every implementation once per round), times are medians:

1. **Velocity + acceleration** on random natural-spline (C2) paths (3 and 6 axes, 10 and 100 keys,
   random per-axis limits). The same curves (our `PathCurves`) are handed to toppra as its
   geometric path. Reported per case: duration and wall time of `fastest_curve`, of toppra on
   a 1000-point grid (and its worst overshoot of a limit on 20 kHz samples of its own
   trajectory), and the optimum: toppra on a 10,000-point grid made feasible by scaling it in
   time until its worst 20 kHz sample meets its limit. Our worst ratio is measured the same way.
2. **With jerk** on 20 random 6-axis straight-line rest-to-rest moves (two keys, linear
   interpolation, random per-axis velocity/acceleration/jerk limits), against ruckig on the
   same straight line: one DoF, the path parameter s in [0, 1], with each axis's limits folded
   into s's (limit / |q1 - q0|, the tightest axis), which is time-optimal for the line. Also
   shown: ruckig's own 6-DoF move with phase synchronization, and how far it leaves the line
   (where scaling one axis's profile would break another's limit it falls back to time
   synchronization, which is not straight, and can be shorter).

3. **With jerk, curved** on 6 random natural-spline paths (3 axes, 6 keys): no reference
   library follows a path under jerk limits, so the duration is compared with the velocity +
   acceleration optimum of part 1's kind, a lower bound of any jerk-limited law; the wall time
   with toppra's on a 1000-point grid (velocity + acceleration only, the issue's yardstick).

4. **Keyed ends** (`ends: keyed`, u' = 1 at both ends): velocity + acceleration on random
   natural-ends paths (3 and 6 axes, 10 and 100 keys; the seeds whose keyed end velocities are
   within the limits) against toppra with sd_start = sd_end = 1 on 1000 and 10,000 points
   (unscaled: scaling would change its end velocity, so its small overshoot stays and its
   duration is a slight under-estimate); jerk-limited 6-axis straight lines keyed at half their
   folded speed limit against ruckig from and to that speed.

`--before FILE` also times another copy of `motionpath/timing/fastest.py` (e.g. the code before
a change) in the same rounds.
"""

from __future__ import annotations

import argparse
import importlib.util
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from motionpath.curves.build import build_curves  # noqa: E402
from motionpath.io.pathfile import parse_path  # noqa: E402
from motionpath.timing import fastest as fastest_now  # noqa: E402

RATE_HZ = 100.0
CHECK_HZ = 20_000.0


def load_module(file: str):
    spec = importlib.util.spec_from_file_location("fastest_before", file)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def random_path(axes: int, keys: int, seed: int, head: str = "interpolation: {type: natural}"):
    """A natural-spline path (axes channels, keys keys) with random per-axis vel/acc limits;
    `head` the file's lines before `channels:`."""
    rng = np.random.default_rng(seed)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.5, 1.5, keys - 1))])
    q = np.cumsum(rng.normal(0, 60, (keys, axes)), axis=0)
    vel, acc = rng.uniform(80, 300, axes), rng.uniform(300, 1500, axes)
    chans = "\n".join(
        f"  a{i}: {{limits: {{velocity: {vel[i]:.3f}, acceleration: {acc[i]:.3f}}}}}"
        for i in range(axes)
    )
    rows = "\n".join(
        "  - {t: " + f"{ti:.6f}, " + ", ".join(f"a{i}: {v:.6f}" for i, v in enumerate(row)) + "}"
        for ti, row in zip(t, q, strict=True)
    )
    text = f"{head}\nchannels:\n{chans}\nkeyframes:\n{rows}\n"
    path = parse_path(text, f"bench-{axes}x{keys}-{seed}.yaml")
    return path, build_curves(path), *limits_of(path, ("velocity", "acceleration"))


def limits_of(path, kinds) -> list[np.ndarray]:
    """The path's own limits (as parsed) per kind, (axes,) each."""
    return [np.array([getattr(c.limits, k) for c in path.channels]) for k in kinds]


def straight_move(seed: int, axes: int = 6):
    """Two keys, linear: a straight line in joint space, with random vel/acc/jerk limits."""
    rng = np.random.default_rng(1000 + seed)
    q0, q1 = rng.uniform(-100, 100, axes), rng.uniform(-100, 100, axes)
    vel, acc, jerk = (
        rng.uniform(50, 200, axes),
        rng.uniform(200, 1000, axes),
        rng.uniform(1000, 20000, axes),
    )
    chans = "\n".join(
        f"  a{i}: {{limits: {{velocity: {vel[i]:.3f}, acceleration: {acc[i]:.3f}, "
        f"jerk: {jerk[i]:.3f}}}}}"
        for i in range(axes)
    )
    rows = "\n".join(
        "  - {t: " + f"{t:g}, " + ", ".join(f"a{i}: {v:.6f}" for i, v in enumerate(row)) + "}"
        for t, row in ((0.0, q0), (1.0, q1))
    )
    text = f"interpolation: {{type: linear}}\nchannels:\n{chans}\nkeyframes:\n{rows}\n"
    path = parse_path(text, f"line-{seed}.yaml")
    return (
        path,
        build_curves(path),
        (q0, q1, *limits_of(path, ("velocity", "acceleration", "jerk"))),
    )


def worst_ratio(derivative, interval, limits: list[np.ndarray]) -> float:
    """Worst |d^nu q/dt^nu| / limit over CHECK_HZ samples; derivative(t, nu) -> (N, axes)."""
    t0, t1 = interval
    t = np.linspace(t0, t1, int((t1 - t0) * CHECK_HZ) + 2)
    return max(
        float(np.max(np.abs(derivative(t, nu)) / lim)) for nu, lim in enumerate(limits, start=1)
    )


def tight_factor(derivative, interval, limits: list[np.ndarray]) -> float:
    """The time scale that brings the worst CHECK_HZ sample to its limit."""
    t0, t1 = interval
    t = np.linspace(t0, t1, int((t1 - t0) * CHECK_HZ) + 2)
    return max(
        float(np.max(np.abs(derivative(t, nu)) / lim)) ** (1 / nu)
        for nu, lim in enumerate(limits, start=1)
    )


class ToppraPath:
    """Our curves as toppra's geometric path (same u, same q(u))."""

    def __new__(cls, curves):
        from toppra.interpolator import AbstractGeometricPath

        class _Path(AbstractGeometricPath):
            def __call__(self, s, order=0):
                s_arr = np.atleast_1d(np.asarray(s, dtype=float))
                s_arr = np.clip(s_arr, *curves.interval)
                out = curves.evaluate(s_arr, order)
                return out[0] if np.ndim(s) == 0 else out

            @property
            def dof(self):
                return len(curves.path.channels)

            @property
            def path_interval(self):
                return np.array(curves.interval, dtype=float)

        return _Path()


def run_toppra(curves, vel, acc, grid_points: int):
    import toppra
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    toppra.setup_logging("WARNING")
    geo = ToppraPath(curves)
    knots = np.unique(np.concatenate([c.breakpoints for c in curves.channels]))
    grid = np.union1d(np.linspace(*curves.interval, grid_points - knots.size + 2), knots)
    cons = [
        constraint.JointVelocityConstraint(np.stack([-vel, vel], axis=1)),
        constraint.JointAccelerationConstraint(np.stack([-acc, acc], axis=1)),
    ]
    return algo.TOPPRA(cons, geo, gridpoints=grid, parametrizer="ParametrizeConstAccel")


def toppra_traj(curves, vel, acc, grid_points: int):
    return run_toppra(curves, vel, acc, grid_points).compute_trajectory(0, 0)


def timed(fn, *args):
    """(wall seconds, fn(*args))."""
    start = time.perf_counter()
    out = fn(*args)
    return time.perf_counter() - start, out


def va_part(repeat: int, before) -> list[dict]:
    rows = []
    for axes in (3, 6):
        for keys in (10, 100):
            for seed in range(2):
                path, curves, vel, acc = random_path(axes, keys, seed)
                impls = {"now": fastest_now}
                if before is not None:
                    impls["before"] = before
                times = {name: [] for name in [*impls, "toppra1000"]}
                out = {}
                for _ in range(repeat):
                    for name, mod in impls.items():
                        dt, out[name] = timed(mod.fastest_curve, curves, RATE_HZ)
                        times[name].append(dt)
                    dt, out["toppra1000"] = timed(toppra_traj, curves, vel, acc, 1000)
                    times["toppra1000"].append(dt)
                ref = toppra_traj(curves, vel, acc, 10_000)
                optimum = ref.duration * tight_factor(ref, (0, ref.duration), [vel, acc])
                row = {"case": f"{axes} axes, {keys} keys, seed {seed}", "optimum_s": optimum}
                for name in impls:
                    c = out[name]
                    row[f"{name}_s"] = c.interval[1] - c.interval[0]
                    row[f"{name}_ms"] = 1e3 * statistics.median(times[name])
                    row[f"{name}_worst"] = worst_ratio(c.evaluate, c.interval, [vel, acc])
                tp = out["toppra1000"]
                row["toppra1000_s"] = tp.duration
                row["toppra1000_ms"] = 1e3 * statistics.median(times["toppra1000"])
                row["toppra1000_worst"] = worst_ratio(tp, (0, tp.duration), [vel, acc])
                rows.append(row)
                print_row(row, list(impls))
    return rows


def print_row(row: dict, impls: list[str]) -> None:
    opt = row["optimum_s"]
    parts = [f"{row['case']}: optimum {opt:.4f} s"]
    for name in [*impls, "toppra1000"]:
        parts.append(
            f"{name} {row[name + '_s']:.4f} s ({row[name + '_s'] / opt:.4f}x) "
            f"{row[name + '_ms']:.1f} ms worst {row[name + '_worst']:.4f}"
        )
    print(" | ".join(parts), flush=True)


def ruckig_move(q0, q1, vel, acc, jerk) -> tuple[float, float]:
    """(duration s, largest distance from the straight line q0-q1 over 2000 samples) of ruckig's
    phase-synchronized rest-to-rest move."""
    from ruckig import InputParameter, Ruckig, Synchronization, Trajectory

    n = q0.size
    otg, inp, traj = Ruckig(n), InputParameter(n), Trajectory(n)
    inp.current_position, inp.target_position = list(q0), list(q1)
    inp.current_velocity = inp.current_acceleration = [0.0] * n
    inp.target_velocity = inp.target_acceleration = [0.0] * n
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = list(vel), list(acc), list(jerk)
    inp.synchronization = Synchronization.Phase
    otg.calculate(inp, traj)
    d = (q1 - q0) / np.linalg.norm(q1 - q0)
    off = 0.0
    for t in np.linspace(0, traj.duration, 2000):
        p = np.array(traj.at_time(t)[0]) - q0
        off = max(off, float(np.linalg.norm(p - (p @ d) * d)))
    return traj.duration, off


def ruckig_duration(q0, q1, vel, acc, jerk) -> float:
    """ruckig's duration for the straight line as a 1-DoF move of the path parameter s in
    [0, 1], each axis's limits folded into s's (limit / |q1 - q0|, the tightest axis)."""
    from ruckig import InputParameter, Ruckig, Trajectory

    d = np.abs(q1 - q0)
    otg, inp, traj = Ruckig(1), InputParameter(1), Trajectory(1)
    inp.current_position, inp.target_position = [0.0], [1.0]
    inp.current_velocity = inp.current_acceleration = [0.0]
    inp.target_velocity = inp.target_acceleration = [0.0]
    inp.max_velocity = [float(np.min(vel / d))]
    inp.max_acceleration = [float(np.min(acc / d))]
    inp.max_jerk = [float(np.min(jerk / d))]
    otg.calculate(inp, traj)
    return traj.duration


def jerk_part(repeat: int, before, moves: int = 20) -> list[dict]:
    rows = []
    for seed in range(moves):
        path, curves, (q0, q1, vel, acc, jerk) = straight_move(seed)
        impls = {"now": fastest_now}
        if before is not None:
            impls["before"] = before
        times = {name: [] for name in [*impls, "ruckig"]}
        out = {}
        for _ in range(repeat):
            for name, mod in impls.items():
                dt, out[name] = timed(mod.fastest_curve, curves, RATE_HZ)
                times[name].append(dt)
            dt, out["ruckig"] = timed(ruckig_duration, q0, q1, vel, acc, jerk)
            times["ruckig"].append(dt)
        row = {"seed": seed, "ruckig_s": out["ruckig"], "ruckig_ms": 1e3 * min(times["ruckig"])}
        row["ruckig6_s"], row["ruckig6_off"] = ruckig_move(q0, q1, vel, acc, jerk)
        for name in impls:
            c = out[name]
            row[f"{name}_s"] = c.interval[1] - c.interval[0]
            row[f"{name}_ms"] = 1e3 * statistics.median(times[name])
            row[f"{name}_worst"] = worst_ratio(c.evaluate, c.interval, [vel, acc, jerk])
        rows.append(row)
        print(
            f"move {seed}: ruckig {row['ruckig_s']:.5f} s (6-DoF phase sync "
            f"{row['ruckig6_s']:.5f} s, off the line by {row['ruckig6_off']:.3g}) "
            + " | ".join(
                f"{n} {row[n + '_s']:.5f} s ({row[n + '_s'] / row['ruckig_s']:.4f}x) "
                f"{row[n + '_ms']:.2f} ms worst {row[n + '_worst']:.5f}"
                for n in impls
            ),
            flush=True,
        )
    return rows


def summary(rows: list[dict], ref: str, impls: list[str]) -> None:
    for name in impls:
        ratio = [r[f"{name}_s"] / r[ref] for r in rows]
        ms = [r[f"{name}_ms"] for r in rows]
        worst = [r[f"{name}_worst"] for r in rows if f"{name}_worst" in r]
        print(
            f"  {name}: duration / {ref[:-2]} median {statistics.median(ratio):.4f} "
            f"max {max(ratio):.4f}; wall ms median {statistics.median(ms):.2f} "
            f"range {min(ms):.2f}-{max(ms):.2f}"
            + (f"; worst 20 kHz ratio {max(worst):.5f}" if worst else "")
        )


def curved_jerk_path(seed: int, axes: int = 3, keys: int = 6, family: str = "natural"):
    """A spline path (`family`: natural, C2; catmull-rom, C1, so a jerk-limited law stops at
    its inner keys) with random vel/acc/jerk limits (not a straight line)."""
    rng = np.random.default_rng(2000 + seed)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.5, 1.5, keys - 1))])
    q = np.cumsum(rng.normal(0, 50, (keys, axes)), axis=0)
    chans = "\n".join(
        f"  a{i}: {{limits: {{velocity: {rng.uniform(80, 300):.3f}, acceleration: "
        f"{rng.uniform(300, 1500):.3f}, jerk: {rng.uniform(2000, 20000):.3f}}}}}"
        for i in range(axes)
    )
    rows = "\n".join(
        "  - {t: " + f"{ti:.6f}, " + ", ".join(f"a{i}: {v:.6f}" for i, v in enumerate(r)) + "}"
        for ti, r in zip(t, q, strict=True)
    )
    text = f"interpolation: {{type: {family}}}\nchannels:\n{chans}\nkeyframes:\n{rows}\n"
    path = parse_path(text, f"curved-{seed}.yaml")
    kinds = ("velocity", "acceleration", "jerk")
    return path, build_curves(path), limits_of(path, kinds)


def curved_part(repeat: int, before, paths: int = 6, family: str = "natural") -> list[dict]:
    """Jerk-limited laws on curved paths. No reference library follows a path with jerk limits;
    the velocity + acceleration optimum (toppra, 10,000 points, scaled to fit) is a lower bound
    of any jerk-limited law on the same path, so duration / that bound over-states the gap."""
    rows = []
    for seed in range(paths):
        path, curves, (vel, acc, jerk) = curved_jerk_path(seed, family=family)
        impls = {"now": fastest_now}
        if before is not None:
            impls["before"] = before
        times = {name: [] for name in [*impls, "toppra1000"]}
        out = {}
        for _ in range(repeat):
            for name, mod in impls.items():
                dt, out[name] = timed(
                    lambda mod=mod, curves=curves: mod.fastest_curve(curves, RATE_HZ)
                )
                times[name].append(dt)
            dt, _ = timed(toppra_traj, curves, vel, acc, 1000)  # v + a only: its wall time
            times["toppra1000"].append(dt)
        ref = toppra_traj(curves, vel, acc, 10_000)
        bound = ref.duration * tight_factor(ref, (0, ref.duration), [vel, acc])
        row = {"seed": seed, "bound_s": bound,
               "toppra1000_ms": 1e3 * statistics.median(times["toppra1000"])}  # fmt: skip
        for name in impls:
            c = out[name]
            row[f"{name}_s"] = c.interval[1] - c.interval[0]
            row[f"{name}_ms"] = 1e3 * statistics.median(times[name])
            row[f"{name}_worst"] = worst_ratio(c.evaluate, c.interval, [vel, acc, jerk])
        rows.append(row)
        print(
            f"curved {family} {seed}: v+a bound {bound:.4f} s | "
            + " | ".join(
                f"{n} {row[n + '_s']:.4f} s ({row[n + '_s'] / bound:.3f}x) "
                f"{row[n + '_ms']:.1f} ms ({row[n + '_ms'] / row['toppra1000_ms']:.1f}x toppra) "
                f"worst {row[n + '_worst']:.6f}"
                for n in impls
            )
            + f" | toppra1000 (v+a) {row['toppra1000_ms']:.1f} ms",
            flush=True,
        )
    return rows


KEYED_HEAD = "interpolation: {type: natural, ends: natural}\ntiming: {mode: fastest, ends: keyed}"


def keyed_part(repeat: int) -> tuple[list[dict], list[dict]]:
    """Keyed ends (u' = 1 at both ends): velocity + acceleration on natural-ends paths against
    toppra with sd_start = sd_end = 1 (its s is our u), and jerk-limited straight lines keyed
    at half their folded speed limit against ruckig with those target velocities."""
    from motionpath.errors import MotionPathError
    from motionpath.timing.laws import timed_curve

    va = []
    for axes in (3, 6):
        for keys in (10, 100):
            for seed in range(4):
                path, curves, vel, acc = random_path(axes, keys, seed, KEYED_HEAD)
                try:
                    timed_curve(path, curves, RATE_HZ)
                except MotionPathError:  # a keyed end over a limit: refused, not a case
                    continue
                times = {"now": [], "toppra1000": []}
                for _ in range(repeat):
                    dt, ours = timed(timed_curve, path, curves, RATE_HZ)
                    times["now"].append(dt)
                    dt, tp = timed(toppra_keyed, curves, vel, acc, 1000)
                    times["toppra1000"].append(dt)
                dense = toppra_keyed(curves, vel, acc, 10_000)
                row = {
                    "case": f"{axes} axes, {keys} keys, seed {seed}",
                    "toppra10000_s": dense.duration,
                    "toppra10000_worst": worst_ratio(dense, (0, dense.duration), [vel, acc]),
                }
                for name, c, dur in (("now", ours, ours.interval[1] - ours.interval[0]),
                                     ("toppra1000", tp, tp.duration)):  # fmt: skip
                    row[f"{name}_s"] = dur
                    row[f"{name}_ms"] = 1e3 * statistics.median(times[name])
                    fn, span = (c.evaluate, c.interval) if name == "now" else (c, (0, dur))
                    row[f"{name}_worst"] = worst_ratio(fn, span, [vel, acc])
                va.append(row)
                print(
                    f"keyed {row['case']}: toppra10000 {dense.duration:.4f} s (worst "
                    f"{row['toppra10000_worst']:.4f}) | "
                    + " | ".join(
                        f"{n} {row[n + '_s']:.4f} s ({row[n + '_s'] / dense.duration:.4f}x) "
                        f"{row[n + '_ms']:.1f} ms worst {row[n + '_worst']:.4f}"
                        for n in ("now", "toppra1000")
                    ),
                    flush=True,
                )
    lines = []
    for seed in range(20):
        _, _, (q0, q1, vel, acc, jerk) = straight_move(seed)
        d = np.abs(q1 - q0)
        v_s, a_s, j_s = (float(np.min(lim / d)) for lim in (vel, acc, jerk))
        seconds = 2.0 / v_s  # keyed at half the folded speed limit
        vel, acc, jerk = vel.tolist(), acc.tolist(), jerk.tolist()
        chans = "".join(
            f"  a{i}: {{limits: {{velocity: {vel[i]!r}, acceleration: {acc[i]!r}, "
            f"jerk: {jerk[i]!r}}}}}\n" for i in range(q0.size)
        )  # fmt: skip
        keys = "".join(
            f"  - {{t: {t!r}, " + ", ".join(f"a{i}: {x!r}" for i, x in enumerate(q)) + "}\n"
            for t, q in ((0.0, q0.tolist()), (seconds, q1.tolist()))
        )
        text = ("interpolation: {type: linear}\ntiming: {mode: fastest, ends: keyed}\n"
                f"channels:\n{chans}keyframes:\n{keys}")  # fmt: skip
        path = parse_path(text, f"keyed-line-{seed}.yaml")
        curves = build_curves(path)
        times = {"now": [], "ruckig": []}
        for _ in range(repeat):
            dt, ours = timed(timed_curve, path, curves, RATE_HZ)
            times["now"].append(dt)
            dt, ref = timed(ruckig_keyed, v_s, a_s, j_s, 1 / seconds)
            times["ruckig"].append(dt)
        row = {
            "seed": seed,
            "ruckig_s": ref,
            "now_s": ours.interval[1] - ours.interval[0],
            "now_ms": 1e3 * statistics.median(times["now"]),
            "ruckig_ms": 1e3 * statistics.median(times["ruckig"]),
            "now_worst": worst_ratio(ours.evaluate, ours.interval, [vel, acc, jerk]),
        }
        lines.append(row)
        print(f"keyed line {seed}: ruckig {ref:.5f} s | now {row['now_s']:.5f} s "
              f"({row['now_s'] / ref:.6f}x) {row['now_ms']:.2f} ms worst {row['now_worst']:.5f}",
              flush=True)  # fmt: skip
    return va, lines


def toppra_keyed(curves, vel, acc, grid_points: int):
    """toppra's trajectory from and to sd = du/dt = 1 (the keyed velocity)."""
    return run_toppra(curves, vel, acc, grid_points).compute_trajectory(1.0, 1.0)


def ruckig_keyed(v: float, a: float, j: float, speed: float) -> float:
    """ruckig's duration for s in [0, 1] from ds/dt = speed to speed, zero acceleration."""
    from ruckig import InputParameter, Ruckig, Trajectory

    otg, inp, traj = Ruckig(1), InputParameter(1), Trajectory(1)
    inp.current_position, inp.target_position = [0.0], [1.0]
    inp.current_velocity, inp.target_velocity = [speed], [speed]
    inp.current_acceleration = inp.target_acceleration = [0.0]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [v], [a], [j]
    otg.calculate(inp, traj)
    return traj.duration


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--before", help="another copy of motionpath/timing/fastest.py to time")
    ap.add_argument("--part", choices=("va", "jerk", "curved", "keyed", "all"), default="all")
    ap.add_argument("--family", default="natural,catmull-rom",
                    help="the curved part's spline families (natural: C2; catmull-rom: C1, the "
                    "law stops at its keys)")  # fmt: skip
    args = ap.parse_args()
    before = load_module(args.before) if args.before else None
    import ruckig
    import toppra  # noqa: F401

    print(
        f"Python {platform.python_version()}, numpy {np.__version__}, ruckig {ruckig.__version__}"
    )
    impls = ["now"] + (["before"] if before else [])
    if args.part in ("va", "all"):
        rows = va_part(args.repeat, before)
        print("velocity + acceleration, against the 10,000-point toppra optimum:")
        summary(rows, "optimum_s", [*impls, "toppra1000"])
    if args.part in ("jerk", "all"):
        rows = jerk_part(args.repeat, before)
        print("with jerk, against ruckig on the straight line (1-DoF, folded limits):")
        summary(rows, "ruckig_s", impls)
        ratio6 = [r["ruckig6_s"] / r["ruckig_s"] for r in rows]
        bent = sum(r["ruckig6_off"] > 1e-6 for r in rows)
        print(
            f"  ruckig 6-DoF phase sync / straight line: min {min(ratio6):.4f} max "
            f"{max(ratio6):.4f}; {bent} of {len(rows)} leave the straight line (> 1e-6)"
        )
        print(f"  ruckig wall ms median {statistics.median(r['ruckig_ms'] for r in rows):.3f}")
    if args.part in ("curved", "all"):
        for family in args.family.split(","):
            rows = curved_part(args.repeat, before, family=family)
            print(f"with jerk on curved {family} paths, against the velocity + acceleration "
                  "optimum (a bound):")  # fmt: skip
            summary(rows, "bound_s", impls)
    if args.part in ("keyed", "all"):
        va, lines = keyed_part(args.repeat)
        print("keyed ends, velocity + acceleration, against toppra (10,000 points, sd = 1 at "
              "both ends):")  # fmt: skip
        summary(va, "toppra10000_s", ["now", "toppra1000"])
        print("keyed ends, jerk-limited straight lines, against ruckig (target velocities):")
        summary(lines, "ruckig_s", ["now", "ruckig"])


if __name__ == "__main__":
    main()

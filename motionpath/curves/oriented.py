"""A path's orientation under its time law: the columns `sample` adds, `check`'s reports.

`OrientedCurve(curves, timed)` sits next to any time curve of the path (the `PathCurves`
themselves or a retimed curve) and adds, after the channels' columns:

* produced (look-at) channels, like channels: `pan`, `tilt`, then `pan.vel`, ... up to the order
  asked, in deg, deg/s, deg/s^2, deg/s^3;
* per rotation group its output columns (`head.pan, head.tilt, head.roll`, `head.qx..qw`,
  `head.rx..rz`, or `head.<axis letters>`), and with derivatives its world angular velocity
  `head.wx..wz` and acceleration `head.alphax..alphaz` (deg/s, deg/s^2 when the group's
  `degrees` is true, else rad/s, rad/s^2).

Limits (`limit_reports`) are taken on the samples at rate_hz (dense, like every retimed
check); a step of the angular velocity at a key (a slerp's corner) is refused where an angular
acceleration limit is set, whatever the rate. Continuity (`rotation_knots`) is the
class of each rotation at each key in keyframe time: C0 when its angular velocity jumps, C1
when only its angular acceleration does, C2 where both are measured continuous.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motionpath.curves.rig_curve import Reconstruction, RigCurve
from motionpath.model.limits import ROTATION_KINDS, LimitReport, within
from motionpath.model.record import DictRecord
from motionpath.orientation.lookat_curve import LookAtCurve
from motionpath.orientation.rotation_curve import RotationCurve
from motionpath.sampling.samples import DERIVATIVE_NAMES, sample_count, sample_times

RELATIVE_TOLERANCE = 1e-8



class OrientedCurve:
    """Produced channels and rotation columns of `curves.path` under the time curve `timed`."""

    def __init__(self, curves, timed=None):
        self.curves = curves
        self.timed = curves if timed is None else timed
        path = curves.path
        self.rotations: tuple[RotationCurve, ...] = curves.rotations
        self.look_at = tuple(LookAtCurve(s, curves, self.timed) for s in path.look_at)
        self.produced = tuple(p for s in path.look_at for p in s.produced)
        # a `space: world` path: its rig's joints are produced channels too (rig_curve.py)
        self.rig: RigCurve | None = None
        world = getattr(path, "rig", None)
        if world is not None:
            by_name = {r.name: r for r in self.rotations}
            rotation = by_name.get(world.orientation) if world.orientation else None
            self.rig = RigCurve(world, curves, self.timed, rotation)
            self.produced += world.produced

    @property
    def interval(self) -> tuple[float, float]:
        return self.timed.interval

    @property
    def empty(self) -> bool:
        return not self.rotations and not self.produced

    @property
    def produced_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.produced)

    def units(self) -> dict[str, str]:
        """Unit per produced channel and rotation group name."""
        out = {p.name: p.unit for p in self.produced}
        out.update({r.name: r.group.unit for r in self.rotations})
        return out

    def evaluate_produced(self, time_s: np.ndarray, nu: int = 0) -> np.ndarray:
        """The nu-th derivative of the produced channels (N, P)."""
        t = np.atleast_1d(np.asarray(time_s, dtype=float))
        parts = [c.evaluate(t, nu) for c in self.look_at]
        if self.rig is not None:
            parts.append(self.rig.evaluate(t, nu))
        return np.hstack(parts) if parts else np.zeros((t.size, 0))

    def reconstruction(self, rate_hz: float) -> Reconstruction | None:
        """A world-space path's FK(IK(pose)) against its poses on the samples at rate_hz (None
        without a `rig:`)."""
        if self.rig is None:
            return None
        return self.rig.reconstruction(sample_times(self.interval, rate_hz))

    def rotation_values(self, time_s: np.ndarray, order: int = 0) -> list[np.ndarray]:
        """Per group: [output (N, width)] + [omega (N, 3), alpha (N, 3)] when order >= 1, in the
        group's units, under the time law."""
        t = np.atleast_1d(np.asarray(time_s, dtype=float))
        u, law = self.timed.time_law(t, 2 if order >= 1 else 0)
        out = []
        for r in self.rotations:
            cols = [r.output(u)]
            if order >= 1:
                omega_u, alpha_u = r.rates(law[0])
                u1, u2 = law[1][:, None], law[2][:, None]
                omega, alpha = omega_u * u1, alpha_u * u1**2 + omega_u * u2
                if r.group.degrees:
                    omega, alpha = np.degrees(omega), np.degrees(alpha)
                cols += [omega, alpha]
            out.append(cols)
        return out

    def names(self, order: int = 0) -> list[str]:
        """Column names added after the channels' (see the module docstring)."""
        names = list(self.produced_names)
        for nu in range(1, order + 1):
            names += [f"{n}.{DERIVATIVE_NAMES[nu]}" for n in self.produced_names]
        for r in self.rotations:
            names += r.group.output_columns()
            if order >= 1:
                names += r.group.rate_columns()
        return names

    def columns(self, time_s: np.ndarray, order: int = 0) -> np.ndarray:
        """The added columns (N, len(names(order)))."""
        t = np.atleast_1d(np.asarray(time_s, dtype=float))
        blocks = [self.evaluate_produced(t, nu) for nu in range(order + 1)]
        for cols in self.rotation_values(t, order):
            blocks += cols
        return np.hstack(blocks) if blocks else np.zeros((t.size, 0))

    def append(self, table: np.ndarray, order: int = 0) -> np.ndarray:
        """A sample table (N, 1 + ...) whose first column is t, with the added columns."""
        if self.empty:
            return table
        return np.hstack([table, self.columns(table[:, 0], order)])

    def rotation_limit_reports(self, rate_hz: float, chunk: int = 50_000) -> list[LimitReport]:
        """Angular velocity and acceleration limits of the rotation groups (magnitudes), worst
        case on the samples at rate_hz; a step of the angular velocity at a key (a C0 rotation,
        a slerp's corner) is refused where an angular acceleration limit is set, whatever the
        rate (`LimitReport.step`). (Produced channels are checked like channels, by the
        pre-flight.)"""
        wanted = [
            (j, r, kind)
            for j, r in enumerate(self.rotations)
            for kind in ROTATION_KINDS
            if getattr(r.group.limits, kind) is not None
        ]
        if not wanted:
            return []
        best: dict = {}
        n = sample_count(self.interval, rate_hz)
        for start in range(0, n, chunk):
            t = sample_times(self.interval, rate_hz, start, start + chunk)
            rv = self.rotation_values(t, 1)
            for j, r, kind in wanted:
                mag = np.linalg.norm(rv[j][1 if kind == "angular_velocity" else 2], axis=1)
                k = int(np.argmax(mag))
                _keep(best, (r.name, kind, "max"), float(mag[k]), float(t[k]), "max")
                if kind == "angular_acceleration":  # the scale of a step from rest
                    w = np.linalg.norm(rv[j][1], axis=1).max(initial=0.0)
                    _keep(best, (r.name, "omega", "max"), float(w), 0.0, "max")
        reports = []
        for j, r, kind in wanted:
            limit = getattr(r.group.limits, kind)
            value, time_s = best[(r.name, kind, "max")]
            step, key, note = 0.0, None, ""
            if kind == "angular_acceleration":
                jt, jump, key = self._worst_velocity_step(r)
                peak = best[(r.name, "omega", "max")][0]
                et, end_jump, end_key = self._end_velocity_step(j, peak)
                if end_jump > jump:  # the machine is at rest before the start, after the end
                    jt, jump, key = et, end_jump, end_key
                    note = (f"from rest at its {'start' if end_key == 0 else 'end'}: clamped "
                            "ends, or a time law with an ease, bring it to rest there")  # fmt: skip
                if jump > 0:  # a step of angular velocity: unbounded, whatever the rate
                    step, value, time_s = jump, np.inf, jt
            ok = not step and within(kind, limit, value)
            reports.append(LimitReport(r.name, kind, limit, value, time_s, ok, r.group.unit,
                                       step=step, key=key if step else None,
                                       note=note if step else ""))  # fmt: skip
        return reports

    def _end_velocity_step(self, j: int, peak: float) -> tuple[float, float, int]:
        """(time, |omega|, key) at the end of the stream where rotation j moves most (a stream
        starts and ends at rest: a step from rest there), |omega| 0 where it is at rest at both
        (below RELATIVE_TOLERANCE of its `peak` on the samples)."""
        t = np.array(self.interval, dtype=float)
        w = np.linalg.norm(self.rotation_values(t, 1)[j][1], axis=1)
        i = int(np.argmax(w))
        key = 0 if i == 0 else len(self.curves.path.keyframe_time_s) - 1
        jump = float(w[i]) if w[i] > RELATIVE_TOLERANCE * max(peak, 1e-300) else 0.0
        return float(t[i]), jump, key

    def _worst_velocity_step(self, r: RotationCurve) -> tuple[float, float, int | None]:
        """(time, |omega jump|, key) in the group's unit/s at the worst key where the angular
        velocity steps (class C0) under the time law (a law at rest there passes it); 0 when
        it steps nowhere."""
        knots = [k for k in rotation_knots_of(r, self.curves.path) if k.cls == "C0"]
        if not knots:
            return 0.0, 0.0, None
        u = np.array([k.time_s for k in knots])
        t = np.clip(self.timed.time_at(u), *self.interval)
        _, law = self.timed.time_law(t, 1)
        jumps = np.array([k.jumps["angular_velocity"] for k in knots]) * np.abs(law[1])
        i = int(np.argmax(jumps))
        return float(t[i]), float(jumps[i]), knots[i].keyframe


def _keep(best: dict, key, value: float, time_s: float, tag: str) -> None:
    old = best.get(key)
    if old is None or (value < old[0] if tag == "min" else value > old[0]):
        best[key] = (value, time_s)


@dataclass(frozen=True)
class RotationKnotReport(DictRecord):
    """One rotation at one key (keyframe time): class and |jumps| of its world angular velocity
    and acceleration (group units /s, /s^2)."""

    DICT_KEYS = {"cls": "class"}

    rotation: str
    time_s: float
    keyframe: int
    cls: str
    jumps: dict[str, float]


def rotation_knots_of(r: RotationCurve, path) -> list[RotationKnotReport]:
    """The class of rotation `r` at each of its keys inside the path (and a closed seam)."""
    lo, hi = path.interval
    keys = r.group.keys
    scale_u = np.linspace(lo, hi, 257)
    omega_s, alpha_s = r.rates(scale_u)
    scale = np.array([np.abs(omega_s).max(), np.abs(alpha_s).max()]) + 1e-300
    factor = np.degrees(1.0) if r.group.degrees else 1.0
    out = []
    for j, (u, kf) in enumerate(zip(keys.time_s, keys.keyframe, strict=True)):
        seam = path.closed and j == 0
        if not (lo < u < hi) and not seam:
            continue
        if seam:  # end of the last segment -> start of the first
            left = r.one_sided_rates(float(keys.time_s[-1]), "left")
        else:
            left = r.one_sided_rates(float(u), "left")
        right = r.one_sided_rates(float(u), "right")
        jumps = [float(np.linalg.norm(right[m] - left[m])) for m in (0, 1)]
        cls = "C2"
        for m, name in ((0, "C0"), (1, "C1")):
            size = max(scale[m], np.abs(left[m]).max(), np.abs(right[m]).max())
            if jumps[m] > RELATIVE_TOLERANCE * size:
                cls = name
                break
        out.append(
            RotationKnotReport(
                r.name,
                float(u),
                int(kf),
                cls,
                {
                    "angular_velocity": jumps[0] * factor,
                    "angular_acceleration": jumps[1] * factor,
                },
            )
        )
    return out


def rotation_knots(oriented: OrientedCurve) -> list[RotationKnotReport]:
    """Every rotation's class at every key, in time order."""
    path = oriented.curves.path
    reports = [k for r in oriented.rotations for k in rotation_knots_of(r, path)]
    return sorted(reports, key=lambda k: (k.time_s, k.rotation))

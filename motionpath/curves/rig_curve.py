"""A world-space camera move as the joints of its rig: the produced joint channels of a `rig:`.

`RigCurve(spec, curves, timed, rotation)` takes a `WorldRig` (`motionpath.model.world`) and:

* at construction, builds the camera's poses on a reference grid of `GRID_PER_INTERVAL` points
  per keyframe interval in keyframe time u (as `LookAtCurve` does), and solves them along the
  path (`motionpath.kinematics.solve_path`: one branch, angles unwrapped, from the `seed`). A
  target at the camera, a pose the rig cannot reach (with the miss) or one within the rig's
  singular margin (with the joint speed it would demand) is refused there, as an error at the
  file's `rig:` naming the time, so `check`, `sample`, `plot` and `stream` refuse before
  anything moves;
* at evaluation, solves the poses at the requested times independently (`Rig.ik`) with the
  reference joints interpolated at their keyframe time u: every sample takes the branch and
  turn of the reference grid whatever the time law or the chunking.

Derivatives (velocity, acceleration, jerk): the joints are a function Q(u) of keyframe time
(the IK of the pose the curves give at u), so q(t) = Q(u(t)) and the time law enters exactly by
the chain rule (q' = Q' u', q'' = Q'' u'^2 + Q' u'', q''' = Q''' u'^3 + 3 Q'' u' u'' + Q' u''',
with u's derivatives from the law, as `RetimedCurve` does for channels). Q's derivatives in u
are differences of the exact IK: the degree-4 polynomial through 5 values at spacing h_nu (1 ms,
2 ms, 5 ms of keyframe time for nu = 1, 2, 3), centred where there is room and shifted inside
the path's interval at its ends (one-sided there: the curves refuse times outside it). Error:
with the IK's rounding e (about 1e-13 of a joint's size) Q' is within ~2 e/h_1 + h_1^4 |Q^(5)|
/ 30, Q'' within ~6 e/h_2^2 + h_2^4 |Q^(6)| / 90, Q''' within ~3 e/h_3^3 + h_3^2 |Q^(5)| / 4
(about 1e-8 deg/s, 1e-5 deg/s^2 and 1e-4 deg/s^3 of rounding on a 100 deg joint), a few times
that at the ends; within 2 h of a knot where the camera's curves step in acceleration or jerk
the step is blurred over 4 h. Limits are checked on the samples at the check rate, like look-at
channels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motionpath.kinematics import (
    KinematicsError,
    Pose,
    pose_error,
    pose_looking_at,
    solve_path,
)
from motionpath.model.record import DictRecord
from motionpath.orientation.rotation_curve import GRID_PER_INTERVAL

#: time steps (s) of the differences for nu = 1, 2, 3 (see the module docstring)
STEPS_S = {1: 1e-3, 2: 2e-3, 3: 5e-3}
_OFFSETS = np.arange(-2, 3, dtype=float)
_FACT = np.array([1.0, 1.0, 2.0, 6.0, 24.0])
# V[k, m] = k^m / m!: the values of the basis s^m / m! at the 5 offsets
_VINV = np.linalg.inv(_OFFSETS[:, None] ** np.arange(5)[None, :] / _FACT[None, :])


def stencil_weights(s: np.ndarray, nu: int) -> np.ndarray:
    """(N, 5) weights of the nu-th derivative (per unit step) at offsets s (N,) in [-2, 2] of
    the degree-4 polynomial through samples at -2..2."""
    m = np.arange(5)
    p = m - nu
    basis = np.where(p >= 0, s[:, None] ** np.maximum(p, 0) / _FACT[np.maximum(p, 0)], 0.0)
    return basis @ _VINV


@dataclass(frozen=True)
class Reconstruction(DictRecord):
    """FK(IK(pose)) against the requested pose on the samples: the worst position error (the
    rig's length unit) and angle error (deg), and when."""

    rig: str
    samples: int
    position_error: float
    position_time_s: float
    angle_error_deg: float
    angle_time_s: float
    tolerance: float
    angle_tolerance_deg: float
    unit: str

    @property
    def ok(self) -> bool:
        return (
            self.position_error <= self.tolerance
            and self.angle_error_deg <= self.angle_tolerance_deg
        )

    def as_dict(self) -> dict:
        d = super().as_dict()
        d["ok"] = self.ok
        return d


class RigCurve:
    """The joint channels of one `WorldRig` under the time curve `timed` (over `curves`);
    `rotation` is the `RotationCurve` of the rig's `orientation` group (None for a look-at)."""

    def __init__(self, spec, curves, timed, rotation=None):
        self.spec = spec
        self.rig = spec.kinematics
        self.timed = timed
        self.curves = curves
        self.rotation = rotation
        path = curves.path
        self.path = path
        self._cam = [path.index_of(n) for n in spec.camera]
        self._tgt = [path.index_of(n) for n in spec.target] if spec.target else None
        self._roll = path.index_of(spec.roll) if spec.roll else None
        bp = path.keyframe_time_s
        frac = np.arange(GRID_PER_INTERVAL) / GRID_PER_INTERVAL
        u = np.r_[(bp[:-1, None] + np.diff(bp)[:, None] * frac[None, :]).ravel(), bp[-1]]
        when = self._times_of(u)
        try:
            pose = self._pose(curves.evaluate(u, 0), u, when)
            sol = solve_path(self.rig, pose, when, seed=spec.seed, refuse=False)
            problems = sol.problems()
        except KinematicsError as exc:
            raise self._error(exc) from None
        if problems:  # the earliest first (a singular pass often causes the miss after it)
            problems.sort(key=lambda e: e.index)
            raise self._error("; and ".join(str(e) for e in problems))
        self.solution = sol
        self._grid_u, self._ref = u, sol.joints
        self._cache: tuple | None = None

    def _times_of(self, u: np.ndarray) -> np.ndarray:
        """When the path passes keyframe times u under the time law (u itself if not monotone)."""
        try:
            t = np.asarray(self.timed.time_at(u), dtype=float)
        except Exception:  # a law without an inverse: name keyframe times
            return u
        return t if t.shape == u.shape and np.all(np.diff(t) > 0) else u

    def _error(self, exc: Exception | str):
        return self.path.error("rig", f"rig ({self.rig.describe()}): {exc}")

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.spec.produced)

    @property
    def interval(self) -> tuple[float, float]:
        return self.timed.interval

    def _pose(self, values: np.ndarray, u: np.ndarray, time_s=None) -> Pose:
        """Camera poses from channel values (N, C) at keyframe times u (N,)."""
        pos = values[:, self._cam]
        if self.rotation is not None:
            return Pose(pos, self.rotation.quats(u))
        target = values[:, self._tgt] if self._tgt is not None else np.asarray(self.spec.point)
        roll = values[:, self._roll] if self._roll is not None else 0.0
        return pose_looking_at(
            pos, target, roll, min_distance=self.spec.min_distance, time_s=time_s
        )

    def poses(self, time_s: np.ndarray) -> Pose:
        """The requested camera poses at times (N,) under the time law."""
        t = np.atleast_1d(np.asarray(time_s, dtype=float))
        u, _ = self.timed.time_law(t, 0)
        try:
            return self._pose(self.timed.evaluate(t, 0), u, t)
        except KinematicsError as exc:
            raise self._error(exc) from None

    def reference(self, u: np.ndarray) -> np.ndarray:
        """The reference joints (N, J) interpolated at keyframe times u."""
        return np.stack([np.interp(u, self._grid_u, c) for c in self._ref.T], axis=1)

    def joints_at(self, u: np.ndarray) -> np.ndarray:
        """Joints Q(u) (N, J) at keyframe times u (N,): IK of the poses there, on the
        reference's branch."""
        u = np.atleast_1d(np.asarray(u, dtype=float))
        try:
            pose = self._pose(self.curves.evaluate(u, 0), u, u)
        except KinematicsError as exc:
            raise self._error(exc) from None
        return self.rig.ik(pose, self.reference(u)).joints

    def joints(self, time_s: np.ndarray) -> np.ndarray:
        """Joints (N, J) at times (N,) under the time law."""
        u, _ = self.timed.time_law(np.atleast_1d(np.asarray(time_s, dtype=float)), 0)
        return self.joints_at(u)

    def evaluate(self, time_s: np.ndarray, nu: int = 0) -> np.ndarray:
        """The nu-th time derivative (N, J) of the joints (deg or length unit per s^nu)."""
        t = np.atleast_1d(np.asarray(time_s, dtype=float))
        c = self._cache  # sample() asks nu = 0..3 for one time array: share the work
        if c is None or c[0] is not t:
            c = self._cache = (t, {})
        if nu not in c[1]:
            c[1][nu] = self._derivative(t, nu)
        return c[1][nu]

    def _derivative(self, t: np.ndarray, nu: int) -> np.ndarray:
        if nu == 0:
            return self.joints(t)
        _, law = self.timed.time_law(t, nu)
        law = list(law) + [np.zeros_like(t)] * (4 - len(law))  # keyframe timing: u'(t) = 1, no more
        shared = self._cache[1]  # Q's u-derivatives at these times serve every nu
        for k in range(1, nu + 1):
            if ("u", k) not in shared:
                shared[("u", k)] = self.u_derivative(law[0], k)
        dq = [shared[("u", k)] for k in range(1, nu + 1)]
        u1, u2, u3 = (law[k][:, None] for k in (1, 2, 3))
        if nu == 1:
            return dq[0] * u1
        if nu == 2:
            return dq[1] * u1**2 + dq[0] * u2
        return dq[2] * u1**3 + 3 * dq[1] * u1 * u2 + dq[0] * u3

    def u_derivative(self, u: np.ndarray, nu: int) -> np.ndarray:
        """The nu-th derivative (N, J) of Q(u) in keyframe time, by differences of the IK."""
        lo, hi = self.path.interval
        h = min(STEPS_S[nu], (hi - lo) / 4.0)
        centre = np.clip(u, lo + 2 * h, hi - 2 * h)
        pts = np.clip(centre[None, :] + _OFFSETS[:, None] * h, lo, hi)  # (5, N)
        q = self.joints_at(pts.ravel()).reshape(5, u.size, -1)
        w = stencil_weights((u - centre) / h, nu)  # (N, 5)
        return np.einsum("nk,knj->nj", w, q) / h**nu

    def reconstruction(self, time_s: np.ndarray) -> Reconstruction:
        """FK of the joints at `time_s` against the requested poses (see `Reconstruction`)."""
        t = np.atleast_1d(np.asarray(time_s, dtype=float))
        q = self.evaluate(t, 0)
        miss, miss_deg = pose_error(self.rig.fk(q), self.poses(t))
        i, j = int(np.argmax(miss)), int(np.argmax(miss_deg))
        sol = self.solution
        return Reconstruction(
            self.rig.describe(), int(t.size), float(miss[i]), float(t[i]),
            float(miss_deg[j]), float(t[j]), sol.tolerance, sol.angle_tolerance_deg,
            self.spec.length_unit,
        )  # fmt: skip

"""Rotation families defined on the quaternion's four components, as glTF 2.0 defines them:

* ``hermite``: the component-wise cubic Hermite of the keys' quaternions as written (K, 4),
  with per-key in/out tangents (K, 4) in units per second, normalized after interpolation
  (glTF 2.0, Appendix C, "Cubic Spline Interpolation": ``v(t) = (2t^3 - 3t^2 + 1) v_k +
  t_d (t^3 - 2t^2 + t) b_k + (-2t^3 + 3t^2) v_k+1 + t_d (t^3 - t^2) a_k+1`` on the normalized
  segment time t, t_d the segment's duration, b_k the out-tangent of key k and a_k+1 the
  in-tangent of key k+1; "the result ... MUST be normalized"). Keys are used as written: no
  sign flipping (the glTF file decides the path), no normalization of the keys.
  Tangents not given (NaN) are the Catmull-Rom ones of the 4-vectors, the ends as `ends`.
* ``step``: each key held until the next (glTF's STEP), the last key at the last time.

Rates are exact (closed form): with n(t) the Hermite 4-vector, r = |n| and q = n / r,
q' = n'/r - n r'/r^2, q'' likewise; the world angular velocity is omega = 2 q' q* and the
angular acceleration alpha = 2 vec(q'' q*) (q' q'* is real). C1 in angular velocity where
in = out tangents (the normalization is smooth away from n = 0); a zero n raises.
"""

from __future__ import annotations

import numpy as np

from motionpath.errors import InputError
from motionpath.orientation import quaternion as qt
from motionpath.orientation.interpolate import one_sided_segment
from motionpath.splines.interval import check_in_interval
from motionpath.splines.tangents import TANGENT_ENDS, check_ends, kochanek_bartels_velocities

#: The families of this module.
KEY_FAMILIES = ("hermite", "step")


class QuaternionKeyCurve:
    """A `hermite` or `step` rotation through keys time_s (K,), values (K, 4) scalar-last,
    as written. velocity_in/velocity_out (K, 4) per second (hermite; NaN: Catmull-Rom).
    Same interface as `OrientationCurve`: call -> (N, 4) unit quaternions, rates in rad/s."""

    __slots__ = ("family", "closed", "time_s", "quats", "values", "v_in", "v_out")

    def __init__(
        self,
        time_s: np.ndarray,
        values: np.ndarray,
        family: str = "hermite",
        *,
        velocity_in: np.ndarray | None = None,
        velocity_out: np.ndarray | None = None,
        closed: bool = False,
        ends: str = "clamped",
    ):
        if family not in KEY_FAMILIES:
            raise InputError(f"unknown quaternion key family {family!r}")
        check_ends(ends, TANGENT_ENDS)
        t = np.array(time_s, dtype=float)
        v = np.array(values, dtype=float)
        if t.ndim != 1 or v.shape != (t.size, 4):
            raise InputError(
                f"keys must be time_s (K,) and values (K, 4); got {t.shape}, {v.shape}"
            )
        if t.size < (3 if closed else 2):
            raise InputError(f"a rotation curve needs at least {3 if closed else 2} keys")
        if not np.all(np.isfinite(t)) or not np.all(np.diff(t) > 0):
            raise InputError("key times `time_s` must be finite and strictly increasing")
        norms = np.linalg.norm(v, axis=1)
        if not np.all(np.isfinite(v)) or np.any(norms < 1e-9):
            raise InputError("key quaternions must be finite and non-zero")
        cr_out, cr_in = kochanek_bartels_velocities(t, v, 0.0, 0.0, 0.0, closed, ends)
        self.v_out = _given_or(velocity_out, cr_out)
        self.v_in = _given_or(velocity_in, cr_in)
        # the sides no segment uses (before the first key, after the last) mirror the other
        self.v_in[0] = np.where(np.isnan(self.v_in[0]), self.v_out[0], self.v_in[0])
        self.v_out[-1] = np.where(np.isnan(self.v_out[-1]), self.v_in[-1], self.v_out[-1])
        if family == "hermite":
            h = np.diff(t)[:, None]
            for k in range(t.size - 1):  # a segment through n = 0 has no rotation there
                _check_no_zero(v[k], v[k + 1], self.v_out[k] * h[k], self.v_in[k + 1] * h[k], k)
        self.family = family
        self.closed = closed
        self.time_s = t
        self.values = v
        self.quats = v / norms[:, None]
        for arr in (self.time_s, self.values, self.quats, self.v_in, self.v_out):
            arr.flags.writeable = False

    @property
    def interval(self) -> tuple[float, float]:
        return float(self.time_s[0]), float(self.time_s[-1])

    def __repr__(self) -> str:
        lo, hi = self.interval
        return f"QuaternionKeyCurve({self.family!r}, keys={self.time_s.size}, [{lo}, {hi}] s)"

    def _locate(self, time_s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.atleast_1d(np.asarray(time_s, dtype=float))
        if t.ndim != 1:
            raise InputError(f"`time_s` must be a scalar or 1-D, got shape {t.shape}")
        check_in_interval(t, self.interval, where="the rotation curve's interval")
        bp = self.time_s
        k = np.clip(np.searchsorted(bp, t, side="right") - 1, 0, bp.size - 2)
        h = bp[k + 1] - bp[k]
        return k, np.clip((t - bp[k]) / h, 0.0, 1.0), h

    def _n(self, k, s, h) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The Hermite 4-vector and its first two time derivatives (N, 4)."""
        s, hh = s[:, None], h[:, None]
        p0, p1 = self.values[k], self.values[k + 1]
        m0, m1 = self.v_out[k] * hh, self.v_in[k + 1] * hh
        s2, s3 = s * s, s * s * s
        n = (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * m0 + (-2 * s3 + 3 * s2) * p1
        n = n + (s3 - s2) * m1
        d1 = (6 * s2 - 6 * s) * p0 + (3 * s2 - 4 * s + 1) * m0 + (-6 * s2 + 6 * s) * p1
        d1 = (d1 + (3 * s2 - 2 * s) * m1) / hh
        d2 = (12 * s - 6) * p0 + (6 * s - 4) * m0 + (-12 * s + 6) * p1 + (6 * s - 2) * m1
        return n, d1, d2 / hh**2

    def __call__(self, time_s) -> np.ndarray:
        """Unit quaternions (N, 4) at times (N,) s."""
        k, s, h = self._locate(time_s)
        if self.family == "step":
            last = s >= 1.0
            return np.where(last[:, None], self.quats[k + 1], self.quats[k])
        n, _, _ = self._n(k, s, h)
        return n / np.linalg.norm(n, axis=1, keepdims=True)

    def _rates_at(self, k, s, h) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, world omega rad/s, world alpha rad/s^2), each (N, ...)."""
        if self.family == "step":
            q = self(self.time_s[k] + s * h)
            return q, np.zeros((k.size, 3)), np.zeros((k.size, 3))
        n, d1, d2 = self._n(k, s, h)
        r = np.linalg.norm(n, axis=1, keepdims=True)
        r1 = np.sum(n * d1, axis=1, keepdims=True) / r
        r2 = (
            np.sum(d1 * d1, axis=1, keepdims=True) + np.sum(n * d2, axis=1, keepdims=True) - r1**2
        ) / r
        q = n / r
        q1 = d1 / r - n * r1 / r**2
        q2 = d2 / r - 2 * d1 * r1 / r**2 - n * r2 / r**2 + 2 * n * r1**2 / r**3
        qc = qt.conjugate(q)
        omega = 2.0 * qt.multiply(q1, qc)[:, :3]
        alpha = 2.0 * qt.multiply(q2, qc)[:, :3]
        return q, omega, alpha

    def _frame(self, q, world, frame: str) -> np.ndarray:
        if frame == "world":
            return world
        if frame == "body":
            return qt.rotate(qt.conjugate(q), world)
        raise InputError(f"`frame` must be 'world' or 'body', got {frame!r}")

    def angular_velocity(self, time_s, frame: str = "world") -> np.ndarray:
        q, omega, _ = self._rates_at(*self._locate(time_s))
        return self._frame(q, omega, frame)

    def angular_acceleration(self, time_s, frame: str = "world") -> np.ndarray:
        q, _, alpha = self._rates_at(*self._locate(time_s))
        return self._frame(q, alpha, frame)

    def one_sided_rates(self, key: int, side: str, frame: str = "world"):
        k, s = one_sided_segment(key, side, self.time_s.size - 1)
        h = self.time_s[k + 1] - self.time_s[k]
        if self.family == "step":
            return np.zeros(3), np.zeros(3)
        q, omega, alpha = self._rates_at(k, s, h)
        return self._frame(q, omega, frame)[0], self._frame(q, alpha, frame)[0]


def _given_or(given, default: np.ndarray) -> np.ndarray:
    if given is None:
        return default.copy()
    g = np.array(given, dtype=float).reshape(default.shape)
    return np.where(np.isnan(g), default, g)


def _check_no_zero(p0, p1, m0, m1, k: int) -> None:
    """Refuse a segment whose Hermite 4-vector comes near zero (no rotation there), found on a
    fine grid: normalization would then be undefined or wildly fast."""
    s = np.linspace(0.0, 1.0, 257)[:, None]
    s2, s3 = s * s, s * s * s
    n = (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * m0 + (-2 * s3 + 3 * s2) * p1
    n = n + (s3 - s2) * m1
    if np.min(np.linalg.norm(n, axis=1)) < 1e-6 * max(np.linalg.norm(p0), np.linalg.norm(p1)):
        raise InputError(
            f"segment {k} of the quaternion Hermite passes through zero (keys of opposite sign?):"
            " it has no rotation there"
        )

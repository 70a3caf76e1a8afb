"""Rotation groups as curves in keyframe time u, and the time law they share with the channels.

`RotationCurve` wraps an `OrientationCurve` over the whole path interval: the orientation holds
its first key before it and its last key after it (rates zero there). Its sampled outputs
(pan/tilt/roll, Euler angles, rotation vectors, quaternions) are made continuous against a
reference: the output on a grid of `GRID_PER_INTERVAL` points per keyframe interval, unwrapped
along the grid (and shifted by whole turns so the first key reads as written). Any sample then
takes the branch (angle + k turns, or the rotation vector + 2 pi k about its axis) nearest the
reference interpolated at its u, so values do not depend on how the samples are chunked.

Under a time law u(t) (a time curve's `time_law`) the orientation is q(u(t)) and, with
omega_u, alpha_u the rates per unit u,  omega = omega_u u',  alpha = alpha_u u'^2 + omega_u u''.
"""

from __future__ import annotations

import numpy as np

from motionpath.model.rotation import RotationForm, RotationGroup
from motionpath.orientation import (
    KEY_FAMILIES,
    OrientationCurve,
    QuaternionKeyCurve,
    euler_from_quat,
    pan_tilt_roll_from_quat,
    rotvec_from_quat,
)
from motionpath.splines.interval import check_in_interval

GRID_PER_INTERVAL = 256


def key_curve(group: RotationGroup, closed: bool) -> OrientationCurve | QuaternionKeyCurve:
    """The orientation curve through a rotation group's keys (2 or more) as its interpolation
    says, over the keys' own interval; raises what `OrientationCurve` refuses."""
    k, interp = group.keys, group.interpolation
    if interp.type in KEY_FAMILIES:  # on the components as written (glTF's CUBICSPLINE, STEP)
        given = k.velocity_in.shape[0] == k.time_s.size
        return QuaternionKeyCurve(
            k.time_s,
            k.written if group.form.kind == "quaternion" else k.quats,
            interp.type,
            velocity_in=k.velocity_in if given else None,
            velocity_out=k.velocity_out if given else None,
            closed=closed,
            ends=interp.ends,
        )
    return OrientationCurve(
        k.time_s,
        k.quats,
        interp.type,
        tension=k.tension,
        continuity=k.continuity,
        bias=k.bias,
        closed=closed,
        ends=interp.ends,
    )


class RotationCurve:
    """A rotation group's orientation over `interval` (keyframe time u, s)."""

    def __init__(
        self,
        group: RotationGroup,
        interval: tuple[float, float],
        closed: bool,
        keyframe_time_s: np.ndarray,
    ):
        self.group = group
        self.interval = interval
        k = group.keys
        self.key_time_s = k.time_s
        self.curve: OrientationCurve | None = None
        if k.time_s.size >= 2:
            self.curve = key_curve(group, closed)
            self._first, self._last = self.curve.quats[0], self.curve.quats[-1]
        else:
            self._first = self._last = k.quats[0]
        bp = np.union1d(keyframe_time_s, k.time_s)
        frac = np.arange(GRID_PER_INTERVAL) / GRID_PER_INTERVAL
        grid = (bp[:-1, None] + np.diff(bp)[:, None] * frac[None, :]).ravel()
        self._grid_u = np.r_[grid, bp[-1]]
        self._grid_out = self._reference(self._grid_u)

    @property
    def name(self) -> str:
        return self.group.name

    def _check(self, u: np.ndarray) -> None:
        check_in_interval(u, self.interval, where="the path")

    def quats(self, u: np.ndarray) -> np.ndarray:
        """Orientations (N, 4) scalar-last at keyframe times u (N,)."""
        u = np.atleast_1d(np.asarray(u, dtype=float))
        self._check(u)
        out = np.empty((u.size, 4))
        before, after = u < self.key_time_s[0], u > self.key_time_s[-1]
        inside = ~(before | after)
        out[before], out[after] = self._first, self._last
        if self.curve is None:
            out[inside] = self._first
        elif inside.any():
            out[inside] = self.curve(u[inside])
        return out

    def rates(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World angular velocity (N, 3) rad per unit u and acceleration (N, 3) rad per u^2."""
        u = np.atleast_1d(np.asarray(u, dtype=float))
        self._check(u)
        omega, alpha = np.zeros((u.size, 3)), np.zeros((u.size, 3))
        inside = (u >= self.key_time_s[0]) & (u <= self.key_time_s[-1])
        if self.curve is not None and inside.any():
            omega[inside] = self.curve.angular_velocity(u[inside])
            alpha[inside] = self.curve.angular_acceleration(u[inside])
        return omega, alpha

    def one_sided_rates(self, u_key: float, side: str) -> tuple[np.ndarray, np.ndarray]:
        """World (omega, alpha) (3,) per unit u just left or right of a key time."""
        if self.curve is None or u_key < self.key_time_s[0] or u_key > self.key_time_s[-1]:
            return np.zeros(3), np.zeros(3)
        times = self.key_time_s
        j = int(np.argmin(np.abs(times - u_key)))
        if (side == "left" and j == 0) or (side == "right" and j == times.size - 1):
            return np.zeros(3), np.zeros(3)  # the hold outside the keys
        return self.curve.one_sided_rates(j, side, "world")

    def _principal(self, u: np.ndarray, form: RotationForm | None = None) -> np.ndarray:
        """The output form (N, width) in the group's units, principal branch."""
        form = form or self.group.output
        q = self.quats(u)
        deg = self.group.degrees
        if form.kind == "quaternion":
            return q
        if form.kind == "rotvec":
            r = rotvec_from_quat(q)
            return np.degrees(r) if deg else r
        if form.kind == "euler":
            return euler_from_quat(form.seq, q, degrees=deg)
        a = pan_tilt_roll_from_quat(q)
        return a if deg else np.radians(a)

    @property
    def _turn(self) -> float:
        return 360.0 if self.group.degrees else 2 * np.pi

    def _reference(self, u: np.ndarray) -> np.ndarray:
        out = self._principal(u)
        kind = self.group.output.kind
        turn = self._turn
        if kind in ("euler", "pan-tilt-roll"):
            out = np.unwrap(out, axis=0, period=turn)
            g = self.group
            if g.output == g.form:  # read the first key as written (350 stays 350, not -10)
                i0 = int(np.searchsorted(u, g.keys.time_s[0]))
                shift = np.round((g.keys.written[0] - out[i0]) / turn) * turn
                out = out + shift
        elif kind == "rotvec":
            for i in range(1, out.shape[0]):
                out[i] = _nearest_rotvec(out[i : i + 1], out[i - 1 : i], turn)[0]
        return out

    def output(self, u: np.ndarray) -> np.ndarray:
        """Continuous output columns (N, width) at keyframe times u (N,)."""
        u = np.atleast_1d(np.asarray(u, dtype=float))
        out = self._principal(u)
        kind = self.group.output.kind
        if kind == "quaternion":
            return out
        ref = np.stack(
            [np.interp(u, self._grid_u, self._grid_out[:, j]) for j in range(out.shape[1])], 1
        )
        if kind == "rotvec":
            return _nearest_rotvec(out, ref, self._turn)
        return out + np.round((ref - out) / self._turn) * self._turn


def _nearest_rotvec(r: np.ndarray, ref: np.ndarray, turn: float) -> np.ndarray:
    """Per row, the rotation vector of the same rotation as r (N, 3) nearest ref (N, 3):
    angle a about n equals a + k turn about n."""
    angle = np.linalg.norm(r, axis=1, keepdims=True)
    axis = np.where(angle > 1e-12, r / np.maximum(angle, 1e-300), ref)
    axis_norm = np.linalg.norm(axis, axis=1, keepdims=True)
    axis = np.where(axis_norm > 1e-12, axis / np.maximum(axis_norm, 1e-300), [[0.0, 0.0, 1.0]])
    best, best_d = r, np.linalg.norm(r - ref, axis=1)
    for k in (-2, -1, 1, 2):
        cand = (angle + k * turn) * axis
        d = np.linalg.norm(cand - ref, axis=1)
        better = d < best_d - 1e-12
        best = np.where(better[:, None], cand, best)
        best_d = np.where(better, d, best_d)
    return best


def build_rotation_curves(path) -> tuple[RotationCurve, ...]:
    """A `RotationCurve` per rotation group of `path` (empty without `rotations:`)."""
    return tuple(
        RotationCurve(g, path.interval, path.closed, path.keyframe_time_s)
        for g in getattr(path, "rotations", ())
    )

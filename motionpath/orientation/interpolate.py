"""`OrientationCurve`: rotation keys interpolated on the unit quaternion sphere.

Quaternions are scalar-last [x, y, z, w] (see `quaternion`). Keys are made shortest-arc first
(`shortest_arc`), so each segment turns by at most 180 degrees and the output never changes
sign between neighbouring samples. Families (continuity verified in tests, see
docs/orientation.md):

* ``slerp``: q_k exp(u log(q_k* q_k+1)). C0; constant angular velocity per segment, which jumps
  at the keys; angular acceleration zero inside segments.
* ``catmull-rom`` / ``kochanek-bartels``: a cubic Bezier on the sphere in Kim, Kim and Shin's
  cumulative form (SIGGRAPH 1995), q(u) = q_k exp(f1 r1/2) exp(f2 r2/2) exp(f3 r3/2) with the
  cumulative Bernstein functions f1 = 1-(1-u)^3, f2 = 3u^2-2u^3, f3 = u^3, whose end
  angular velocities are r1 * 3/h and r3 * 3/h. The key angular velocities come from the
  position families' rule, `kochanek_bartels_velocities`, applied in the tangent space: the
  "differences" between keys are the body-frame rotation vectors d_k = 2 log(q_k* q_k+1)
  (which are the same vector in the frames of q_k and q_k+1). So the chapter's Eq. 21 with each
  key's own t, c, b, the chapter's sign of c, Kochanek-Bartels' non-uniform time adjustment and
  the `natural`/`clamped` open ends all carry over unchanged. C1 in angular velocity when
  c = 0 (Catmull-Rom always); angular acceleration jumps at keys (not C2).
* ``squad`` (Shoemake 1987): slerp(slerp(q_k, q_k+1, u), slerp(s_k, s'_k+1, u), 2u(1-u)) with
  inner points chosen from the Catmull-Rom key angular velocities; for uniform key times these
  are Shoemake's s_k = q_k exp(-(log(q_k* q_k+1) + log(q_k* q_k-1))/4), for non-uniform times
  they are adjusted (separately for the two sides of a key) so the curve stays C1 in time.
  Angular acceleration jumps at keys.

Angular velocity and acceleration: exact (closed form) for slerp and the Bezier families;
squad uses a 7-point polynomial stencil on the local rotation vector inside one segment,
never across a key. Measured against the exact Bezier rates on random keys with segments of
up to 180 degrees: relative error (to the largest value on the curve) below 1e-11 for the
velocity and 1e-8 for the acceleration (`_STENCIL_STEP`; tests/test_orientation.py checks
it). A time exactly on a key belongs to the segment after it (the last key to the last
segment), like `PiecewiseCubic`.
"""

from __future__ import annotations

import numpy as np

from motionpath.errors import InputError
from motionpath.orientation import quaternion as qt
from motionpath.splines.interval import check_in_interval
from motionpath.splines.tangents import TANGENT_ENDS, check_ends, kochanek_bartels_velocities

FAMILIES = ("slerp", "catmull-rom", "kochanek-bartels", "squad")
FRAMES = ("world", "body")

#: Step of the squad derivative stencil in the segment parameter u (0..1).
_STENCIL_STEP = 1.0 / 256.0
_STENCIL_POINTS = 7


def one_sided_segment(key: int, side: str, last: int) -> tuple[np.ndarray, np.ndarray]:
    """(segment (1,), local parameter (1,)) of key index `key` of keys 0..last from `side`:
    "left" is the end of the segment before the key, "right" the start of the one after it."""
    if side not in ("left", "right"):
        raise InputError(f"`side` must be 'left' or 'right', got {side!r}")
    if not 0 <= key <= last or (side == "left" and key == 0) or (side == "right" and key == last):
        raise InputError(f"key {key} of 0..{last} has no segment on its {side}")
    return np.array([key - 1 if side == "left" else key]), np.array([float(side == "left")])


def _stencil_weights() -> np.ndarray:
    """Weights (shift, order 1..2, point) of 7-point stencils at offsets (j - shift) * step."""
    weights = np.empty((_STENCIL_POINTS, 2, _STENCIL_POINTS))
    for shift in range(_STENCIL_POINTS):
        offsets = np.arange(_STENCIL_POINTS) - shift
        vander = np.vander(offsets, _STENCIL_POINTS, increasing=True).T  # rows: powers
        for order in (1, 2):
            rhs = np.zeros(_STENCIL_POINTS)
            rhs[order] = float(np.prod(np.arange(1, order + 1)))
            weights[shift, order - 1] = np.linalg.solve(vander, rhs)
    return weights


_WEIGHTS = _stencil_weights()


class OrientationCurve:
    """Unit-quaternion curve through keys time_s (K,), quats (K, 4) scalar-last.

    tension/continuity/bias: per key (K,) or scalars, used by ``kochanek-bartels`` only
    (non-zero values with another family raise). closed: the last key must be the same
    rotation as the first and the tangents wrap round. ends: ``natural`` or ``clamped`` for
    open Bezier/squad curves (as the position families). Times outside the keys raise
    `OutOfRangeError`; nothing extrapolates.
    """

    __slots__ = ("family", "closed", "time_s", "quats", "_seg")

    def __init__(
        self,
        time_s: np.ndarray,
        quats: np.ndarray,
        family: str = "catmull-rom",
        *,
        tension: np.ndarray | float = 0.0,
        continuity: np.ndarray | float = 0.0,
        bias: np.ndarray | float = 0.0,
        closed: bool = False,
        ends: str = "natural",
    ):
        if family not in FAMILIES:
            raise InputError(
                f"unknown orientation interpolation {family!r}; known: {', '.join(FAMILIES)}"
            )
        check_ends(ends, TANGENT_ENDS)
        t = np.array(time_s, dtype=float)
        q = qt.as_quats(quats)
        if t.ndim != 1 or t.size != q.shape[0]:
            raise InputError(
                f"keys must be time_s (K,) and quats (K, 4); got {t.shape} and {q.shape}"
            )
        need = 3 if closed else 2
        if t.size < need:
            raise InputError(
                f"{'a closed' if closed else 'an'} orientation curve needs at "
                f"least {need} keys, got {t.size}"
            )
        if not np.all(np.isfinite(t)) or not np.all(np.diff(t) > 0):
            raise InputError("key times `time_s` must be finite and strictly increasing")
        if closed and abs(float(np.dot(q[0], q[-1]))) < 1.0 - 1e-9:
            gap_deg = float(np.degrees(qt.angle_between(q[0], q[-1])))
            raise InputError(
                "a closed orientation curve must end on the rotation it starts "
                f"with; the last key is {gap_deg:.6g} deg away from the first"
            )
        tcb = {}
        for name, value in (("tension", tension), ("continuity", continuity), ("bias", bias)):
            try:
                arr = np.broadcast_to(np.asarray(value, dtype=float), t.shape).copy()
            except ValueError as exc:
                raise InputError(
                    f"`{name}` must be a scalar or one value per key ({t.size})"
                ) from exc
            if not np.all(np.isfinite(arr)):
                raise InputError(f"`{name}` must be finite")
            if family != "kochanek-bartels" and np.any(arr != 0.0):
                raise InputError(f"`{name}` is only used by kochanek-bartels, not {family!r}")
            tcb[name] = arr
        q = qt.shortest_arc(q)
        t.flags.writeable = False
        q.flags.writeable = False
        self.family = family
        self.closed = closed
        self.time_s = t
        self.quats = q
        self._seg = _segments(family, t, q, tcb, closed, ends)

    @property
    def interval(self) -> tuple[float, float]:
        return float(self.time_s[0]), float(self.time_s[-1])

    def __repr__(self) -> str:
        lo, hi = self.interval
        return (
            f"OrientationCurve({self.family!r}, keys={self.time_s.size}, "
            f"interval=[{lo}, {hi}] s, closed={self.closed})"
        )

    def __call__(self, time_s: np.ndarray | float) -> np.ndarray:
        """Orientations (N, 4) scalar-last at times (N,) s."""
        k, u = self._locate(time_s)
        return self._evaluate(k, u)

    def angular_velocity(self, time_s: np.ndarray | float, frame: str = "world") -> np.ndarray:
        """Angular velocity (N, 3) rad/s, in world (fixed) or body (moving) coordinates."""
        k, u = self._locate(time_s)
        omega, _ = self._body_rates(k, u)
        return self._in_frame(k, u, omega, frame)

    def angular_acceleration(self, time_s: np.ndarray | float, frame: str = "world") -> np.ndarray:
        """Angular acceleration (N, 3) rad/s^2, d(omega)/dt, in world or body coordinates.

        The two are the same vector expressed in different axes: alpha_world = R alpha_body.
        """
        k, u = self._locate(time_s)
        _, alpha = self._body_rates(k, u)
        return self._in_frame(k, u, alpha, frame)

    def one_sided_rates(
        self, key: int, side: str, frame: str = "world"
    ) -> tuple[np.ndarray, np.ndarray]:
        """(angular velocity (3,) rad/s, angular acceleration (3,) rad/s^2) at key index `key`
        from `side`: "left" is the end of the segment before the key, "right" the start of the
        one after it (which is what calling the curve at the key's time gives)."""
        k, u = one_sided_segment(key, side, self.time_s.size - 1)
        omega, alpha = self._body_rates(k, u)
        return self._in_frame(k, u, omega, frame)[0], self._in_frame(k, u, alpha, frame)[0]

    # internals: segment index k (N,) and parameter u in [0, 1] (N,)

    def _locate(self, time_s: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        t = np.atleast_1d(np.asarray(time_s, dtype=float))
        if t.ndim != 1:
            raise InputError(f"`time_s` must be a scalar or 1-D, got shape {t.shape}")
        check_in_interval(t, self.interval, where="the orientation curve's interval")
        bp = self.time_s
        k = np.clip(np.searchsorted(bp, t, side="right") - 1, 0, bp.size - 2)
        u = np.clip((t - bp[k]) / (bp[k + 1] - bp[k]), 0.0, 1.0)
        return k, u

    def _in_frame(self, k, u, body: np.ndarray, frame: str) -> np.ndarray:
        if frame not in FRAMES:
            raise InputError(f"`frame` must be one of {FRAMES}, got {frame!r}")
        return body if frame == "body" else qt.rotate(self._evaluate(k, u), body)

    def _evaluate(self, k: np.ndarray, u: np.ndarray) -> np.ndarray:
        s = self._seg
        if self.family == "slerp":
            return qt.multiply(s["q"][k], qt.exp(u[:, None] * s["half"][k]))
        if self.family == "squad":
            return _squad(s, k, u)
        f1, f2, f3 = _cumulative_bernstein(u, 0)
        q = qt.multiply(s["q"][k], qt.exp(0.5 * f1[:, None] * s["r1"][k]))
        q = qt.multiply(q, qt.exp(0.5 * f2[:, None] * s["r2"][k]))
        return qt.multiply(q, qt.exp(0.5 * f3[:, None] * s["r3"][k]))

    def _body_rates(self, k: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Body angular velocity (N, 3) rad/s and acceleration (N, 3) rad/s^2."""
        h = self._seg["h"][k][:, None]
        if self.family == "slerp":
            omega_u = 2.0 * self._seg["half"][k]
            return omega_u / h, np.zeros_like(omega_u)
        if self.family == "squad":
            omega_u, alpha_u = self._stencil_rates(k, u)
        else:
            omega_u, alpha_u = _bezier_rates(self._seg, k, u)
        return omega_u / h, alpha_u / h**2

    def _stencil_rates(self, k: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rates per unit u from the local rotation vector phi(s) = 2 log(q(u)* q(u + s)).

        phi(0) = 0, phi'(0) = omega_body, phi''(0) = d omega_body / du (the cross terms of
        the expansion cancel at s = 0), so a polynomial stencil of phi gives both. The stencil
        is shifted so all its points stay inside segment k.
        """
        step = _STENCIL_STEP
        last = _STENCIL_POINTS - 1
        lowest = np.ceil((u + last * step - 1.0) / step - 1e-9)  # keeps u + offsets <= 1
        highest = np.floor(u / step + 1e-9)  # keeps u + offsets >= 0
        shift = np.clip(np.clip(last // 2, lowest, highest), 0, last).astype(int)
        offsets = (np.arange(_STENCIL_POINTS)[None, :] - shift[:, None]) * step  # (N, P)
        points = np.clip(u[:, None] + offsets, 0.0, 1.0)
        n = u.size
        q_points = self._evaluate(np.repeat(k, _STENCIL_POINTS), points.reshape(-1))
        q_points = q_points.reshape(n, _STENCIL_POINTS, 4)
        q_here = self._evaluate(k, u)[:, None, :]
        phi = 2.0 * qt.log(qt.multiply(qt.conjugate(q_here), q_points))  # (N, P, 3)
        w = _WEIGHTS[shift]  # (N, 2, P)
        omega = np.einsum("np,npc->nc", w[:, 0], phi) / step
        alpha = np.einsum("np,npc->nc", w[:, 1], phi) / step**2
        return omega, alpha


def _segments(family, t, q, tcb, closed, ends) -> dict[str, np.ndarray]:
    """Per-segment constants (S, ...) of each family, read-only."""
    h = np.diff(t)
    q0, q1 = q[:-1], q[1:]
    half = qt.log(qt.multiply(qt.conjugate(q0), q1))  # (S, 3), |.| <= pi/2 after shortest_arc
    seg: dict[str, np.ndarray] = {"h": h, "q": q0, "half": half}
    if family != "slerp":
        # pseudo-positions whose differences are the body rotation vectors d_k = 2 half_k
        pseudo = np.vstack([np.zeros(3), np.cumsum(2.0 * half, axis=0)])
        v_out, v_in = kochanek_bartels_velocities(
            t, pseudo, tcb["tension"], tcb["continuity"], tcb["bias"], closed, ends
        )
        w_out = v_out[:-1] * h[:, None]  # body rates per unit u leaving key k
        w_in = v_in[1:] * h[:, None]  # ... arriving at key k+1
        if family == "squad":
            s_out = qt.multiply(q0, qt.exp(0.25 * w_out - 0.5 * half))
            s_in = qt.multiply(q1, qt.exp(0.5 * half - 0.25 * w_in))
            seg.update(q1=q1, s_out=s_out, s_half=qt.log(qt.multiply(qt.conjugate(s_out), s_in)))
        else:
            r1, r3 = w_out / 3.0, w_in / 3.0
            a = qt.multiply(q0, qt.exp(0.5 * r1))
            b = qt.multiply(q1, qt.exp(-0.5 * r3))
            r2 = 2.0 * qt.log(qt.multiply(qt.conjugate(a), b))
            seg.update(r1=r1, r2=r2, r3=r3)
    for arr in seg.values():
        arr.flags.writeable = False
    return seg


def _cumulative_bernstein(u: np.ndarray, nu: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cumulative cubic Bernstein functions f1, f2, f3 (or their nu-th derivative) at u."""
    v = 1.0 - u
    if nu == 0:
        return 1.0 - v**3, 3.0 * u**2 - 2.0 * u**3, u**3
    if nu == 1:
        return 3.0 * v**2, 6.0 * u * v, 3.0 * u**2
    return -6.0 * v, 6.0 - 12.0 * u, 6.0 * u


def _bezier_rates(seg, k, u) -> tuple[np.ndarray, np.ndarray]:
    """Exact body rates per unit u of the cumulative Bezier form.

    With A_i = exp(f_i r_i / 2) and u_i = r_i seen from the body frame (rotated back through
    A_i+1 ... A_3): omega = sum f_i' u_i and d omega/du = sum f_i'' u_i
    + sum_{i<j} f_i' f_j' (u_i x u_j).
    """
    f = _cumulative_bernstein(u, 0)
    d1 = _cumulative_bernstein(u, 1)
    d2 = _cumulative_bernstein(u, 2)
    r1, r2, r3 = seg["r1"][k], seg["r2"][k], seg["r3"][k]
    a2_inv = qt.exp(-0.5 * f[1][:, None] * r2)
    a3_inv = qt.exp(-0.5 * f[2][:, None] * r3)
    u3 = r3
    u2 = qt.rotate(a3_inv, r2)
    u1 = qt.rotate(a3_inv, qt.rotate(a2_inv, r1))
    us = (u1, u2, u3)
    omega = sum(d1[i][:, None] * us[i] for i in range(3))
    alpha = sum(d2[i][:, None] * us[i] for i in range(3))
    for i, j in ((0, 1), (0, 2), (1, 2)):
        alpha = alpha + (d1[i] * d1[j])[:, None] * np.cross(us[i], us[j])
    return omega, alpha


def _squad(seg, k, u) -> np.ndarray:
    outer = qt.multiply(seg["q"][k], qt.exp(u[:, None] * seg["half"][k]))
    inner = qt.multiply(seg["s_out"][k], qt.exp(u[:, None] * seg["s_half"][k]))
    g = 2.0 * u * (1.0 - u)
    rel = qt.log(qt.multiply(qt.conjugate(outer), inner))
    return qt.multiply(outer, qt.exp(g[:, None] * rel))

"""Look-at channels as a curve in time: pan, tilt (and a locked roll) and their exact derivatives.

Angles: the camera convention of `motionpath.orientation.look_at` (pan = atan2(-d_x, d_y),
tilt = atan2(d_z, |d_xy|), d = target - camera), made continuous against a reference computed
by `look_at` itself on a grid of `GRID_PER_INTERVAL` points per keyframe interval in keyframe
time u (so its over-the-top choices are made on that grid, and every sample, whatever the time
law or chunking, takes the solution (pan + 360 k, tilt + 360 m) or (pan + 180 + 360 k,
180 - tilt + 360 m) nearest to the reference at its u).

Derivatives up to jerk are analytic, by the chain rule through atan2 with the position
channels' time derivatives (so any time law is included). With w = d_y - i d_x, pan = arg w
and, with g1 = w'/w, g2 = w''/w - g1^2, g3 = w'''/w - 3 w'' w'/w^2 + 2 g1^3, pan^(n) = Im g_n;
h = |w| has h' = h Re g1, h'' = h (Re g1^2 + Re g2), h''' = h (Re g1^3 + 3 Re g1 Re g2 + Re g3);
tilt = arg(h + i d_z) by the same formulas. The only error is rounding (tests compare with an
analytic orbit to 1e-9 and with finite differences). Exactly vertical samples (pan undefined)
hold the reference pan and have zero derivatives.
"""

from __future__ import annotations

import numpy as np

from motionpath.model.rotation import LookAt
from motionpath.orientation import look_at
from motionpath.orientation.rotation_curve import GRID_PER_INTERVAL


class LookAtCurve:
    """The produced channels of one `LookAt` under the time curve `timed` (over `curves`)."""

    def __init__(self, spec: LookAt, curves, timed):
        self.spec = spec
        self.timed = timed
        path = curves.path
        self._cam = [path.index_of(n) for n in spec.camera]
        self._tgt = [path.index_of(n) for n in spec.target] if spec.target else None
        bp = path.keyframe_time_s
        frac = np.arange(GRID_PER_INTERVAL) / GRID_PER_INTERVAL
        u = np.r_[(bp[:-1, None] + np.diff(bp)[:, None] * frac[None, :]).ravel(), bp[-1]]
        d = self._direction(curves.evaluate(u, 0))
        self._refuse_coincidence(path, u, d)
        ref = look_at(np.zeros_like(d), d, over_the_top=spec.over_the_top)
        self._grid_u, self._ref_pan, self._ref_tilt = u, ref.pan_deg, ref.tilt_deg
        self._cache: tuple | None = None

    def _refuse_coincidence(self, path, u: np.ndarray, d: np.ndarray) -> None:
        """The camera passing through its target has no direction to look: refuse it, at the
        file's `look_at`, with the first keyframe time u where it happens."""
        at = np.flatnonzero(np.linalg.norm(d, axis=1) == 0.0)
        if at.size:
            target = ", ".join(self.spec.target or [f"{v:g}" for v in self.spec.point])
            raise path.error(
                "look_at",
                f"look_at: at t={u[at[0]]:.4f} s the camera ({', '.join(self.spec.camera)}) is "
                f"at the target ({target}), so there is no direction to look; move the target "
                "off the camera's path",
            )

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.spec.produced)

    @property
    def interval(self) -> tuple[float, float]:
        return self.timed.interval

    def _direction(self, values: np.ndarray, nu: int = 0) -> np.ndarray:
        """d = target - camera (N, 3) (its nu-th derivative) from channel values (N, C)."""
        cam = values[:, self._cam]
        if self._tgt is not None:
            return values[:, self._tgt] - cam
        return (np.asarray(self.spec.point) - cam) if nu == 0 else -cam

    def evaluate(self, time_s: np.ndarray, nu: int = 0) -> np.ndarray:
        """The nu-th time derivative (N, produced) in deg/s^nu."""
        t = np.atleast_1d(np.asarray(time_s, dtype=float))
        c = self._cache  # sample() asks nu = 0..3 for one time array: compute all at once
        if c is None or c[0] is not t:
            c = self._cache = (t, self._all(t, 3))
        return c[1][nu]

    def _all(self, t: np.ndarray, order: int) -> list[np.ndarray]:
        u, _ = self.timed.time_law(t, 0)
        ds = [self._direction(self.timed.evaluate(t, k), k) for k in range(order + 1)]
        d = ds[0]
        w = [x[:, 1] - 1j * x[:, 0] for x in ds]
        h = np.abs(w[0])
        vertical = h <= 1e-9 * np.linalg.norm(d, axis=1)
        pan0 = np.degrees(np.angle(w[0]))
        tilt0 = np.degrees(np.arctan2(d[:, 2], h))
        ref_pan = np.interp(u, self._grid_u, self._ref_pan)
        ref_tilt = np.interp(u, self._grid_u, self._ref_tilt)
        pan0 = np.where(vertical, ref_pan, pan0)

        def near(a, ref):
            return a + np.round((ref - a) / 360.0) * 360.0

        pa, ta = near(pan0, ref_pan), near(tilt0, ref_tilt)
        pb, tb = near(pan0 + 180.0, ref_pan), near(180.0 - tilt0, ref_tilt)
        flipped = np.abs(pb - ref_pan) + np.abs(tb - ref_tilt) < np.abs(pa - ref_pan) + np.abs(
            ta - ref_tilt
        )
        pan = np.where(flipped, pb, pa)
        tilt = np.where(flipped, tb, ta)
        safe = np.where(vertical, 1.0, w[0])
        pan_d = _log_derivatives([safe, *w[1:]], order)
        hs = [np.where(vertical, 1.0, h)]
        a = [g.real for g in pan_d]
        if order >= 1:
            hs.append(hs[0] * a[0])
        if order >= 2:
            hs.append(hs[0] * (a[0] ** 2 + a[1]))
        if order >= 3:
            hs.append(hs[0] * (a[0] ** 3 + 3 * a[0] * a[1] + a[2]))
        v = [hs[k] + 1j * ds[k][:, 2] for k in range(order + 1)]
        tilt_d = _log_derivatives(v, order)
        sign = np.where(flipped, -1.0, 1.0)
        out = [self._stack(pan, tilt)]
        for k in range(order):
            dp = np.where(vertical, 0.0, np.degrees(pan_d[k].imag))
            dt = np.where(vertical, 0.0, sign * np.degrees(tilt_d[k].imag))
            out.append(self._stack(dp, dt, derivative=True))
        return out

    def _stack(self, pan: np.ndarray, tilt: np.ndarray, derivative: bool = False) -> np.ndarray:
        cols = [pan, tilt]
        if self.spec.roll is not None:
            roll = 0.0 if derivative else self.spec.roll_lock_deg
            cols.append(np.full_like(pan, roll))
        return np.stack(cols, axis=1)


def _log_derivatives(w: list[np.ndarray], order: int) -> list[np.ndarray]:
    """[(log w)', (log w)'', (log w)'''][:order] from w and its derivatives (complex (N,))."""
    out = []
    g1 = w[1] / w[0] if order >= 1 else None
    if order >= 1:
        out.append(g1)
    if order >= 2:
        out.append(w[2] / w[0] - g1**2)
    if order >= 3:
        out.append(w[3] / w[0] - 3 * w[2] * w[1] / w[0] ** 2 + 2 * g1**3)
    return out

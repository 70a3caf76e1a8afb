"""The backward and forward passes of time-optimal path parameterization over linear bounds.

Per grid interval k the bounds of `topp_bounds.HalfPlanes` on (y, z) = (x_k, x_{k+1}) (x =
u'^2) become lines:

* forward bounds: z <= fs y + fc (an acceleration band's upper side, velocity's mixed bound);
* backward bounds: y <= bs z + bc (an acceleration band's lower side on z, read as a bound on
  y), increasing in z, so evaluated at the largest z the rest of the path allows;
* caps on y or z alone (a band with beta = 0, velocity at either end);
* a pair of a forward bound and a lower bound on z (or z >= 0) crosses at some y: above it no
  z satisfies both, so that y caps x_k. With the pairs, the backward pass gives the exact
  largest controllable x_k of each interval's 2-variable problem, not a safe under-estimate.

The passes are sequential recurrences, so they run as a plain Python loop over floats. Before
it, numpy reduces each interval's lines to the ones that form their envelope on the range x can
take there (`envelope`: at most MAX_LINES, else all of them), so the loop does a few
multiply-adds per grid point. The caller checks the profile against every bound
(`HalfPlanes.ratio`) and repairs where one is exceeded.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motionpath.timing.topp_bounds import HalfPlanes

#: Lines kept per envelope before a grid interval keeps all of its lines.
MAX_LINES = 4
#: The intercept of an absent line (+BIG for a minimum, -BIG for a maximum): never extreme.
BIG = 1e300


def envelope(slope: np.ndarray, icpt: np.ndarray, x_max: np.ndarray, lower: bool = True):
    """The lines (`Envelope`) of min (lower=True) or max over L lines slope x + icpt (N, L) on
    [0, x_max] (N,): exactly the lines that form the envelope there, or all of them where more
    than MAX_LINES would.

    Start from the lines extreme at 0 and at x_max; a line that lies below the envelope
    of the kept ones anywhere does so at one of their crossings (the envelope is linear between
    them), so adding the lowest line at the worst crossing until none is lower gives it."""
    sign = 1.0 if lower else -1.0
    n = slope.shape[0]
    if slope.shape[1] == 0:
        zeros = np.zeros((n, 1))
        return Envelope(zeros, zeros + sign * BIG, np.ones(n, int), np.zeros(0, int), zeros, zeros)
    s, c = sign * slope, sign * icpt
    xm = x_max[:, None]
    keep = [np.argmin(c, axis=1), np.argmin(s * xm + c, axis=1)]
    todo = np.arange(n)
    exact = np.zeros(n, dtype=bool)
    while todo.size and len(keep) <= MAX_LINES:
        ks = np.stack([k[todo] for k in keep], axis=1)  # (M, W)
        st, ct = s[todo], c[todo]
        sk, ck = np.take_along_axis(st, ks, 1), np.take_along_axis(ct, ks, 1)
        i, j = np.triu_indices(ks.shape[1], 1)
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            t = (ck[:, i] - ck[:, j]) / (sk[:, j] - sk[:, i])  # (M, P) crossings
        t = np.clip(np.nan_to_num(t, nan=0.0, posinf=0.0, neginf=0.0), 0.0, x_max[todo, None])
        env = np.min(sk[:, None, :] * t[:, :, None] + ck[:, None, :], axis=2)  # (M, P)
        allv = st[:, None, :] * t[:, :, None] + ct[:, None, :]  # (M, P, L)
        low = np.min(allv, axis=2)
        gap = env - low
        bad = gap > 1e-10 * np.maximum(np.abs(env), np.abs(low))
        done = ~bad.any(axis=1)
        exact[todo[done]] = True
        todo, bad, gap, allv = todo[~done], bad[~done], gap[~done], allv[~done]
        worst = np.argmax(np.where(bad, gap, -1.0), axis=1)
        new = keep[0].copy()
        new[todo] = np.argmin(allv[np.arange(todo.size), worst], axis=1)
        keep.append(new)
    idx = np.sort(np.stack(keep, axis=1), axis=1)
    dup = np.concatenate([np.zeros((n, 1), bool), idx[:, 1:] == idx[:, :-1]], axis=1)
    idx = np.take_along_axis(idx, np.argsort(dup, axis=1, kind="stable"), 1)  # distinct first
    count = np.where(exact, (~dup).sum(axis=1), 0)
    return Envelope(
        np.take_along_axis(slope, idx, 1),
        np.take_along_axis(icpt, idx, 1),
        count,
        np.flatnonzero(~exact),
        slope,
        icpt,
    )


@dataclass(frozen=True)
class Envelope:
    """The kept lines slope x + icpt (N, W) of each row, the first count[r] of row r distinct
    (the rest repeat them); rows in `full` keep all of theirs (all_slope, all_icpt (N, L))."""

    slope: np.ndarray
    icpt: np.ndarray
    count: np.ndarray
    full: np.ndarray
    all_slope: np.ndarray
    all_icpt: np.ndarray

    def arrays(self, rows: np.ndarray | None = None):
        """(slope, icpt) of the kept lines, or all lines of `rows`."""
        if rows is None:
            return self.slope, self.icpt
        return self.all_slope[rows], self.all_icpt[rows]


def _lines(hp: HalfPlanes):
    """Forward lines z <= fs y + fc (N, 3A + V), backward lines y <= bs z + bc and lower lines
    z >= ls y + lc (N, 3A); absent lines (0, +BIG) (lower: (0, -BIG)).

    A band |alpha y + beta z| <= 1 with beta != 0 gives z <= (1 - s alpha y) / |beta| (s the
    sign of beta) and, where s alpha < 0, z >= (-s alpha y - 1) / |beta|, that is y <= (1 +
    |beta| z) / (-s alpha); velocity's mixed bound gives z <= (2 - w1 y) / w0."""
    al, be = hp.alpha, hp.beta
    sgn = np.where(be < 0, -1.0, 1.0)
    mag = np.abs(be)
    band = mag > 0
    inv = 1.0 / np.where(band, mag, 1.0)
    sa = sgn * al
    fs = np.where(band, -sa * inv, 0.0)
    fc = np.where(band, inv, BIG)
    low = band & (sa < 0)
    bs = np.where(low, mag / np.where(low, -sa, 1.0), 0.0)
    bc = np.where(low, 1.0 / np.where(low, -sa, 1.0), BIG)
    ls = np.where(low, -sa * inv, 0.0)
    lc = np.where(low, -inv, -BIG)
    w0, w1 = hp.w0, hp.w1
    moving = w0 > 0
    inv0 = 1.0 / np.where(moving, w0, 1.0)
    fs = np.concatenate([fs, np.where(moving, -w1 * inv0, 0.0)], axis=1)
    fc = np.concatenate([fc, np.where(moving, 2 * inv0, BIG)], axis=1)
    return (fs, fc), (bs, bc), (ls, lc)


def _caps(hp: HalfPlanes, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Caps (N,) on y and on z alone: bands with beta = 0 (|alpha| y <= 1), w0 y <= 1 (and the
    mixed bound where w0 = 0), w1 z <= 1."""
    with np.errstate(divide="ignore"):
        y_cap = np.full(n, np.inf)
        if hp.alpha.shape[1]:
            only_y = (hp.beta == 0) & (hp.alpha != 0)
            y_cap = np.where(only_y, 1.0 / np.where(only_y, np.abs(hp.alpha), 1.0), np.inf)
            y_cap = y_cap.min(axis=1)
        z_cap = np.full(n, np.inf)
        if hp.w0.shape[1]:
            mixed_y = np.where(hp.w0 == 0, 2.0 / hp.w1, np.inf)  # w0 = 0: w1 y <= 2 alone
            y_cap = np.minimum(y_cap, np.minimum(1.0 / hp.w0, mixed_y).min(axis=1))
            z_cap = (1.0 / hp.w1).min(axis=1)
    return y_cap, z_cap


def _pair_caps(fs, fc, ls, lc) -> np.ndarray:
    """Largest y (N,) at which every lower line, and z >= 0, stays below every forward line."""
    zero = np.zeros((ls.shape[0], 1))
    ls, lc = np.concatenate([ls, zero], axis=1), np.concatenate([lc, zero], axis=1)
    ds = ls[:, None, :] - fs[:, :, None]
    dc = fc[:, :, None] - lc[:, None, :]
    with np.errstate(over="ignore"):
        y = np.where(ds > 0, dc / np.where(ds > 0, ds, 1.0), np.inf)
    return y.reshape(y.shape[0], -1).min(axis=1)


def _pair_caps_of(fwd: Envelope, low: Envelope) -> np.ndarray:
    """`_pair_caps` over the envelopes' lines, all lines for their inexact rows."""
    caps = _pair_caps(*fwd.arrays(), *low.arrays())
    rows = np.union1d(fwd.full, low.full)
    if rows.size:
        caps[rows] = _pair_caps(*fwd.arrays(rows), *low.arrays(rows))
    return caps


def _pass_rows(env: Envelope) -> tuple[list, list]:
    """Per row its kept slopes and intercepts as float lists (all its present lines for inexact
    rows)."""
    count = env.count.tolist()
    slopes = [row[:m] for row, m in zip(env.slope.tolist(), count, strict=True)]
    icpts = [row[:m] for row, m in zip(env.icpt.tolist(), count, strict=True)]
    if env.full.size:
        rows = env.full.tolist()
        for r, sl, cl in zip(
            rows, env.all_slope[rows].tolist(), env.all_icpt[rows].tolist(), strict=True
        ):
            keep = [i for i, c in enumerate(cl) if -BIG < c < BIG]
            slopes[r], icpts[r] = [sl[i] for i in keep], [cl[i] for i in keep]
    return slopes, icpts


def reach(hp: HalfPlanes, cap: np.ndarray) -> np.ndarray:
    """x (N+1,) of the fastest profile under the half-planes and caps (cap[0] = cap[-1] = 0 for a
    path from rest to rest): the backward pass, then the forward pass."""
    (fs, fc), (bs, bc), (ls, lc) = _lines(hp)
    cap = cap.copy()
    y_cap, z_cap = _caps(hp, cap.size - 1)
    cap[:-1] = np.minimum(cap[:-1], y_cap)
    cap[1:] = np.minimum(cap[1:], z_cap)
    fwd = envelope(fs, fc, cap[:-1], lower=True)
    low = envelope(ls, lc, cap[:-1], lower=False)
    cap[:-1] = np.minimum(cap[:-1], _pair_caps_of(fwd, low))
    cap = np.maximum(cap, 0.0)
    bwd = envelope(bs, bc, cap[1:], lower=True)
    caps = cap.tolist()
    slopes, icpts = _pass_rows(bwd)
    z = caps[-1]
    back = [z]
    for y, sl, cl in zip(caps[-2::-1], slopes[::-1], icpts[::-1]):  # noqa: B905 - equal lengths
        for s, c in zip(sl, cl):  # noqa: B905
            v = s * z + c
            if v < y:
                y = v
        z = y if y > 0.0 else 0.0
        back.append(z)
    back.reverse()
    slopes, icpts = _pass_rows(fwd)
    y = back[0]
    x = [y]
    for z, sl, cl in zip(back[1:], slopes, icpts):  # noqa: B905
        for s, c in zip(sl, cl):  # noqa: B905
            v = s * y + c
            if v < z:
                z = v
        y = z if z > 0.0 else 0.0
        x.append(y)
    return np.array(x)

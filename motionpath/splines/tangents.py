"""Tangent rules of the spline families; each returns velocities (unit/s) for the Hermite core.

Conventions (documented in docs/splines.md):

* Kochanek-Bartels follows the chapter's Eq. 21 with each key's own (t, c, b): the velocity leaving
  key k uses the chapter's P'(0) and the velocity arriving at key k the chapter's P'(1) (index
  shifted),
  both with key k's parameters. Note the chapter's sign of c is the opposite of the `splines`
  library.
* Non-uniform key times: Kochanek and Bartels' adjustment. In the unit parameter of the adjacent
  segments the outgoing tangent is scaled by 2*h_next/(h_prev+h_next) and the incoming one by
  2*h_prev/(h_prev+h_next); as velocities this is v = 2*D/(h_prev + h_next), D being the chapter's
  tangent. With uniform steps h it is D/h (the chapter's formula exactly); with c = 0, v_in = v_out,
  so the curve is C1 in time.
* Open ends (no p_-1, p_n+1): `natural` sets the end velocity so the acceleration at the end key is
  zero (2 v_0 + v_1 = 3 (p_1 - p_0)/h_0, as the natural spline's end), `clamped` sets it to zero
  (start and stop at rest).
* Closed paths: the neighbours wrap around, p_-1 = p_n-1 - offset and p_n+1 = p_1 + offset with
  offset = p_n - p_0 (zero for a true loop, 360 deg for a turntable that keeps turning).
"""

from __future__ import annotations

import numpy as np

from motionpath.errors import InputError

#: The end rules of open curves (see above; `rest`: zero velocity and acceleration, by
#: `motionpath.splines.rest_ends` on a clamped curve).
ENDS = ("natural", "clamped", "rest")
#: The end rules of the tangent rules themselves (rotation curves have no `rest`).
TANGENT_ENDS = ("natural", "clamped")


def check_keys(
    time_s: np.ndarray, values: np.ndarray, closed: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """Validate the keys of a curve -> (time_s (K,), values (K, axes)) as float arrays.

    time_s must be 1-D and strictly increasing, values (K,) or (K, axes), with at least 2 keys
    (3 if `closed`); raises `InputError` naming what is wrong."""
    t = np.asarray(time_s, dtype=float)
    p = np.asarray(values, dtype=float)
    if p.ndim == 1:
        p = p[:, None]
    if t.ndim != 1 or p.ndim != 2 or p.shape[0] != t.size:
        raise InputError(
            f"keys must be time_s (K,) and values (K, axes); got {t.shape} and {p.shape}"
        )
    if t.size < (3 if closed else 2):
        raise InputError(
            f"{'a closed' if closed else 'a'} curve needs at least "
            f"{3 if closed else 2} keys, got {t.size}"
        )
    if not np.all(np.diff(t) > 0):
        raise InputError("key times must be strictly increasing")
    return t, p


def check_ends(ends: str, allowed: tuple[str, ...] = ENDS) -> None:
    """Raise `InputError` unless `ends` is one of `allowed` (default `ENDS`)."""
    if ends not in allowed:
        raise InputError(f"`ends` must be one of {', '.join(allowed)}, got {ends!r}")


def _neighbours(time_s: np.ndarray, values: np.ndarray, closed: bool):
    """Previous/next key values and step sizes for every key; NaN at open ends."""
    t, p = time_s, values
    n = t.size - 1
    prev_p = np.full_like(p, np.nan)
    next_p = np.full_like(p, np.nan)
    h_prev = np.full(t.size, np.nan)
    h_next = np.full(t.size, np.nan)
    prev_p[1:], next_p[:-1] = p[:-1], p[1:]
    h_prev[1:] = h_next[:-1] = np.diff(t)
    if closed:
        offset = p[n] - p[0]
        prev_p[0] = p[n - 1] - offset
        h_prev[0] = t[n] - t[n - 1]
        next_p[n] = p[1] + offset
        h_next[n] = t[1] - t[0]
    return prev_p, next_p, h_prev, h_next


def kochanek_bartels_velocities(
    time_s: np.ndarray,
    values: np.ndarray,
    tension: np.ndarray,
    continuity: np.ndarray,
    bias: np.ndarray,
    closed: bool = False,
    ends: str = "clamped",
) -> tuple[np.ndarray, np.ndarray]:
    """(velocity_out, velocity_in), each (K, axes), from per-key t, c, b (K,) by Eq. 21."""
    t, p = check_keys(time_s, values, closed)
    tcb = [
        np.broadcast_to(np.asarray(x, dtype=float), t.shape)[:, None]
        for x in (tension, continuity, bias)
    ]
    ten, con, bia = tcb
    prev_p, next_p, h_prev, h_next = _neighbours(t, p, closed)
    back = p - prev_p  # p_k - p_k-1
    fwd = next_p - p  # p_k+1 - p_k
    half = 0.5 * (1.0 - ten)
    d_out = half * ((1 + bia) * (1 - con) * back + (1 - bia) * (1 + con) * fwd)
    d_in = half * ((1 + bia) * (1 + con) * back + (1 - bia) * (1 - con) * fwd)
    scale = (2.0 / (h_prev + h_next))[:, None]
    v_out, v_in = d_out * scale, d_in * scale
    if not closed:
        _open_ends(t, p, v_out, v_in, ends)
    return v_out, v_in


def _open_ends(t: np.ndarray, p: np.ndarray, v_out: np.ndarray, v_in: np.ndarray, ends: str):
    """Fill v_out[0] and v_in[-1] in place by the end rule."""
    check_ends(ends)
    n = t.size - 1
    if ends in ("clamped", "rest"):
        v_out[0] = 0.0
        v_in[n] = 0.0
        return
    slope_first = (p[1] - p[0]) / (t[1] - t[0])
    slope_last = (p[n] - p[n - 1]) / (t[n] - t[n - 1])
    if n == 1:  # both ends natural: the straight line
        v_out[0] = v_in[1] = slope_first
        return
    v_out[0] = 0.5 * (3.0 * slope_first - v_in[1])
    v_in[n] = 0.5 * (3.0 * slope_last - v_out[n - 1])


def natural_velocities(
    time_s: np.ndarray, values: np.ndarray, closed: bool = False, ends: str = "clamped"
) -> np.ndarray:
    """Key velocities (K, axes) of the C2 cubic spline ("Spline Representations", section 7) by a
    tridiagonal solve.

    Interior rows: h_k m_k-1 + 2 (h_k-1 + h_k) m_k + h_k-1 m_k+1 = 3 (h_k d_k-1 + h_k-1 d_k),
    with d the chord slopes. `natural` ends: zero acceleration; `clamped`: zero velocity;
    closed: periodic (cyclic system; the last key repeats the first up to a constant offset).
    """
    t, p = check_keys(time_s, values, closed)
    check_ends(ends)
    h = np.diff(t)
    slope = np.diff(p, axis=0) / h[:, None]
    if closed:
        return _periodic_velocities(h, slope)
    k = t.size
    sub = np.zeros(k)
    diag = np.zeros(k)
    sup = np.zeros(k)
    rhs = np.zeros_like(p)
    sub[1:-1] = h[1:]
    diag[1:-1] = 2.0 * (h[:-1] + h[1:])
    sup[1:-1] = h[:-1]
    rhs[1:-1] = 3.0 * (h[1:, None] * slope[:-1] + h[:-1, None] * slope[1:])
    if ends == "natural":  # (rest: clamped, then the end pieces of `rest_ends`)
        diag[0], sup[0], rhs[0] = 2.0, 1.0, 3.0 * slope[0]
        sub[-1], diag[-1], rhs[-1] = 1.0, 2.0, 3.0 * slope[-1]
    else:
        diag[0] = diag[-1] = 1.0
        rhs[0] = rhs[-1] = 0.0
    return solve_tridiagonal(sub, diag, sup, rhs)


def _periodic_velocities(h: np.ndarray, slope: np.ndarray) -> np.ndarray:
    """Periodic spline: n unknowns for keys 0..n-1, key n repeats key 0."""
    n = h.size
    h_prev = np.roll(h, 1)  # h_k-1 (wrapping)
    slope_prev = np.roll(slope, 1, axis=0)
    a = np.zeros((n, n))
    idx = np.arange(n)
    a[idx, idx] += 2.0 * (h_prev + h)
    np.add.at(a, (idx, (idx - 1) % n), h)
    np.add.at(a, (idx, (idx + 1) % n), h_prev)
    rhs = 3.0 * (h[:, None] * slope_prev + h_prev[:, None] * slope)
    m = np.linalg.solve(a, rhs) if n <= 512 else _cyclic_solve(a, rhs)
    return np.vstack([m, m[:1]])


def _cyclic_solve(a: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Sherman-Morrison solve of a cyclic tridiagonal system given as a dense matrix."""
    n = a.shape[0]
    sub = np.r_[0.0, a[np.arange(1, n), np.arange(n - 1)]]
    sup = np.r_[a[np.arange(n - 1), np.arange(1, n)], 0.0]
    diag = a.diagonal().copy()
    alpha, beta = a[n - 1, 0], a[0, n - 1]
    gamma = -diag[0]
    diag[0] -= gamma
    diag[-1] -= alpha * beta / gamma
    x = solve_tridiagonal(sub, diag, sup, rhs)
    u = np.zeros((n, 1))
    u[0], u[-1] = gamma, alpha
    z = solve_tridiagonal(sub, diag, sup, u)
    factor = (x[0] + beta * x[-1] / gamma) / (1.0 + z[0] + beta * z[-1] / gamma)
    return x - z * factor[None, :]


def solve_tridiagonal(sub: np.ndarray, diag: np.ndarray, sup: np.ndarray, rhs: np.ndarray):
    """Thomas algorithm, vectorized over the columns of rhs (K, axes); sub[0], sup[-1] unused."""
    k = diag.size
    c = np.zeros(k)
    d = np.zeros_like(rhs, dtype=float)
    c[0] = sup[0] / diag[0]
    d[0] = rhs[0] / diag[0]
    for i in range(1, k):
        denom = diag[i] - sub[i] * c[i - 1]
        c[i] = sup[i] / denom
        d[i] = (rhs[i] - sub[i] * d[i - 1]) / denom
    x = np.empty_like(d)
    x[-1] = d[-1]
    for i in range(k - 2, -1, -1):
        x[i] = d[i] - c[i] * x[i + 1]
    return x

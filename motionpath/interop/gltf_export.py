"""A path as an animated glTF 2.0 camera (`export_gltf`), exact where the curve allows it.

The camera's parts are chosen as for a .chan (`motionpath.interop.tables.camera_columns`):
translation from a group of 3 channels, orientation from a rotation group (or none), vfov
from a channel. They are converted to glTF's frame (metres, +Y up, camera looking down -Z) by
the inverse of the import's maps (`up`, `units`; docs/interop.md).

What is exact and what is resampled (the summary returned says which happened):

* translation and vfov under keyframe timing: every segment of our `PiecewiseCubic` is one
  CUBICSPLINE segment (value and velocity at both ends determine a cubic), so the keys are
  the union of the three channels' breakpoints with the one-sided velocities as in/out
  tangents: exact. All-linear channels are written LINEAR, all-step ones STEP (exact too);
* rotations: `slerp` -> LINEAR (the spec's slerp is ours), `hermite` / `step` (the quaternion
  families of glTF) -> CUBICSPLINE / STEP: exact. `catmull-rom`, `kochanek-bartels` and
  `squad` are not cubic in the quaternion: they are resampled at `rate_hz` as CUBICSPLINE
  keys with the exact derivative q' = (omega q) / 2 as tangents; the largest angle between
  our curve and the glTF's (measured midway between the samples) is reported;
* under a time law (`timing:` arclength or fastest) everything is resampled that way.

Values go through float32 accessors (the spec's only float type); the float64 originals ride
along in each sampler's extras for `motionpath import` (motionpath.io.gltf).
"""

from __future__ import annotations

import numpy as np

from motionpath.errors import InputError
from motionpath.interop.tables import FrameSampler, camera_columns
from motionpath.io.gltf import Z_UP, SamplerData, gltf_bytes, metres_per
from motionpath.model.path import Path
from motionpath.orientation import quaternion as qt
from motionpath.orientation.conversions import quat_from_matrix
from motionpath.splines import PiecewiseCubic

DEFAULT_RESAMPLE_HZ = 100.0
DEFAULT_YFOV_DEG = 40.0
EXACT_ROTATIONS = {"slerp": "LINEAR", "hermite": "CUBICSPLINE", "step": "STEP"}


def _frame_maps(up: str, units: str):
    if up not in ("y", "z"):
        raise InputError(f"--up must be y or z, got {up!r}")
    world = Z_UP if up == "z" else np.eye(3)
    to_gltf = world.T * metres_per(units)  # p_gltf = world^-1 p / scale, world orthogonal
    qw = quat_from_matrix(world[None])[0]
    return to_gltf, qw


def _to_gltf_quat(q: np.ndarray, qw: np.ndarray) -> np.ndarray:
    """q_gltf = qw* q qw (the inverse of the import's qw q qw*): linear, tangents too."""
    a = np.broadcast_to(qt.conjugate(qw[None])[0], q.shape)
    return qt.multiply(qt.multiply(a, q), np.broadcast_to(qw, q.shape))


def cubic_keys(curves: list[PiecewiseCubic]):
    """(times (K,), values (K, A), in velocities (K, A), out velocities (K, A)) of curves over
    the same interval, at the union of their breakpoints: the exact Hermite form."""
    bp = np.unique(np.concatenate([c.breakpoints for c in curves]))
    values = np.hstack([c(bp) for c in curves])
    v_out = np.hstack([c(bp, 1) for c in curves])  # a time on a knot belongs to the right
    v_in = v_out.copy()
    for j, c in enumerate(curves):
        inner = np.searchsorted(c.breakpoints, bp[1:])  # index of bp in c's knots, or next
        for i, t in enumerate(bp[1:], start=1):
            k = inner[i - 1]
            if k < c.breakpoints.size and c.breakpoints[k] == t:
                v_in[i, j] = c.one_sided(k, 1, "left")[0]
        v_out[-1, j] = v_in[-1, j]
    # the value at each knot from the left must equal the right (C0): else no Hermite form
    for c in curves:
        for k in range(1, c.breakpoints.size - 1):
            left = c.one_sided(k, 0, "left")[0]
            right = c.one_sided(k, 0, "right")[0]
            if abs(left - right) > 1e-12 * max(1.0, abs(left)):
                raise InputError("a curve jumps at a key (step?): it has no CUBICSPLINE form")
    return bp, values, v_in, v_out


def _channel_sampler(
    target: str,
    path: Path,
    sampler: FrameSampler,
    names: list[str],
    scale: np.ndarray,
    rate_hz: float,
    exact: bool,
) -> tuple[SamplerData, str]:
    """translation/yfov from channels; `scale` (A, A) maps our values to glTF's."""
    idx = [path.index_of(n) for n in names]
    families = {path.channels[i].interpolation.type for i in idx}
    curves = [sampler.curves.channels[i] for i in idx]
    if exact and families == {"step"}:
        keys = [path.channels[i].keys for i in idx]
        if all(np.array_equal(k.time_s, keys[0].time_s) for k in keys):
            t = keys[0].time_s
            values = np.stack([k.values for k in keys], axis=1) @ scale.T
            return SamplerData(target, "STEP", t, values), "STEP, exact"
    rational = "nurbs" in families  # a rational curve has no exact cubic Hermite form
    if exact and "step" not in families and not rational:
        t, v, v_in, v_out = cubic_keys(curves)
        if families == {"linear"}:
            return SamplerData(target, "LINEAR", t, v @ scale.T), "LINEAR, exact"
        return (
            SamplerData(target, "CUBICSPLINE", t, v @ scale.T, v_in @ scale.T, v_out @ scale.T),
            "CUBICSPLINE, exact",
        )
    lo, hi = sampler.interval
    t = np.linspace(lo, hi, max(2, int(np.ceil((hi - lo) * rate_hz)) + 1))
    v = sampler.timed.evaluate(t)[:, idx]
    d = sampler.timed.evaluate(t, 1)[:, idx]
    why = (
        "under a time law"
        if not exact
        else "a rational NURBS curve"
        if rational
        else "a step among smooth channels"
    )
    return (
        SamplerData(target, "CUBICSPLINE", t, v @ scale.T, d @ scale.T, d @ scale.T),
        f"CUBICSPLINE resampled at {rate_hz:g} Hz ({why})",
    )


def _rotation_sampler(path: Path, sampler: FrameSampler, name: str, qw, rate_hz, exact):
    rc = next(r for r in sampler.oriented.rotations if r.name == name)
    family = rc.group.interpolation.type
    curve = rc.curve
    if curve is None:  # a single key: constant
        q = _to_gltf_quat(rc.quats(np.array([sampler.interval[0]])), qw)
        return None, q[0], "constant"
    if exact and family in EXACT_ROTATIONS:
        kind = EXACT_ROTATIONS[family]
        t = curve.time_s
        if family == "hermite":
            v = _to_gltf_quat(curve.values, qw)
            return (
                SamplerData(
                    "rotation",
                    kind,
                    t,
                    v,
                    _to_gltf_quat(np.array(curve.v_in), qw),
                    _to_gltf_quat(np.array(curve.v_out), qw),
                ),
                None,
                f"{kind}, exact",
            )
        return (
            SamplerData("rotation", kind, t, _to_gltf_quat(curve.quats, qw)),
            None,
            f"{kind}, exact",
        )
    lo, hi = sampler.interval
    t = np.linspace(lo, hi, max(2, int(np.ceil((hi - lo) * rate_hz)) + 1))
    u, law = sampler.timed.time_law(t, 1)
    q = rc.quats(u)
    omega = rc.rates(u)[0] * law[1][:, None]  # world rad/s under the law
    dq = 0.5 * qt.multiply(np.hstack([omega, np.zeros((t.size, 1))]), q)
    q, dq = _to_gltf_quat(q, qw), _to_gltf_quat(dq, qw)
    data = SamplerData("rotation", "CUBICSPLINE", t, q, dq, dq)
    error = _resample_error(data, rc, sampler, qw)
    return (
        data,
        None,
        (
            f"CUBICSPLINE resampled at {rate_hz:g} Hz ({family} is not cubic in the quaternion; "
            f"largest deviation {np.degrees(error):.3g} deg)"
        ),
    )


def _resample_error(data: SamplerData, rc, sampler: FrameSampler, qw) -> float:
    """Largest angle (rad) between the path's orientation and the written CUBICSPLINE's,
    midway between the samples (where a Hermite's error is largest)."""
    t, v, a, b = data.times, data.values, data.in_tangents, data.out_tangents
    h = np.diff(t)[:, None]
    s = 0.5
    n = (
        (2 * s**3 - 3 * s**2 + 1) * v[:-1]
        + (s**3 - 2 * s**2 + s) * h * b[:-1]
        + (-2 * s**3 + 3 * s**2) * v[1:]
        + (s**3 - s**2) * h * a[1:]
    )
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    mid = t[:-1] + 0.5 * np.diff(t)
    u, _ = sampler.timed.time_law(mid, 0)
    ours = _to_gltf_quat(rc.quats(u), qw)
    return float(np.max(qt.angle_between(ours, n))) if mid.size else 0.0


def export_gltf(
    path: Path,
    output: str,
    *,
    binary: bool,
    position: str | None = None,
    rotation: str | None = None,
    vfov: str | None = None,
    rate_hz: float | None = None,
    up: str = "z",
    units: str = "m",
) -> tuple[bytes, str]:
    """(the file's bytes, a summary of what is exact and what is resampled)."""
    cols = camera_columns(path, position, rotation, vfov)
    if cols.rotation_channels is not None:
        raise InputError(
            "glTF takes an orientation from a rotation group (`rotations:`), not from channels "
            f"{', '.join(cols.rotation_channels)}: Euler channels are not a glTF sampler"
        )
    rate = float(rate_hz or DEFAULT_RESAMPLE_HZ)
    to_gltf, qw = _frame_maps(up, units)
    sampler = FrameSampler(path, rate)
    exact = sampler.timed is sampler.curves
    parts = []
    data, how = _channel_sampler(
        "translation", path, sampler, list(cols.position), to_gltf, rate, exact
    )
    samplers = [data]
    parts.append(f"translation {how}")
    static_q = np.array([0.0, 0.0, 0.0, 1.0])
    if cols.rotation_group is not None:
        rdata, constant, how = _rotation_sampler(
            path, sampler, cols.rotation_group, qw, rate, exact
        )
        if rdata is not None:
            samplers.append(rdata)
            static_q = rdata.values[0] / np.linalg.norm(rdata.values[0])
        else:
            static_q = constant
        parts.append(f"rotation {how}")
    else:
        static_q = _to_gltf_quat(static_q[None], qw)[0]
        parts.append("no rotation group: the camera keeps the path frame's rest orientation")
    yfov = np.radians(DEFAULT_YFOV_DEG)
    if cols.vfov is not None:
        fdata, how = _channel_sampler(
            "yfov", path, sampler, [cols.vfov], np.array([[np.pi / 180.0]]), rate, exact
        )
        samplers.append(fdata)
        yfov = float(fdata.values[0, 0])
        parts.append(f"yfov {how} (KHR_animation_pointer)")
    blob = gltf_bytes(
        samplers,
        node_name=path.name or "camera",
        animation_name=path.name or "move",
        static_translation=samplers[0].values[0],
        static_rotation=static_q,
        yfov_rad=yfov,
        binary=binary,
    )
    return blob, "; ".join(parts)

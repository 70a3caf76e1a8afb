"""A glTF node's world motion through animated parents, resampled as exact-derivative Hermite
keys (docs/interop.md, "Animated parents").

The world transform of a node is the product of its ancestors' local transforms and its own,
M_world(t) = M_root(t) ... M_parent(t) M_node(t). Each factor is a glTF sampler's curve
(glTF 2.0, Appendix C: LINEAR lerp / slerp, CUBICSPLINE Hermite, normalized for rotations),
but their product is no cubic in time: a rotating parent swings a child's offset along an arc.
So the product is resampled:

* keys at the union of the input times of every sampler in the chain (translation and rotation
  of the node and of each ancestor), where the factors' derivatives may jump;
* at each key the exact world value and the exact one-sided world derivatives, by the product
  rule from each node's own exact derivative (p' = p_a' + s_a (omega_a x R_a p_b + R_a p_b'),
  q' = q_a' q_b + q_a q_b'), written as a Hermite key's in- and out-tangents;
* segments are halved until the Hermite interpolation through those keys (component-wise and
  normalized for the quaternion: the `hermite` families the path file reads) matches the composed
  world transform on a grid of `GRID` points inside every segment within the bound: 1e-9 of the
  position's range (its largest extent along an axis; 1e-9 of its largest coordinate, or of one
  unit, when it does not move) and 1e-9 rad.

The achieved deviation on that grid is reported (`WorldResampling`). STEP samplers (the world
jumps) and animated scales of an ancestor are refused: they have no Hermite form here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motionpath.orientation import quaternion as qt
from motionpath.orientation.conversions import matrix_from_quat

#: Relative position bound and rotation bound (rad) of the resampling.
RELATIVE_BOUND = 1e-9
ANGLE_BOUND_RAD = 1e-9
#: Check points inside each segment, and the most halvings of one input interval.
GRID = 32
MAX_ROUNDS = 30
MAX_KEYS = 2_000_000


@dataclass(frozen=True, eq=False)
class LocalMotion:
    """One node of the chain: its translation and rotation tracks (a `gltf.Track` or None,
    then the static value) and its static uniform scale."""

    name: str
    translation: object | None
    rotation: object | None
    static_translation: np.ndarray  # (3,)
    static_rotation: np.ndarray  # (4,) unit
    scale: float = 1.0


@dataclass(frozen=True)
class WorldResampling:
    """What the resampling did: keys at the input times and in between, and the largest
    deviation on the check grid against the bounds it met."""

    input_times: int
    keys: int
    position_error: float
    position_bound: float
    angle_error_rad: float
    angle_bound_rad: float
    nodes: tuple[str, ...]

    def describe(self, unit: str = "m", scale: float = 1.0) -> str:
        return (
            f"world transform composed through animated parents ({' > '.join(self.nodes)}), "
            f"resampled as Hermite keys with exact derivatives: {self.keys} keys "
            f"({self.input_times} input times + {self.keys - self.input_times} in between); "
            f"largest deviation on {GRID} points per segment {self.position_error * scale:.2g} "
            f"{unit} (bound {self.position_bound * scale:.2g}) and "
            f"{self.angle_error_rad:.2g} rad (bound {self.angle_bound_rad:.2g})"
        )


def _segments(times: np.ndarray, t: np.ndarray, side: str):
    """(segment index, fraction s, duration, held before, held after) of times t on a track's
    input times, the segment at a key taken from the `side` ("left" or "right")."""
    i = np.searchsorted(times, t, side=side) - 1
    before = i < 0
    after = i >= times.size - 1
    i = np.clip(i, 0, max(times.size - 2, 0))
    if times.size < 2:
        return i, np.zeros_like(t), np.ones_like(t), np.ones(t.shape, bool), after
    d = times[i + 1] - times[i]
    s = np.clip((t - times[i]) / d, 0.0, 1.0)
    return i, s, d, before, after


def _hermite(s, d, v0, b0, v1, a1):
    """Value and derivative (per second) of glTF's cubic Hermite segment (Appendix C)."""
    s = s[:, None]
    d = d[:, None]
    s2, s3 = s * s, s * s * s
    p = (2 * s3 - 3 * s2 + 1) * v0 + d * (s3 - 2 * s2 + s) * b0 + (-2 * s3 + 3 * s2) * v1
    p = p + d * (s3 - s2) * a1
    dp = ((6 * s2 - 6 * s) * v0 + (-6 * s2 + 6 * s) * v1) / d
    dp = dp + (3 * s2 - 4 * s + 1) * b0 + (3 * s2 - 2 * s) * a1
    return p, dp


def evaluate_track(track, t: np.ndarray, side: str = "right") -> tuple[np.ndarray, np.ndarray]:
    """(values (N, w), derivatives per second (N, w)) of a glTF sampler at times t, exactly as
    the specification interpolates; before the first and after the last key the value is held
    (derivative 0). A rotation is a unit quaternion and its derivative."""
    times = track.times
    v = track.values
    rotation = track.target == "rotation"
    if rotation and track.interpolation == "LINEAR":
        v = v / np.linalg.norm(v, axis=1, keepdims=True)
    i, s, d, before, after = _segments(times, t, side)
    if times.size < 2:
        val = np.repeat(v[:1], t.size, axis=0)
        return (qt.normalize(val) if rotation else val), np.zeros_like(val)
    if track.interpolation == "LINEAR":
        v0, v1 = v[i], v[i + 1]
        if rotation:
            v1 = np.where(np.sum(v0 * v1, axis=1, keepdims=True) < 0, -v1, v1)  # shorter way
            half = qt.log(qt.multiply(qt.conjugate(v0), v1))  # (N, 3): half the rotation vector
            val = qt.multiply(v0, qt.exp(s[:, None] * half))
            der = qt.multiply(val, np.concatenate([half, np.zeros((t.size, 1))], axis=1))
            der = der / d[:, None]
        else:
            val = v0 + s[:, None] * (v1 - v0)
            der = (v1 - v0) / d[:, None]
    elif track.interpolation == "CUBICSPLINE":
        val, der = _hermite(s, d, v[i], track.out_tangents[i], v[i + 1], track.in_tangents[i + 1])
        if rotation:  # normalized: q = p / |p|, q' = (p' - q (q . p')) / |p|
            norm = np.linalg.norm(val, axis=1, keepdims=True)
            val = val / norm
            der = (der - val * np.sum(val * der, axis=1, keepdims=True)) / norm
    else:  # STEP: refused before we get here
        raise ValueError("STEP samplers have no derivative to compose")
    held = before | after
    if np.any(held):
        first = v[0] / (np.linalg.norm(v[0]) if rotation else 1.0)
        last = v[-1] / (np.linalg.norm(v[-1]) if rotation else 1.0)
        val = np.where(before[:, None], first, np.where(after[:, None], last, val))
        der = np.where(held[:, None], 0.0, der)
    return val, der


def _local(node: LocalMotion, t: np.ndarray, side: str):
    if node.translation is not None:
        p, dp = evaluate_track(node.translation, t, side)
    else:
        p = np.broadcast_to(node.static_translation, (t.size, 3)).astype(float)
        dp = np.zeros((t.size, 3))
    if node.rotation is not None:
        q, dq = evaluate_track(node.rotation, t, side)
    else:
        q = np.broadcast_to(node.static_rotation, (t.size, 4)).astype(float)
        dq = np.zeros((t.size, 4))
    return p, dp, q, dq


def compose(chain: list[LocalMotion], t: np.ndarray, side: str = "right"):
    """World (position (N, 3), its derivative, quaternion (N, 4), its derivative) of the last
    node of `chain` (root first), by the product rule of the nodes' exact local derivatives."""
    t = np.asarray(t, dtype=float)
    p = np.zeros((t.size, 3))
    dp = np.zeros((t.size, 3))
    q = np.broadcast_to(qt.IDENTITY, (t.size, 4)).astype(float)
    dq = np.zeros((t.size, 4))
    s = 1.0
    for node in chain:
        pl, dpl, ql, dql = _local(node, t, side)
        rot = matrix_from_quat(q)
        omega = 2.0 * qt.multiply(dq, qt.conjugate(q))[:, :3]  # world angular velocity so far
        arm = s * np.einsum("nij,nj->ni", rot, pl)
        p = p + arm
        dp = dp + np.cross(omega, arm) + s * np.einsum("nij,nj->ni", rot, dpl)
        dq = qt.multiply(dq, ql) + qt.multiply(q, dql)
        q = qt.multiply(q, ql)
        s = s * node.scale
    return p, dp, q, dq


def _keys(chain: list[LocalMotion], times: np.ndarray):
    """Key values and one-sided derivatives at times (K,), quaternion signs made continuous."""
    p, dp_out, q, dq_out = compose(chain, times, "right")
    _, dp_in, q_in, dq_in = compose(chain, times, "left")
    flip = np.where(np.sum(q_in * q, axis=1) < 0, -1.0, 1.0)[:, None]
    dq_in = dq_in * flip  # the left limit as the same representative as the value
    dots = np.sum(q[1:] * q[:-1], axis=1)
    sign = np.r_[1.0, np.cumprod(np.where(dots < 0, -1.0, 1.0))][:, None]
    return p, dp_in, dp_out, q * sign, dq_in * sign, dq_out * sign


def _segment_errors(chain, times, keys, grid: int):
    """Per segment, the largest position and angle deviation of the Hermite keys from the
    composed transform at `grid` interior points."""
    p, dp_in, dp_out, q, dq_in, dq_out = keys
    k = times.size - 1
    frac = np.arange(1, grid + 1) / (grid + 1)
    seg = np.repeat(np.arange(k), grid)
    s = np.tile(frac, k)
    d = np.diff(times)[seg]
    t = times[seg] + s * d
    hp, _ = _hermite(s, d, p[seg], dp_out[seg], p[seg + 1], dp_in[seg + 1])
    hq, _ = _hermite(s, d, q[seg], dq_out[seg], q[seg + 1], dq_in[seg + 1])
    hq = hq / np.linalg.norm(hq, axis=1, keepdims=True)
    ep, _, eq, _ = compose(chain, t)
    pos = np.linalg.norm(hp - ep, axis=1).reshape(k, grid).max(axis=1)
    ang = qt.angle_between(hq, eq).reshape(k, grid).max(axis=1)
    return pos, ang, ep


def resample_world(chain: list[LocalMotion]):
    """(times (K,), positions, in/out position tangents, quaternions, in/out quaternion
    tangents, `WorldResampling`) of the last node's world motion, within the bounds above."""
    tracks = [tr for n in chain for tr in (n.translation, n.rotation) if tr is not None]
    times = np.unique(np.concatenate([tr.times for tr in tracks]))
    n_input = times.size
    if times.size < 2:
        times = np.r_[times, times[0] + 1.0]
    probe = np.linspace(times[0], times[-1], 4097)
    ep, _, _, _ = compose(chain, probe)
    extent = float(np.max(np.ptp(ep, axis=0)))
    scale = extent if extent > 0 else max(float(np.max(np.abs(ep))), 1.0)
    pos_bound = RELATIVE_BOUND * scale
    for _ in range(MAX_ROUNDS):
        keys = _keys(chain, times)
        pos, ang, _ = _segment_errors(chain, times, keys, GRID)
        bad = (pos > pos_bound) | (ang > ANGLE_BOUND_RAD)
        if not np.any(bad):
            break
        mids = 0.5 * (times[:-1][bad] + times[1:][bad])
        times = np.unique(np.r_[times, mids])
        if times.size > MAX_KEYS:
            break
    report = WorldResampling(
        input_times=n_input,
        keys=times.size,
        position_error=float(pos.max(initial=0.0)),
        position_bound=pos_bound,
        angle_error_rad=float(ang.max(initial=0.0)),
        angle_bound_rad=ANGLE_BOUND_RAD,
        nodes=tuple(n.name for n in chain),
    )
    return times, keys, report

"""The shape every rig model has, the choice of branch, and solving a whole path.

A rig (`PanTiltHead`, `SliderHead`, `Jib`, `SerialChain`) has `joint_names`, which of them are
angles (`angular`, degrees; the others are lengths), forward kinematics `fk(joints (N, J)) ->
Pose` and inverse kinematics `ik(pose, reference=None) -> IKResult`. IK returns the rig's best
joints for every pose and says by how much each misses (`miss` in the length unit, `miss_deg`),
measured by running FK on the answer: a miss is a fact, never an estimate.

Branches. A closed-form rig has two families of equivalent solutions per ambiguous part (a head:
(pan, tilt, roll) and (pan + 180, 180 - tilt, roll + 180), "over the top"; a jib's boom the same
with swing and lift) and every angle repeats every 360 degrees. `ik(pose, reference)` takes, per
pose, the family and the turn nearest to `reference` (N, J) or (J,); `solve_path` instead walks
the poses in order: the first takes the family nearest the `seed`, each later one the family
nearest its predecessor (a vectorized rule: the family switches where the other family is nearer
the previous sample), and angles are unwrapped against the previous sample, so pan is continuous
across +-180 and may run past 360. A numerical rig (`SerialChain`) keeps its branch by seeding
each sample with its predecessor's solution.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from motionpath.errors import InputError
from motionpath.kinematics.failures import (
    KinematicsError,
    SingularPoseError,
    UnreachablePoseError,
)
from motionpath.kinematics.frames import Pose, pose_error, rows

#: the default reach tolerances of the round trip (length unit, degrees)
TOLERANCE = 0.01
ANGLE_TOLERANCE_DEG = 0.001


def wrap180(a: np.ndarray) -> np.ndarray:
    return (a + 180.0) % 360.0 - 180.0


class Branches:
    """Picks one of the equivalent solutions: near a `reference` per sample, or along a path."""

    def __init__(self, reference: np.ndarray | None, along_path: bool, over_the_top: bool = True):
        self.reference = reference
        self.along_path = along_path
        self.over_the_top = over_the_top

    def ref(self, cols: list[int]) -> np.ndarray | None:
        return None if self.reference is None else self.reference[:, cols]

    def pick(self, cands: list[np.ndarray], cols: list[int], angular: list[bool]) -> np.ndarray:
        """One of `cands` ((N, K) each, one or two families) for the joints `cols`; angles
        (`angular`) moved by whole turns."""
        ang = np.asarray(angular, dtype=bool)
        ref = self.ref(cols)
        if len(cands) == 1 or not self.over_the_top or (ref is None and not self.along_path):
            chosen = cands[0].copy()
        elif self.along_path:
            chosen = self._walk(cands[0], cands[1], ref, ang)
        else:
            d0, d1 = _distance(cands[0], ref, ang), _distance(cands[1], ref, ang)
            chosen = np.where((d1 < d0)[:, None], cands[1], cands[0])
        if not np.any(ang):
            return chosen
        a = chosen[:, ang]
        if self.along_path:
            a = np.degrees(np.unwrap(np.radians(a), axis=0))
            if ref is not None:
                a = a + 360.0 * np.round((ref[:1, ang] - a[:1]) / 360.0)
        elif ref is not None:
            a = a + 360.0 * np.round((ref[:, ang] - a) / 360.0)
        else:
            a = wrap180(a)
        chosen[:, ang] = a
        return chosen

    @staticmethod
    def _walk(c0: np.ndarray, c1: np.ndarray, ref, ang) -> np.ndarray:
        # the two families are images of each other by an isometry of the angle metric, so
        # "keep the family nearest the previous sample" is an XOR of per-step switches
        first = 0
        if ref is not None:
            first = int(_distance(c1[:1], ref[:1], ang)[0] < _distance(c0[:1], ref[:1], ang)[0])
        switch = _distance(c1[1:], c0[:-1], ang) < _distance(c0[1:], c0[:-1], ang)
        fam = (first + np.concatenate([[0], np.cumsum(switch)])) % 2 == 1
        return np.where(fam[:, None], c1, c0)


def _distance(a: np.ndarray, b: np.ndarray, ang: np.ndarray) -> np.ndarray:
    return np.abs(wrap180(a[:, ang] - b[:, ang])).sum(axis=1)


@dataclass(frozen=True, eq=False)
class IKResult:
    """Joints (N, J) and how far FK(joints) is from the requested pose: `miss` (N,) in the
    length unit, `miss_deg` (N,)."""

    joints: np.ndarray
    miss: np.ndarray
    miss_deg: np.ndarray


class Rig:
    """Base of the rig models (see the module docstring)."""

    kind = "rig"
    joint_names: tuple[str, ...] = ()
    angular: tuple[bool, ...] = ()
    over_the_top = True
    singular_margin_deg = 1.0

    @property
    def joint_count(self) -> int:
        return len(self.joint_names)

    def joints(self, values) -> np.ndarray:
        """Validate joints (N, J) or (J,) -> (N, J) float64."""
        return rows(values, self.joint_count, "joints")

    def fk(self, joints) -> Pose:
        raise NotImplementedError

    def solve(self, pose: Pose, branches: Branches) -> np.ndarray:
        """The joints (N, J) for `pose`, branch chosen by `branches` (models implement it)."""
        raise NotImplementedError

    def singularity(self, joints: np.ndarray) -> tuple[np.ndarray, str, list[int]]:
        """(distance (N,) in degrees from the rig's singularity, what it is, the joints that
        run away near it). Rigs without one return +inf."""
        return np.full(joints.shape[0], np.inf), "", []

    def ik(self, pose: Pose, reference=None) -> IKResult:
        """Joints for each pose independently, each on the branch nearest `reference` (N, J)
        or (J,) (default: the principal branch, angles in [-180, 180], tilt in [-90, 90])."""
        ref = None if reference is None else self._reference(reference, len(pose))
        return self._result(pose, self.solve(pose, Branches(ref, False, self.over_the_top)))

    def _reference(self, reference, n: int) -> np.ndarray:
        ref = self.joints(reference)
        if ref.shape[0] == 1:
            ref = np.repeat(ref, n, axis=0)
        if ref.shape[0] != n:
            raise InputError(f"`reference` has {ref.shape[0]} rows for {n} poses")
        return ref

    def _result(self, pose: Pose, joints: np.ndarray) -> IKResult:
        miss, miss_deg = pose_error(self.fk(joints), pose)
        return IKResult(joints, miss, miss_deg)

    def describe(self) -> str:
        return f"{self.kind} ({', '.join(self.joint_names)})"


@dataclass(frozen=True, eq=False)
class RigSolution:
    """A path's joints (N, J) with, per sample, the miss (length, degrees), the distance from
    the singularity (degrees) and the joint speeds (deg/s or length/s; None without times)."""

    rig: Rig
    joints: np.ndarray
    miss: np.ndarray
    miss_deg: np.ndarray
    singular_deg: np.ndarray
    time_s: np.ndarray | None
    tolerance: float = TOLERANCE
    angle_tolerance_deg: float = ANGLE_TOLERANCE_DEG
    singular_margin_deg: float = 1.0
    what_singular: str = ""
    singular_joints: list[int] = field(default_factory=list)

    @property
    def speeds(self) -> np.ndarray | None:
        if self.time_s is None or self.time_s.size < 2:
            return None
        return np.abs(np.gradient(self.joints, self.time_s, axis=0))

    @property
    def worst_miss(self) -> tuple[float, float]:
        return float(self.miss.max(initial=0.0)), float(self.miss_deg.max(initial=0.0))

    def problems(self) -> list[KinematicsError]:
        """The first unreachable and the closest near-singular sample, as errors (empty when
        the whole path is reachable and clear of singularities)."""
        out: list[KinematicsError] = []
        t = self.time_s
        bad = (self.miss > self.tolerance) | (self.miss_deg > self.angle_tolerance_deg)
        if np.any(bad):
            i = int(np.argmax(bad))
            worst = int(
                np.argmax(self.miss / self.tolerance + self.miss_deg / self.angle_tolerance_deg)
            )
            extra = ""
            if int(bad.sum()) > 1:
                when = f"t={t[worst]:.4f} s" if t is not None else f"sample {worst}"
                extra = (
                    f"{int(bad.sum())} samples miss; the worst by {self.miss[worst]:.4g} mm"
                    f" and {self.miss_deg[worst]:.4g} deg at {when}"
                )
            out.append(
                UnreachablePoseError(
                    self.rig.kind,
                    i,
                    None if t is None else float(t[i]),
                    self.miss[i],
                    self.miss_deg[i],
                    extra,
                )
            )
        near = self.singular_deg < self.singular_margin_deg
        if np.any(near):
            i = int(np.argmin(np.where(near, self.singular_deg, np.inf)))
            speeds = self.speeds
            cols = self.singular_joints or list(range(self.rig.joint_count))
            if speeds is None:
                joint, speed = self.rig.joint_names[cols[0]], None
            else:
                run = _run_around(near, i)
                s = speeds[run][:, cols].max(axis=0)
                joint, speed = self.rig.joint_names[cols[int(np.argmax(s))]], float(s.max())
            out.append(
                SingularPoseError(
                    self.rig.kind,
                    i,
                    None if t is None else float(t[i]),
                    self.what_singular,
                    self.singular_deg[i],
                    self.singular_margin_deg,
                    joint,
                    speed,
                )
            )
        return out

    def refuse(self) -> RigSolution:
        """Raise the first problem (unreachable before singular); else return self."""
        problems = self.problems()
        if problems:
            raise problems[0]
        return self


def _run_around(mask: np.ndarray, i: int) -> slice:
    """The contiguous run of True in `mask` containing index i."""
    lo = i
    while lo > 0 and mask[lo - 1]:
        lo -= 1
    hi = i
    while hi + 1 < mask.size and mask[hi + 1]:
        hi += 1
    return slice(lo, hi + 1)


def solve_path(
    rig: Rig,
    pose: Pose,
    time_s=None,
    *,
    seed=None,
    tolerance: float = TOLERANCE,
    angle_tolerance_deg: float = ANGLE_TOLERANCE_DEG,
    singular_margin_deg: float | None = None,
    refuse: bool = True,
) -> RigSolution:
    """IK along a path: the poses (N,) in time order, at `time_s` (N,) (for the messages and
    the joint speeds), on one consistent branch starting nearest `seed` (J,) (see the module
    docstring). With `refuse` (default) an unreachable pose (beyond `tolerance` /
    `angle_tolerance_deg`) or a pose within `singular_margin_deg` of a singularity (default:
    the rig's) raises; else the `RigSolution` lists them in `problems()`."""
    t = None
    if time_s is not None:
        t = np.asarray(time_s, dtype=float).reshape(-1)
        if t.size != len(pose):
            raise InputError(f"`time_s` has {t.size} values for {len(pose)} poses")
        if t.size > 1 and not np.all(np.diff(t) > 0):
            raise InputError("`time_s` must be strictly increasing")
    ref = None if seed is None else rig.joints(seed)[:1]
    joints = rig.solve(pose, Branches(ref, True, rig.over_the_top))
    res = rig._result(pose, joints)
    dist, what, cols = rig.singularity(joints)
    margin = rig.singular_margin_deg if singular_margin_deg is None else singular_margin_deg
    sol = RigSolution(
        rig,
        joints,
        res.miss,
        res.miss_deg,
        dist,
        t,
        tolerance,
        angle_tolerance_deg,
        margin,
        what,
        cols,
    )
    return sol.refuse() if refuse else sol

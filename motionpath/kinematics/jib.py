"""A jib or crane: swing, boom lift, an arm of fixed or telescopic length, and a pan/tilt(/roll)
head on a platform at the arm's tip that stays level (a parallelogram) or follows the boom.

Joints [swing, lift(, extend), head joints...]: swing about the base's vertical (+ turns the arm
left, like pan), lift of the arm above horizontal (+ raises the tip, like tilt), the telescope's
extension added to `arm_length` (length unit), then the head's angles. The counterweight side
is not modelled. Geometry in the base frame (`mount` places the base in the world):

    tip      = pivot + Rz(swing) Rx(lift) (0, arm_length + extend, 0)
    platform = Rz(swing)             (level: true, the platform stays horizontal)
               Rz(swing) Rx(lift)    (level: false, the platform is fixed to the boom)
    camera   = head.fk in the platform frame at the tip (the head's `mount` is its place there)

Inverse kinematics (closed form for both platforms): the orientation fixes the camera's own
offset R n; what remains, Rz(swing) (Rx(lift) L e_y + w) = Q (level) or Rz(swing) Rx(lift)
(L e_y + w) = Q (boom-fixed) with w the head's constant offset on the platform, gives swing
from Q's x (cos(swing - a) = w_x / rho), then lift and the needed length L from the rest. Two
boom families (the arm in front, |lift| < 90, or over the top), chosen like a head's. A fixed
arm that cannot make the length misses by the difference. A two-axis head needs a level
platform and an upright head (its roll is then the view's roll about the vertical).

Singularities: the boom vertical (lift +-90: swing undetermined) and the head's own.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from motionpath.errors import InputError
from motionpath.kinematics.frames import Frame, Pose, mtm, mv, rot_x, rot_z, vector
from motionpath.kinematics.head import PanTiltHead, tilt_singularity
from motionpath.kinematics.rig import Branches, Rig, wrap180


@dataclass(frozen=True, eq=False)
class Jib(Rig):
    """A jib (see the module docstring)."""

    head: PanTiltHead = field(default_factory=PanTiltHead)
    mount: Frame = field(default_factory=Frame)
    pivot: tuple[float, float, float] = (0.0, 0.0, 0.0)
    arm_length: float = 1000.0
    telescopic: bool = False
    level: bool = True
    boom_names: tuple[str, ...] = ()
    kind = "jib"

    def __post_init__(self) -> None:
        object.__setattr__(self, "pivot", tuple(float(x) for x in vector(self.pivot, "pivot")))
        if not (np.isfinite(self.arm_length) and self.arm_length > 0):
            raise InputError(f"`arm_length` must be > 0, got {self.arm_length!r}")
        names = tuple(self.boom_names) or (
            ("swing", "lift", "extend") if self.telescopic else ("swing", "lift")
        )
        if len(names) != 2 + int(self.telescopic):
            raise InputError(f"`boom_names` must name {2 + int(self.telescopic)} joints")
        object.__setattr__(self, "boom_names", names)
        allj = names + self.head.joint_names
        if len(set(allj)) != len(allj):
            raise InputError(f"joint names must differ, got {allj!r}")
        if not self.head.roll:
            up = self.head.mount.R[:, 2]
            if not self.level or abs(up[2] - 1.0) > 1e-9:
                raise InputError(
                    "a jib's two-axis head must sit upright on a level platform (level: true, "
                    "the head's mount turned about z only); give the head a roll axis otherwise"
                )

    @property
    def joint_names(self) -> tuple[str, ...]:  # type: ignore[override]
        return self.boom_names + self.head.joint_names

    @property
    def angular(self) -> tuple[bool, ...]:  # type: ignore[override]
        return (True, True) + ((False,) if self.telescopic else ()) + self.head.angular

    @property
    def over_the_top(self) -> bool:  # type: ignore[override]
        return self.head.over_the_top

    @property
    def singular_margin_deg(self) -> float:  # type: ignore[override]
        return self.head.singular_margin_deg

    @property
    def _nb(self) -> int:
        return len(self.boom_names)

    def _platform(self, swing_rad, lift_rad) -> np.ndarray:
        r = rot_z(swing_rad)
        return r if self.level else r @ rot_x(lift_rad)

    def fk(self, joints) -> Pose:
        q = self.joints(joints)
        nb = self._nb
        sw, lift = np.radians(q[:, 0]), np.radians(q[:, 1])
        length = self.arm_length + (q[:, 2] if self.telescopic else np.zeros(q.shape[0]))
        boom = rot_z(sw) @ rot_x(lift)
        tip = np.asarray(self.pivot) + boom[:, :, 1] * length[..., None]
        plat = self._platform(sw, lift)
        p, r = self.head.local(q[:, nb:])
        m = self.mount
        return Pose.from_matrix(m.p + mv(m.R, tip + mv(plat, p)), m.R @ plat @ r)

    def solve(self, pose: Pose, branches: Branches) -> np.ndarray:
        h, m = self.head, self.mount
        Rc = mtm(m.R, pose.matrix)  # camera orientation in the base frame
        if not h.roll:  # what an upright two-axis head on a level platform can reach
            pan = np.arctan2(-Rc[:, 0, 1], Rc[:, 1, 1])
            tilt = np.arctan2(Rc[:, 2, 1], np.hypot(Rc[:, 0, 1], Rc[:, 1, 1]))
            Rc = rot_z(pan) @ rot_x(tilt)
        n = np.asarray(h.nodal_offset)
        w = h.mount.p + h.mount.R @ np.array([0.0, 0.0, h.tilt_height])
        Q = mv(m.R.T, pose.position - m.p) - np.asarray(self.pivot) - mv(Rc, n)
        rho = np.hypot(Q[:, 0], Q[:, 1])
        alpha = np.arctan2(Q[:, 1], Q[:, 0])
        beta = np.arccos(np.clip(w[0] / np.maximum(rho, 1e-300), -1.0, 1.0))
        cands = []
        for sw in (alpha - beta, alpha + beta):
            qy = -np.sin(sw) * Q[:, 0] + np.cos(sw) * Q[:, 1]
            qz = Q[:, 2]
            if self.level:
                need = np.hypot(qy - w[1], qz - w[2])
                lift = np.arctan2(qz - w[2], qy - w[1])
            else:
                r2 = qy**2 + qz**2
                need = -w[1] + np.sqrt(np.maximum(r2 - w[2] ** 2, 0.0))
                length = need if self.telescopic else np.full_like(need, self.arm_length)
                lift = np.arctan2(qz, qy) - np.arctan2(w[2], length + w[1])
            cols = [np.degrees(sw), wrap180(np.degrees(lift))]
            if self.telescopic:
                cols.append(need - self.arm_length)
            cands.append(np.stack(cols, 1))
        nb = self._nb
        boom = branches.pick(cands, list(range(nb)), [True, True, False][:nb])
        plat = self._platform(np.radians(boom[:, 0]), np.radians(boom[:, 1]))
        rel = mtm(plat @ h.mount.R, mtm(m.R, pose.matrix))
        angles = h.angles(rel, branches, list(range(nb, self.joint_count)))
        return np.hstack([boom, angles])

    def singularity(self, joints: np.ndarray):
        nb = self._nb
        boom = tilt_singularity(joints[:, 1])
        head, what, cols = self.head.singularity(joints[:, nb:])
        if boom.min(initial=np.inf) < head.min(initial=np.inf):
            return boom, "boom vertical, lift at +-90 deg: swing undetermined", [0]
        return head, what, [c + nb for c in cols]

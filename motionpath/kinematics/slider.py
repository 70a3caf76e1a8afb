"""A slider or track (one or two linear axes) carrying a pan/tilt(/roll) head.

Joints [axis 1(, axis 2), pan, tilt(, roll)]: carriage travel in the length unit, then the
head's angles in degrees. The slider's `mount` places its frame in the world; its axes are unit
vectors `axes` (1 or 2, not parallel) in that frame; the head's own `mount` places the head on
the carriage (at travel 0 the carriage frame is the slider frame). Forward kinematics:

    carriage = slider.p + slider.R (sum_i s_i axis_i)
    camera   = head.fk in the carriage frame, then into the world by (carriage, slider.R)

Inverse kinematics (closed form): the camera's orientation gives the head's angles (the head
turns relative to the slider frame, which the travel does not rotate); the head's angles give
the nodal point's offset from the carriage; the travel is the least-squares solution of
`A s = v` (A the axes (3, k), v the carriage point wanted). A camera position off the
slider's line (or plane) is a miss by the distance from it. No singularity besides the head's.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from motionpath.errors import InputError
from motionpath.kinematics.frames import Frame, Pose, mtm, mv, rows
from motionpath.kinematics.head import PanTiltHead
from motionpath.kinematics.rig import Branches, Rig


@dataclass(frozen=True, eq=False)
class SliderHead(Rig):
    """A slider with `len(axes)` linear axes under a `head` (see the module docstring)."""

    head: PanTiltHead = field(default_factory=PanTiltHead)
    mount: Frame = field(default_factory=Frame)
    axes: tuple[tuple[float, float, float], ...] = ((1.0, 0.0, 0.0),)
    axis_names: tuple[str, ...] = ()
    kind = "slider"

    def __post_init__(self) -> None:
        a = rows(self.axes, 3, "axes")
        if a.shape[0] not in (1, 2):
            raise InputError(f"a slider has 1 or 2 axes, got {a.shape[0]}")
        norms = np.linalg.norm(a, axis=1)
        if np.any(norms < 1e-12):
            raise InputError("a slider axis must not be zero")
        a = a / norms[:, None]
        if a.shape[0] == 2 and np.linalg.norm(np.cross(a[0], a[1])) < 1e-6:
            raise InputError("the two slider axes must not be parallel")
        object.__setattr__(self, "axes", tuple(tuple(float(x) for x in r) for r in a))
        names = tuple(self.axis_names) or (
            ("slide",) if a.shape[0] == 1 else ("slide_x", "slide_y")
        )
        if len(names) != a.shape[0]:
            raise InputError(f"`axis_names` must name {a.shape[0]} axes, got {names!r}")
        object.__setattr__(self, "axis_names", names)
        allj = names + self.head.joint_names
        if len(set(allj)) != len(allj):
            raise InputError(f"joint names must differ, got {allj!r}")

    @property
    def joint_names(self) -> tuple[str, ...]:  # type: ignore[override]
        return self.axis_names + self.head.joint_names

    @property
    def angular(self) -> tuple[bool, ...]:  # type: ignore[override]
        return (False,) * len(self.axis_names) + self.head.angular

    @property
    def over_the_top(self) -> bool:  # type: ignore[override]
        return self.head.over_the_top

    @property
    def singular_margin_deg(self) -> float:  # type: ignore[override]
        return self.head.singular_margin_deg

    @property
    def A(self) -> np.ndarray:
        """(3, k) the axes as columns, in the slider frame."""
        return np.asarray(self.axes).T

    def fk(self, joints) -> Pose:
        q = self.joints(joints)
        k = len(self.axis_names)
        carriage = q[:, :k] @ self.A.T
        p, r = self.head.local(q[:, k:])
        m = self.mount
        return Pose.from_matrix(m.p + mv(m.R, carriage + p), m.R @ r)

    def solve(self, pose: Pose, branches: Branches) -> np.ndarray:
        k = len(self.axis_names)
        m, h = self.mount, self.head
        rel = mtm(h.mount.R, mtm(m.R, pose.matrix))  # camera relative to the head's mount
        angles = h.angles(rel, branches, list(range(k, self.joint_count)))
        p_head, _ = h.local(angles)  # nodal point from the carriage, slider frame
        v = mv(m.R.T, pose.position - m.p) - p_head
        A = self.A
        s = np.linalg.solve(A.T @ A, A.T @ v.T).T  # least squares (k,)
        return np.hstack([s, angles])

    def singularity(self, joints: np.ndarray):
        k = len(self.axis_names)
        dist, what, cols = self.head.singularity(joints[:, k:])
        return dist, what, [c + k for c in cols]

"""A generic serial chain from Denavit-Hartenberg parameters, with a numerical IK.

Joint i (standard DH, Craig's "distal" form) moves frame i-1 to frame i by

    T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)

with theta_i = q_i + theta_offset_i for a revolute joint (q in degrees) and d_i = q_i + d_i
for a prismatic one (q in the length unit). `dh` rows are (d, theta_offset_deg, a, alpha_deg).
The base (frame 0) sits in the world at `mount`; the camera sits on the flange (frame J) at
`tool` (the camera frame: x right, y forward, z up). `SerialChain.ur5e()` is Universal Robots'
published UR5e table.

Inverse kinematics: damped least squares (Levenberg-Marquardt) on the position error and the
orientation error (the rotation vector of R_target R^T, weighted by the chain's reach so both
are lengths), with the geometric Jacobian (exact, not differenced), iterated to 1e-7 of the
length unit and 1e-9 rad or `max_iterations`. The answer is the solution nearest the seed: for
`ik` the `reference` (or all zeros); along a path (`solve_path`) every `stride`-th sample is
solved in order, each seeded with the one before (so the arm keeps its elbow and wrist
configuration), and the samples in between are seeded by interpolating that grid, all at
once (so a path must be sampled densely enough that `stride` samples never cross a branch).
An unreachable pose ends as the least-squares best, and its miss is reported.

Singularity measure: the smallest singular value of the reach-weighted Jacobian divided by the
reach, as an angle (asin), in degrees: 0 at a singular pose (wrist axes 4 and 6 aligned, the
arm stretched), of the order of the wrist angle near a wrist singularity.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from motionpath.errors import InputError
from motionpath.kinematics.frames import Frame, Pose, rows
from motionpath.kinematics.rig import Branches, Rig
from motionpath.orientation import quat_from_matrix, rotvec_from_quat
from motionpath.orientation import quaternion as qt

UR5E_DH = (
    (162.5, 0.0, 0.0, 90.0),
    (0.0, 0.0, -425.0, 0.0),
    (0.0, 0.0, -392.2, 0.0),
    (133.3, 0.0, 0.0, 90.0),
    (99.7, 0.0, 0.0, -90.0),
    (99.6, 0.0, 0.0, 0.0),
)


@dataclass(frozen=True, eq=False)
class SerialChain(Rig):
    """A serial arm (see the module docstring)."""

    dh: tuple[tuple[float, float, float, float], ...] = UR5E_DH
    prismatic: tuple[bool, ...] = ()
    mount: Frame = field(default_factory=Frame)
    tool: Frame = field(default_factory=Frame)
    names: tuple[str, ...] = ()
    singular_margin_deg: float = 1.0
    max_iterations: int = 100
    stride: int = 64
    kind = "serial arm"

    def __post_init__(self) -> None:
        dh = rows(self.dh, 4, "dh")
        if dh.shape[0] < 1:
            raise InputError("a serial chain needs at least one joint")
        object.__setattr__(self, "dh", tuple(tuple(float(x) for x in r) for r in dh))
        j = dh.shape[0]
        pr = tuple(bool(x) for x in self.prismatic) or (False,) * j
        if len(pr) != j:
            raise InputError(f"`prismatic` must have {j} flags, got {len(pr)}")
        object.__setattr__(self, "prismatic", pr)
        names = tuple(self.names) or tuple(f"j{i + 1}" for i in range(j))
        if len(names) != j or len(set(names)) != j:
            raise InputError(f"`names` must be {j} different joint names, got {names!r}")
        object.__setattr__(self, "names", names)
        if self.max_iterations < 1 or self.stride < 1:
            raise InputError("`max_iterations` and `stride` must be >= 1")

    @classmethod
    def ur5e(cls, **kwargs) -> SerialChain:
        kwargs.setdefault("names", ("base", "shoulder", "elbow", "wrist1", "wrist2", "wrist3"))
        return cls(dh=UR5E_DH, **kwargs)

    @property
    def joint_names(self) -> tuple[str, ...]:  # type: ignore[override]
        return self.names

    @property
    def angular(self) -> tuple[bool, ...]:  # type: ignore[override]
        return tuple(not p for p in self.prismatic)

    @property
    def reach(self) -> float:
        """The length that weighs orientation against position: sum of |a| and |d|."""
        dh = np.asarray(self.dh)
        return float(np.abs(dh[:, 0]).sum() + np.abs(dh[:, 2]).sum()) or 1.0

    def _transforms(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(tool transforms (N, 4, 4) in the world, joint axes z (N, J, 3), joint origins
        (N, J, 3)), the axis and origin of joint i being frame i-1's."""
        n = q.shape[0]
        dh = np.asarray(self.dh)
        pr = np.asarray(self.prismatic)
        T = np.broadcast_to(_homogeneous(self.mount), (n, 4, 4)).copy()
        z = np.empty((n, dh.shape[0], 3))
        o = np.empty((n, dh.shape[0], 3))
        for i, (d, off, a, alpha) in enumerate(dh):
            z[:, i], o[:, i] = T[:, :3, 2], T[:, :3, 3]
            theta = np.radians(off) + (0.0 if pr[i] else np.radians(q[:, i]))
            dd = d + (q[:, i] if pr[i] else 0.0)
            ct, st = np.cos(theta), np.sin(theta)
            ca, sa = np.cos(np.radians(alpha)), np.sin(np.radians(alpha))
            A = np.zeros((n, 4, 4))
            A[:, 0, 0], A[:, 0, 1], A[:, 0, 2], A[:, 0, 3] = ct, -st * ca, st * sa, a * ct
            A[:, 1, 0], A[:, 1, 1], A[:, 1, 2], A[:, 1, 3] = st, ct * ca, -ct * sa, a * st
            A[:, 2, 1], A[:, 2, 2], A[:, 2, 3] = sa, ca, dd
            A[:, 3, 3] = 1.0
            T = T @ A
        return T @ _homogeneous(self.tool), z, o

    def fk(self, joints) -> Pose:
        T, _, _ = self._transforms(self.joints(joints))
        return Pose.from_matrix(T[:, :3, 3], T[:, :3, :3])

    def jacobian(self, joints) -> np.ndarray:
        """(N, 6, J): d(camera position, camera rotation vector in the world)/d(joints), per
        degree for revolute joints and per length unit for prismatic ones."""
        q = self.joints(joints)
        T, z, o = self._transforms(q)
        return self._jac(T, z, o)

    def _jac(self, T, z, o) -> np.ndarray:
        p = T[:, None, :3, 3]
        pr = np.asarray(self.prismatic)
        lin = np.where(pr[None, :, None], z, np.cross(z, p - o) * (np.pi / 180.0))
        ang = np.where(pr[None, :, None], 0.0, z * (np.pi / 180.0))
        return np.concatenate([lin, ang], axis=2).transpose(0, 2, 1)

    def _dls(self, pose: Pose, seed: np.ndarray) -> np.ndarray:
        q = seed.copy()
        L = self.reach
        lam2 = (1e-3 * L * np.pi / 180.0) ** 2
        max_step = np.where(np.asarray(self.prismatic), 0.2 * L, 20.0)
        active = np.arange(q.shape[0])
        qt_target, pt = pose.quat, pose.position
        for _ in range(self.max_iterations):
            T, z, o = self._transforms(q[active])
            ep = pt[active] - T[:, :3, 3]
            er = rotvec_from_quat(
                qt.multiply(qt_target[active], qt.conjugate(quat_from_matrix(T[:, :3, :3])))
            )
            done = (np.linalg.norm(ep, axis=1) < 1e-7) & (np.linalg.norm(er, axis=1) < 1e-9)
            if np.all(done):
                break
            keep = ~done
            active, T, z, o = active[keep], T[keep], z[keep], o[keep]
            e = np.concatenate([ep[keep], L * er[keep]], axis=1)
            J = self._jac(T, z, o)
            J[:, 3:] *= L
            JJt = J @ J.transpose(0, 2, 1) + lam2 * np.eye(6)
            dq = np.einsum("nji,nj->ni", J, np.linalg.solve(JJt, e[..., None])[..., 0])
            scale = np.max(np.abs(dq) / max_step, axis=1, initial=1.0)
            q[active] += dq / np.maximum(scale, 1.0)[:, None]
        return q

    def solve(self, pose: Pose, branches: Branches) -> np.ndarray:
        n = len(pose)
        ref = branches.reference
        if not branches.along_path:
            seed = ref if ref is not None else np.zeros((n, self.joint_count))
            return self._dls(pose, seed)
        prev = ref[0] if ref is not None else np.zeros(self.joint_count)
        grid = np.arange(0, n, self.stride)
        coarse = np.empty((grid.size, self.joint_count))
        for k, i in enumerate(grid):  # in order: each grid sample seeded by the one before
            prev = coarse[k] = self._dls(pose[i], prev[None, :])[0]
        if grid[-1] != n - 1:  # the last sample closes the grid
            grid = np.r_[grid, n - 1]
            coarse = np.vstack([coarse, self._dls(pose[n - 1], prev[None, :])])
        idx = np.arange(n)
        seed = np.column_stack([np.interp(idx, grid, c) for c in coarse.T])
        return self._dls(pose, seed)

    def singularity(self, joints: np.ndarray):
        J = self.jacobian(joints) * (180.0 / np.pi)  # per radian
        L = self.reach
        J[:, 3:] *= L
        sigma = np.linalg.svd(J, compute_uv=False)[:, -1] / L
        dist = np.degrees(np.arcsin(np.clip(sigma, 0.0, 1.0)))
        return dist, "the Jacobian loses rank (wrist axes aligned, or the arm stretched)", []


def _homogeneous(frame: Frame) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = frame.R, frame.p
    return T

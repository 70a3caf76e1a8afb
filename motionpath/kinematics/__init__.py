"""Rig kinematics: camera poses in world space <-> the joints of the rig that carries the camera.

Models (forward kinematics `fk(joints (N, J)) -> Pose`, inverse `ik(pose, reference) ->
IKResult`, closed form where the rig has one):

* `PanTiltHead`: pan/tilt(/roll) with the nodal offset and the head's mounting; `aim(target)`;
* `SliderHead`: one or two linear axes under a head;
* `Jib`: swing, lift, fixed or telescopic arm, level or boom-fixed platform, a head;
* `SerialChain`: Denavit-Hartenberg arm (`SerialChain.ur5e()`), damped least squares IK.

`solve_path(rig, pose, time_s, seed=...)` solves a whole path on one branch (pan continuous
across +-180, an arm keeps its configuration) and refuses unreachable poses (time, miss) and
near-singular ones (time, the joint speed they would demand). `pose_looking_at` builds camera
poses from positions and a target (refusing a target at the camera). Conventions and the
pictures of each model: docs/kinematics.md.
"""

from motionpath.kinematics.failures import (
    KinematicsError,
    SingularPoseError,
    TargetAtCameraError,
    UnreachablePoseError,
)
from motionpath.kinematics.frames import Frame, Pose, pose_error, pose_looking_at
from motionpath.kinematics.head import PanTiltHead
from motionpath.kinematics.jib import Jib
from motionpath.kinematics.rig import IKResult, Rig, RigSolution, solve_path
from motionpath.kinematics.serial import UR5E_DH, SerialChain
from motionpath.kinematics.slider import SliderHead

__all__ = [
    "Frame",
    "IKResult",
    "Jib",
    "KinematicsError",
    "PanTiltHead",
    "Pose",
    "Rig",
    "RigSolution",
    "SerialChain",
    "SingularPoseError",
    "SliderHead",
    "TargetAtCameraError",
    "UR5E_DH",
    "UnreachablePoseError",
    "pose_error",
    "pose_looking_at",
    "solve_path",
]

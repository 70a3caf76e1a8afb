"""The validated model of a path file's orientation parts: rotation groups and look-at.

A `RotationGroup` is one orientation (a camera head, a robot tool) keyed as unit quaternions
(scalar-last [x, y, z, w], converted from the written form at load time). A `LookAt` produces
pan/tilt(/roll) channels from camera position channels and a target. Both are immutable; the
parser is `motionpath.io.rotationfile`, the curves `motionpath.orientation.rotation_curve`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from motionpath.model.limits import Limits
from motionpath.model.path import Interpolation
from motionpath.model.record import ArrayRecord

#: How keys are written / outputs are sampled (Euler forms are "euler" plus a `seq`).
FORMS = ("quaternion", "rotvec", "euler", "pan-tilt-roll")


@dataclass(frozen=True)
class RotationForm:
    """A way of writing a rotation: `kind` in FORMS, `seq` the Euler order (kind "euler")."""

    kind: str
    seq: str | None = None

    @property
    def width(self) -> int:
        return 4 if self.kind == "quaternion" else 3

    def suffixes(self) -> tuple[str, ...]:
        """Column suffixes: qx..qw, rx..rz, pan/tilt/roll, or the Euler axis letters (lower
        case; numbered 1..3 when a letter repeats, as in proper Euler orders like ZXZ)."""
        if self.kind == "quaternion":
            return ("qx", "qy", "qz", "qw")
        if self.kind == "rotvec":
            return ("rx", "ry", "rz")
        if self.kind == "pan-tilt-roll":
            return ("pan", "tilt", "roll")
        letters = self.seq.lower()
        if len(set(letters)) == 3:
            return tuple(letters)
        return tuple(f"{a}{i + 1}" for i, a in enumerate(letters))

    def __str__(self) -> str:
        return f"euler:{self.seq}" if self.kind == "euler" else self.kind


@dataclass(frozen=True)
class RotationLimits:
    """|angular velocity| and |angular acceleration| limits, in the group's angle unit /s, /s^2."""

    angular_velocity: float | None = None
    angular_acceleration: float | None = None


@dataclass(frozen=True, eq=False)
class RotationKeys(ArrayRecord):
    """Keys (K,): times, unit quaternions (K, 4) scalar-last, per-key t/c/b, the keyframe index
    of each key, and the values as written (K, form width). Family `hermite` (quaternion form):
    velocity_in/velocity_out (K, 4), the quaternion components' tangents per second (NaN where
    not given); empty (0, 4) otherwise."""

    time_s: np.ndarray
    quats: np.ndarray
    tension: np.ndarray
    continuity: np.ndarray
    bias: np.ndarray
    keyframe: np.ndarray
    written: np.ndarray
    velocity_in: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    velocity_out: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))


@dataclass(frozen=True, eq=False)
class RotationGroup:
    """One orientation of a path file (`rotations: NAME: ...`)."""

    name: str
    form: RotationForm
    degrees: bool
    interpolation: Interpolation  # type in motionpath.orientation.FAMILIES
    output: RotationForm
    limits: RotationLimits
    keys: RotationKeys

    @property
    def unit(self) -> str:
        return "deg" if self.degrees else "rad"

    def output_columns(self) -> tuple[str, ...]:
        return tuple(f"{self.name}.{s}" for s in self.output.suffixes())

    @property
    def output_unit(self) -> str:
        """Unit of the output columns: none for quaternion components, else the angle unit."""
        return "" if self.output.kind == "quaternion" else self.unit

    def rate_columns(self) -> tuple[str, ...]:
        """Angular velocity then angular acceleration columns (world axes)."""
        return tuple(f"{self.name}.w{a}" for a in "xyz") + tuple(
            f"{self.name}.alpha{a}" for a in "xyz"
        )


@dataclass(frozen=True)
class ProducedChannel:
    """A channel computed, not keyed (a look-at pan): declared in `channels:` for its unit and
    limits, which `check` applies like any channel's."""

    name: str
    unit: str
    limits: Limits


@dataclass(frozen=True, eq=False)
class LookAt:
    """Target tracking: camera position channels (3) aim at target channels (3) or a fixed
    point (3,); produces pan, tilt and optionally roll (held at `roll_lock_deg`)."""

    camera: tuple[str, str, str]
    target: tuple[str, str, str] | None
    point: tuple[float, float, float] | None
    pan: ProducedChannel
    tilt: ProducedChannel
    roll: ProducedChannel | None
    roll_lock_deg: float
    over_the_top: bool = True

    @property
    def produced(self) -> tuple[ProducedChannel, ...]:
        return (self.pan, self.tilt) + ((self.roll,) if self.roll is not None else ())

"""The validated model of a path file's `rig:` section (`space: world`): a camera move in world
space played by a rig's joints.

The path keys the camera in world space (position channels, and a look-at target or a rotation
group's orientation); the `rig:` names the rig model (`kinematics`, a `motionpath.kinematics`
`Rig` built by the parser, `motionpath.io.rigsection`) and maps each of its joints to a produced
channel (`ProducedChannel`, declared in `channels:` for its unit and limits, like look-at's).
The curves are `motionpath.curves.rig_curve.RigCurve`. Format: docs/kinematics.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from motionpath.model.rotation import ProducedChannel

#: the rig models a path file can name (`rig: {model: ...}`)
RIG_MODELS = ("head", "slider-head", "jib", "serial")


@dataclass(frozen=True, eq=False)
class WorldRig:
    """A `rig:` section: `model` (one of RIG_MODELS) built as `kinematics` (a
    `motionpath.kinematics.Rig`), the camera's position channels (3, in the rig's length unit
    `length_unit`), its orientation from a look-at (`target` channels or a fixed `point`, with
    an optional `roll` channel in deg) or a rotation group (`orientation`), and the produced
    joint channels in the rig's joint order. `seed` (J,) picks the first sample's branch."""

    model: str
    kinematics: Any
    camera: tuple[str, str, str]
    length_unit: str
    joints: tuple[ProducedChannel, ...]
    target: tuple[str, str, str] | None = None
    point: tuple[float, float, float] | None = None
    roll: str | None = None
    orientation: str | None = None
    seed: tuple[float, ...] | None = None
    min_distance: float = 1.0

    @property
    def produced(self) -> tuple[ProducedChannel, ...]:
        return self.joints

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(self.kinematics.joint_names)

    @property
    def inputs(self) -> tuple[str, ...]:
        """The keyed channels the camera pose is made of."""
        return self.camera + (self.target or ()) + ((self.roll,) if self.roll else ())

"""A device file's axes in their path channels' units.

An axis may name its unit differently from its channel (`degrees` for `deg`: the same unit) or
name another unit of the same kind (`m` under a channel in `mm`): its conversion (`scale`, device
units per axis unit), its own limits and its following-error threshold are in the axis's unit, so
they are turned into the channel's unit here, once, where a path meets a device (the pre-flight).
Units of different kinds (an axis in `deg` under a channel in `mm`) are refused at the axis.
"""

from __future__ import annotations

import dataclasses

from motionpath.errors import InputError
from motionpath.model.device import AxisMap, DeviceConfig
from motionpath.model.limits import Limits
from motionpath.model.path import Path
from motionpath.units import same_unit, unit_factor


def fit_units(stream_path: Path, device: DeviceConfig) -> DeviceConfig:
    """`device` with every axis in the unit of its channel in `stream_path` (the channels a
    stream sends, produced ones included); the same object when nothing needs converting."""
    names = set(stream_path.channel_names)
    axes, changed = [], False
    for axis in device.axes:
        if axis.channel not in names:
            axes.append(axis)  # the pre-flight's axis-map check names it
            continue
        unit = stream_path.channel(axis.channel).unit
        if not axis.unit or not unit or axis.unit == unit:
            axes.append(axis)
            continue
        if same_unit(axis.unit, unit):
            axes.append(dataclasses.replace(axis, unit=unit))
            changed = True
            continue
        try:
            per = unit_factor(unit, axis.unit)  # axis units in one channel unit
        except InputError:
            raise device.error(
                f"axes.{axis.channel}",
                f"channel {axis.channel!r} is in {unit!r} in the path but the device file maps "
                f"it as {axis.unit!r}: they measure different things",
            ) from None
        axes.append(_converted(axis, unit, per, device.following_error))
        changed = True
    return dataclasses.replace(device, axes=tuple(axes)) if changed else device


def _converted(axis: AxisMap, unit: str, per: float, file_following: float | None) -> AxisMap:
    """`axis` (conversion, limits, following error in axis units) in `unit`, where one `unit`
    is `per` axis units."""
    lim = axis.limits
    position = None if lim.position is None else (lim.position[0] / per, lim.position[1] / per)

    def rate(value: float | None) -> float | None:
        return None if value is None else value / per

    limits = Limits(position, rate(lim.velocity), rate(lim.acceleration), rate(lim.jerk))
    following = axis.following_error if axis.following_error is not None else file_following
    return dataclasses.replace(
        axis, unit=unit, scale=axis.scale * per, limits=limits, following_error=rate(following)
    )

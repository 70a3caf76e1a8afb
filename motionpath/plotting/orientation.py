"""The orientation figure: look-at channels (angle, velocity, acceleration, jerk) and rotation
groups (output angles, angular velocity, angular acceleration) against time, with keyframes
and limits (dashed lines at +-limit, the worst value in red when exceeded)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from motionpath.errors import InputError
from motionpath.plotting import style
from motionpath.sampling.samples import sample_times


def orientation_figure(
    path, oriented, rate_hz: float, *, limits, keyframe_time_s: np.ndarray | None = None
) -> Figure:
    """One row per produced channel (4 panels) and per rotation group (3 panels).

    `oriented` is a `motionpath.curves.oriented.OrientedCurve`; lines carry gids
    `"<name>:<kind>"` (kinds position/velocity/acceleration/jerk, output/angular_velocity/
    angular_acceleration); `limits` are the pre-flight's reports."""
    if oriented.empty:
        raise InputError(f"{path.name} has no `rotations:` or `look_at:` to plot")
    t = sample_times(oriented.interval, rate_hz)
    produced = [oriented.evaluate_produced(t, nu) for nu in range(4)]
    rot = oriented.rotation_values(t, 1)
    limits = {(r.channel, r.kind): r for r in limits}
    key_t = path.keyframe_time_s if keyframe_time_s is None else keyframe_time_s
    rows = len(oriented.produced) + len(oriented.rotations)
    with style.figure_style():
        fig = style.new_figure(3.4 * 4, 1.9 * rows + 1.2)
        axes = fig.subplots(rows, 4, sharex=True, squeeze=False)
        for i, p in enumerate(oriented.produced):
            for nu in range(4):
                ax = axes[i, nu]
                kind = style.KIND_NAMES[nu]
                ax.plot(t, produced[nu][:, i], color=style.channel_color(i), gid=f"{p.name}:{kind}")
                _limit(ax, p.limits.by_kind()[kind], limits.get((p.name, kind)))
                ax.set_ylabel(f"{p.name} [{style.unit_of(p.unit, nu)}]")
                if i == 0:
                    ax.set_title(kind)
        for j, (r, values) in enumerate(zip(oriented.rotations, rot, strict=True)):
            row = len(oriented.produced) + j
            unit = r.group.unit
            cols = r.group.output.suffixes()
            for c, name in enumerate(cols):
                axes[row, 0].plot(t, values[0][:, c], label=name, gid=f"{r.name}.{name}:output")
            axes[row, 0].legend(fontsize="small")
            out_unit = "1" if r.group.output.kind == "quaternion" else unit
            axes[row, 0].set_ylabel(f"{r.name} [{out_unit}]")
            for panel, (block, kind, suffix) in enumerate(
                (
                    (values[1], "angular_velocity", "/s"),
                    (values[2], "angular_acceleration", "/s^2"),
                ),
                start=1,
            ):
                ax = axes[row, panel]
                for c, a in enumerate("xyz"):
                    ax.plot(t, block[:, c], lw=1, label=a)
                ax.plot(
                    t,
                    np.linalg.norm(block, axis=1),
                    color="black",
                    gid=f"{r.name}:{kind}",
                    label="|.|",
                )
                _limit(ax, getattr(r.group.limits, kind), limits.get((r.name, kind)))
                ax.set_ylabel(f"{kind.replace('_', ' ')} [{unit}{suffix}]")
                ax.legend(fontsize="small")
            axes[row, 3].set_visible(False)
        for ax in axes.ravel():
            style.draw_keyframe_lines(ax, key_t)
            ax.margins(x=0)
        for nu in range(4):
            axes[-1, nu].set_xlabel("time [s]")
        fig.suptitle(f"{path.name} — orientation ({rate_hz:g} Hz samples)")
    return fig


def _limit(ax, limit, report) -> None:
    if limit is None:
        return
    lo, hi = limit if isinstance(limit, tuple) else (-limit, limit)
    for v in (lo, hi):
        ax.axhline(v, color="grey", ls="--", lw=0.8)
    if report is not None and not report.ok:
        ax.plot([report.time_s], [report.value], "o", color=style.VIOLATION_COLOR, gid="violation")

"""The orientation figure: look-at channels (angle, velocity, acceleration, jerk) and rotation
groups (output angles, angular velocity, angular speed, angular acceleration) against time, with
keyframes, knots below C2, and limits drawn as the profile view draws them (the allowed band,
the limit or the violation named above the panel)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from motionpath.errors import InputError
from motionpath.plotting import style
from motionpath.plotting.profile import draw_limit
from motionpath.sampling.samples import sample_times

#: The components of an angular velocity (and a quaternion's), named in the figure's legend
#: (a legend in a panel covers curves).
AXES = "xyz"
AXIS_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd")


def orientation_figure(
    path,
    oriented,
    rate_hz: float,
    *,
    limits,
    keyframe_time_s: np.ndarray | None = None,
    rotation_knots=(),
) -> Figure:
    """One row of four panels per produced channel and per rotation group.

    `oriented` is a `motionpath.curves.oriented.OrientedCurve`; `limits` and `rotation_knots`
    are the pre-flight's. A rotation group's row: its output angles, each on its own scale (a
    pan of 350-460 deg next to a tilt of +-15), the world angular velocity's components, the
    angular speed |omega| and the angular acceleration |alpha| against their limits. Lines carry
    gids `"<name>:<kind>"` (kinds position/velocity/acceleration/jerk; output, angular_velocity,
    angular_speed, angular_acceleration) and `"<group>.<component>:output"`."""
    if oriented.empty:
        raise InputError(f"{path.name} has no `rotations:` or `look_at:` to plot")
    t = sample_times(oriented.interval, rate_hz)
    produced = [oriented.evaluate_produced(t, nu) for nu in range(4)]
    rot = oriented.rotation_values(t, 1)
    reports = {(r.channel, r.kind): r for r in limits}
    key_t = path.keyframe_time_s if keyframe_time_s is None else keyframe_time_s
    rows = len(oriented.produced) + len(oriented.rotations)
    present: set[str] = set()
    with style.figure_style():
        fig = style.new_figure(3.4 * 4, 2.1 * rows + 1.4)
        grid = fig.add_gridspec(rows, 4)
        first = None
        for i, p in enumerate(oriented.produced):
            row_axes = []
            for nu in range(4):
                ax = fig.add_subplot(grid[i, nu], sharex=first)
                first = first or ax
                kind = style.KIND_NAMES[nu]
                values = produced[nu][:, i]
                ax.plot(t, values, color=style.channel_color(i), lw=1.5, gid=f"{p.name}:{kind}",
                        zorder=3)  # fmt: skip
                draw_limit(ax, t, values, p.name, nu, p.limits.by_kind()[kind],
                           reports.get((p.name, kind)), p.unit, present)  # fmt: skip
                ax.set_ylabel(f"{p.name} [{style.unit_of(p.unit, nu)}]")
                if i == 0:
                    ax.set_title(kind, loc="left")
                row_axes.append(ax)
            _finish_row(row_axes, key_t)
        for j, (r, values) in enumerate(zip(oriented.rotations, rot, strict=True)):
            row = len(oriented.produced) + j
            cells = [grid[row, c] for c in range(4)]
            first = _rotation_row(fig, cells, r, t, values, reports, key_t, first,
                                  [k for k in rotation_knots if k.rotation == r.name],
                                  present, titles=row == 0)  # fmt: skip
        for ax in fig.axes:
            if ax.get_subplotspec().is_last_row():
                ax.set_xlabel("time [s]")
            else:
                ax.tick_params(labelbottom=False)
        fig.suptitle(f"{path.name} — orientation ({rate_hz:g} Hz samples)")
        fig.legend(handles=_legend_handles(present, bool(oriented.rotations)),
                   loc="outside lower center", ncols=8, frameon=False)  # fmt: skip
    return fig


def _finish_row(row_axes, key_t) -> None:
    for ax in row_axes:
        style.draw_keyframe_lines(ax, key_t)
        ax.margins(x=0)


def _rotation_row(fig, cells, r, t, values, reports, key_t, first, knots, present, titles):
    """The four panels of one rotation group; returns the axis the figure's time is shared by."""
    unit = r.group.unit
    names = r.group.output.suffixes()
    quaternion = r.group.output.kind == "quaternion"
    outputs = cells[0].subgridspec(1 if quaternion else len(names), 1, hspace=0.08)
    out_axes = []
    ax = None
    for c, name in enumerate(names):
        if ax is None or not quaternion:  # a quaternion's components share one scale
            ax = fig.add_subplot(outputs[0 if quaternion else c, 0], sharex=first)
            first = first or ax
        ax.plot(t, values[0][:, c], color=AXIS_COLORS[c] if quaternion else "#333333",
                lw=1.4, gid=f"{r.name}.{name}:output", zorder=3)  # fmt: skip
        if not quaternion:
            ax.set_ylabel(f"{name} [{unit}]", fontsize=8)
            ax.tick_params(labelsize=7)
            out_axes.append(ax)
        elif c == 0:
            ax.set_ylabel(f"{r.name} [1]")
            out_axes.append(ax)
        if quaternion:
            present.add("quaternion")
    if titles:
        out_axes[0].set_title("output angles" if not quaternion else "output", loc="left")
    omega, alpha = values[1], values[2]
    ax_w = fig.add_subplot(cells[1], sharex=first)
    for c, a in enumerate(AXES):
        ax_w.plot(t, omega[:, c], color=AXIS_COLORS[c], lw=1.1, gid=f"{r.name}:angular_velocity"
                  if c == 0 else f"{r.name}:angular_velocity.{a}", zorder=3)  # fmt: skip
    ax_w.set_ylabel(f"{r.name} ω (world) [{unit}/s]")
    panels = [ax_w]
    for cell, (block, kind, nu, sym) in zip(
        cells[2:4],
        ((omega, "angular_velocity", 1, "|ω|"), (alpha, "angular_acceleration", 2, "|α|")),
        strict=True,
    ):
        ax = fig.add_subplot(cell, sharex=first)
        magnitude = np.linalg.norm(block, axis=1)
        gid = "angular_speed" if nu == 1 else kind
        ax.plot(t, magnitude, color="#222222", lw=1.5, gid=f"{r.name}:{gid}", zorder=3)
        draw_limit(ax, t, magnitude, r.name, nu, getattr(r.group.limits, kind),
                   reports.get((r.name, kind)), unit, present, kind=kind,
                   magnitude=True)  # fmt: skip
        ax.set_ylabel(f"{r.name} {sym} [{style.unit_of(unit, nu)}]")
        panels.append(ax)
    if titles:
        ax_w.set_title("angular velocity", loc="left")
        panels[1].set_title("angular speed", loc="left")
        panels[2].set_title("angular acceleration", loc="left")
    every = out_axes + panels
    _finish_row(every, key_t)
    for k in knots:
        if k.cls == "C2":
            continue
        present.add(k.cls)
        color = style.KNOT_COLORS[k.cls]
        for ax in every:
            ax.axvline(k.time_s, color=color, lw=1.1, ls="-.", alpha=0.8,
                       gid=f"knot:{r.name}:{k.cls}", zorder=2)  # fmt: skip
        panels[0].annotate(k.cls, xy=(k.time_s, 1.0), xycoords=panels[0].get_xaxis_transform(),
                           xytext=(2, -2), textcoords="offset points", va="top", fontsize=7.5,
                           color=color, fontweight="bold", zorder=6)  # fmt: skip
    return first


def _legend_handles(present: set[str], rotations: bool) -> list:
    handles = [Line2D([], [], color=style.KEYFRAME_COLOR, lw=1, ls=":", label="keyframe")]
    if "limit" in present:
        handles.append(Patch(fc="#2ca02c", alpha=0.15, ec="#4a8a4a", ls="--", label="allowed"))
    if "violation" in present:
        handles.append(Patch(fc=style.VIOLATION_COLOR, alpha=0.35, label="limit exceeded"))
    for cls, what in (("C1", "angular acceleration step"), ("C0", "angular velocity step")):
        if cls in present:
            handles.append(Line2D([], [], color=style.KNOT_COLORS[cls], ls="-.",
                                  label=f"{cls} key ({what})"))  # fmt: skip
    if rotations:
        for c, a in enumerate(AXES):
            handles.append(Line2D([], [], color=AXIS_COLORS[c], lw=1.1, label=f"ω{a} (world)"))
    if "quaternion" in present:
        for c, q in enumerate(("qx", "qy", "qz", "qw")):
            handles.append(Line2D([], [], color=AXIS_COLORS[c], lw=1.4, label=q))
    return handles

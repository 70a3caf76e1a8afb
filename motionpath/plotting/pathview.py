"""The path view: a channel group's curve in space (one channel: against time; two: the plane;
three or more: 2-D projections), its control points and control graph ("Spline Representations",
section 1, Figure 5),
keyframe labels, optionally the convex hull of every segment (`motionpath.curves.hulls`: the
control points of each span of a B-spline, beta-spline or NURBS, the Bezier points of each
segment of the other families), and speed along the curve by colour."""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.colors import Normalize
from matplotlib.figure import Figure, SubFigure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Polygon, Rectangle

from motionpath.curves.build import PathCurves, build_curves
from motionpath.curves.hulls import segment_hulls
from motionpath.errors import InputError
from motionpath.model.path import Path
from motionpath.plotting.hull import convex_hull
from motionpath.plotting.profile import keyframe_names, labelled_keys, select_channels
from motionpath.plotting.style import (
    CONTROL_COLOR,
    SPEED_CMAP,
    channel_color,
    figure_style,
    new_figure,
    unit_of,
)
from motionpath.sampling.samples import TimeCurve, sample

#: At most this many projections (channel pairs) for a group of more than three channels.
MAX_PROJECTIONS = 6
PANEL_IN = 4.6
HULL_COLOR = "#9ecae1"

Group = str | tuple[str, ...]


def group_channels(path: Path, group: Group) -> tuple[str, tuple[str, ...]]:
    """(title, channel names) of a group given by its name in `path.groups` or as channels."""
    if isinstance(group, str):
        if group in path.groups:
            return group, tuple(path.groups[group])
        names = tuple(n.strip() for n in group.split(",") if n.strip())
        if len(names) == 1 and names[0] not in path.channel_names:
            known = ", ".join(path.groups) or "none"
            raise InputError(
                f"{group!r} is neither a group (known: {known}) nor a list of channels a,b[,c]"
            )
    else:
        names = tuple(group)
    select_channels(path, names)
    if len(set(names)) != len(names):
        raise InputError(f"group {names} names a channel twice")
    return " / ".join(names), names


def control_points(
    path: Path, curve: TimeCurve, names: Sequence[str], keyframe_time_s: np.ndarray
) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """Control points of a group: at every keyframe where one of its channels is keyed, the
    keys' values (the curve's value for a channel not keyed there). Returns times (K,),
    points (K, len(names)) and the keyframe indices."""
    idx = [path.index_of(n) for n in names]
    frames = sorted(set().union(*(set(path.channels[i].keys.keyframe.tolist()) for i in idx)))
    time_s = np.asarray(keyframe_time_s, dtype=float)[frames]
    points = curve.evaluate(time_s, 0)[:, idx]
    for j, i in enumerate(idx):
        keys = path.channels[i].keys
        for f, value in zip(keys.keyframe.tolist(), keys.values, strict=True):
            points[frames.index(f), j] = value
    return time_s, points, frames


def path_view_figure(
    path: Path,
    curve: TimeCurve,
    group: Group | Sequence[Group],
    hull: bool = False,
    *,
    rate_hz: float | None = None,
    keyframe_time_s: np.ndarray | None = None,
    title: str | None = None,
) -> Figure:
    """The path view of one group — a name in `path.groups`, "a,b" or a tuple of channel
    names — or of several (a list of those), stacked. `curve` is any time curve, sampled at
    `rate_hz` (default the file's rate, else 100). For another time law than the file's
    keyframe times pass `keyframe_time_s` (K,). Speed lines carry gid `"speed:<a>:<b>"`
    (`"speed:t:<a>"` against time), the control graph `"control-graph"`, its points
    `"control-points"`, each segment's hull `"convex-hull"` (`hull`: one patch per segment and
    panel, a band of the segment's time and value range against time)."""
    groups = [group] if _is_single(group) else list(group)
    if not groups:
        raise InputError("no group to draw")
    resolved = [group_channels(path, g) for g in groups]
    rate = rate_hz or path.rate_hz or 100.0
    key_t = path.keyframe_time_s if keyframe_time_s is None else np.asarray(keyframe_time_s)
    samples = sample(curve, path.channel_names, rate, derivatives=1)
    with figure_style():
        widths = [_panel_count(len(names)) for _, names in resolved]
        fig = new_figure(
            max(PANEL_IN * max(widths) + 1.2, 8.0), (PANEL_IN + 0.6) * len(resolved) + 0.5
        )
        subs = [fig] if len(resolved) == 1 else list(fig.subfigures(len(resolved), 1))
        base = _path_curves(path, curve) if hull else None
        for sub, (name, names) in zip(subs, resolved, strict=True):
            hulls = None
            if base is not None:
                intervals, points = segment_hulls(base, names)
                hulls = (_machine_time(path, curve, intervals, key_t), points)
            _draw_group(sub, path, curve, samples, name, names, key_t, hulls)
            if len(resolved) > 1:
                sub.suptitle(f"group {name}", fontsize=12, fontweight="bold")
        fig.suptitle(title or f"{path.name} — path view ({rate:g} Hz samples)")
    return fig


def _path_curves(path: Path, curve: TimeCurve) -> PathCurves:
    """The path's curves in keyframe time behind a time curve (built anew for a foreign one)."""
    if isinstance(curve, PathCurves):
        return curve
    inner = getattr(curve, "curves", None)
    return inner if isinstance(inner, PathCurves) else build_curves(path)


def _machine_time(path: Path, curve: TimeCurve, u: np.ndarray, key_t: np.ndarray) -> np.ndarray:
    """Keyframe times u (any shape) in the time the curve runs: its own `time_at`, else linear
    between the keyframes' times `key_t`."""
    if isinstance(curve, PathCurves):
        return u
    time_at = getattr(curve, "time_at", None)
    if time_at is not None:
        return np.asarray(time_at(u.ravel())).reshape(u.shape)
    return np.interp(u, path.keyframe_time_s, key_t)


def _is_single(group) -> bool:
    """A str (a group name or "a,b") or a tuple of channel names is one group; a list, several."""
    return isinstance(group, (str, tuple))


def _panel_count(k: int) -> int:
    return 1 if k <= 2 else min(MAX_PROJECTIONS, k * (k - 1) // 2)


def _draw_group(
    fig: Figure | SubFigure,
    path: Path,
    curve: TimeCurve,
    samples,
    name: str,
    names: tuple[str, ...],
    key_t: np.ndarray,
    hulls: tuple[np.ndarray, list[np.ndarray]] | None,
) -> None:
    idx = [path.index_of(n) for n in names]
    units = [path.channels[i].unit for i in idx]
    pos = samples.values[0][:, idx]
    speed = np.linalg.norm(samples.values[1][:, idx], axis=1)
    same_unit = len(set(units)) == 1
    speed_label = f"speed [{unit_of(units[0], 1)}]" if same_unit else "speed [mixed units/s]"
    norm = _speed_norm(speed)
    ctrl_t, ctrl, frames = control_points(path, curve, names, key_t)
    labels = [keyframe_names(path)[f] for f in frames]
    shown = set(labelled_keys(len(labels)).tolist())  # the others keep their markers
    labels = [text if i in shown else "" for i, text in enumerate(labels)]
    if len(names) == 1:
        pairs = [(None, 0)]
        xy_of = {(None, 0): (samples.time_s, pos[:, 0], ctrl_t, ctrl[:, 0])}
    else:
        pairs = list(itertools.combinations(range(len(names)), 2))[:MAX_PROJECTIONS]
        xy_of = {(a, b): (pos[:, a], pos[:, b], ctrl[:, a], ctrl[:, b]) for a, b in pairs}
    axes = fig.subplots(1, len(pairs), squeeze=False)[0]
    lc = None
    for ax, pair in zip(axes, pairs, strict=True):
        x, y, cx, cy = xy_of[pair]
        a, b = pair
        if hulls is not None:
            _draw_hulls(ax, hulls, pair)
        lc = _speed_line(ax, x, y, speed, norm)
        lc.set_gid(f"speed:{'t' if a is None else names[a]}:{names[b]}")
        ax.plot(cx, cy, lw=1.0, color=CONTROL_COLOR, gid="control-graph", zorder=3, dashes=(4, 3))
        ax.plot(
            cx,
            cy,
            ls="none",
            marker="s",
            ms=6,
            mfc="white",
            mec=CONTROL_COLOR,
            mew=1.3,
            gid="control-points",
            zorder=4,
        )
        ax.plot([x[0]], [y[0]], marker="o", ms=9, color="#2ca02c", ls="none", zorder=5, alpha=0.8)
        _arrow(ax, x, y, _between_keys(samples.time_s, ctrl_t))
        _label_points(ax, cx, cy, labels)
        if a is None:
            ax.set_xlabel("time [s]")
        else:
            ax.set_xlabel(f"{names[a]} [{units[a] or '1'}]", color=channel_color(idx[a]))
        ax.set_ylabel(f"{names[b]} [{units[b] or '1'}]", color=channel_color(idx[b]))
        if a is not None and units[a] == units[b]:
            ax.set_aspect("equal", adjustable="datalim")
        ax.margins(0.08)
    cbar = fig.colorbar(lc, ax=list(axes), shrink=0.9, pad=0.02)
    cbar.set_label(speed_label)
    handles = [
        Line2D(
            [], [], ls="--", color=CONTROL_COLOR, marker="s", mfc="white", label="control graph"
        ),
        Line2D([], [], ls="none", marker="o", color="#2ca02c", alpha=0.8, label="start"),
    ]
    if hulls is not None:
        handles.append(
            Patch(fc=HULL_COLOR, alpha=0.35, ec="#6baed6", label="convex hull of each segment")
        )
    axes[0].legend(handles=handles, loc="best", framealpha=0.85)


def _speed_line(ax: Axes, x: np.ndarray, y: np.ndarray, speed: np.ndarray, norm) -> LineCollection:
    """The curve as segments coloured by the speed at their midpoints."""
    pts = np.column_stack([x, y])
    segments = np.stack([pts[:-1], pts[1:]], axis=1)
    lc = LineCollection(segments, cmap=SPEED_CMAP, norm=norm, lw=2.8, capstyle="round", zorder=2)
    lc.set_array(0.5 * (speed[:-1] + speed[1:]))
    ax.add_collection(lc)
    ax.update_datalim(pts)
    ax.autoscale_view()
    return lc


def _draw_hulls(ax: Axes, hulls: tuple[np.ndarray, list[np.ndarray]], pair) -> None:
    """Each segment's hull in this panel: the hull of its points projected on the pair, or
    against time the band [segment start, end] x [lowest, highest point]. A degenerate hull
    (the segment is a line or a point there) is not drawn."""
    intervals, points = hulls
    a, b = pair
    style = {"fc": HULL_COLOR, "alpha": 0.2, "ec": "#6baed6", "lw": 0.8, "gid": "convex-hull"}
    for (t0, t1), pts in zip(intervals, points, strict=True):
        if a is None:
            lo, hi = float(pts[:, b].min()), float(pts[:, b].max())
            if hi > lo and t1 > t0:
                ax.add_patch(Rectangle((t0, lo), t1 - t0, hi - lo, zorder=1, **style))
            continue
        vertices = convex_hull(pts[:, [a, b]])
        if len(vertices) >= 3:
            ax.add_patch(Polygon(vertices, closed=True, zorder=1, **style))


def _speed_norm(speed: np.ndarray) -> Normalize:
    """The colour range: from zero (so a colour reads as the same speed in every figure, and
    a slow part never looks like a stop) to the highest speed."""
    return Normalize(0.0, max(float(speed.max()), 1e-12))


def _between_keys(time_s: np.ndarray, ctrl_t: np.ndarray) -> int:
    """The sample halfway in time between the first two control points (clear of both)."""
    mid = 0.5 * (ctrl_t[0] + ctrl_t[1]) if len(ctrl_t) > 1 else time_s[len(time_s) // 2]
    return int(np.clip(np.searchsorted(time_s, mid), 0, len(time_s) - 1))


def _arrow(ax: Axes, x: np.ndarray, y: np.ndarray, m: int) -> None:
    """A small arrow at sample m showing the direction of travel."""
    if len(x) < 3:
        return
    m = min(m, len(x) - 2)
    j = min(m + max(1, len(x) // 200), len(x) - 1)
    if x[j] == x[m] and y[j] == y[m]:
        return
    ax.annotate(
        "",
        xy=(x[j], y[j]),
        xytext=(x[m], y[m]),
        arrowprops={"arrowstyle": "-|>", "color": "#333333", "lw": 1.2, "mutation_scale": 16},
        zorder=6,
    )


def _label_points(ax: Axes, cx: np.ndarray, cy: np.ndarray, labels: list[str]) -> None:
    seen: dict[tuple[float, float], int] = {}
    for x, y, text in zip(cx, cy, labels, strict=True):
        if not text:
            continue
        key = (round(float(x), 9), round(float(y), 9))
        n = seen.get(key, 0)  # points that coincide (a closed loop's end) stack their labels
        seen[key] = n + 1
        ax.annotate(
            text,
            xy=(x, y),
            xytext=(6, 6 + 12 * n),
            textcoords="offset points",
            fontsize=9,
            color="#222222",
            zorder=7,
            bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.75},
        )

"""The motion-profile figure: per channel, position, velocity, acceleration and jerk in time,
with keyframes, limit bands, violations and knots whose continuity is below C2."""

from __future__ import annotations

import difflib
from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from motionpath.checks.continuity import KnotReport
from motionpath.errors import InputError
from motionpath.model.limits import LimitReport
from motionpath.model.path import Path
from motionpath.plotting.style import (
    KEYFRAME_COLOR,
    KIND_NAMES,
    KNOT_COLORS,
    VIOLATION_COLOR,
    channel_color,
    draw_keyframe_lines,
    figure_style,
    new_figure,
    unit_of,
)
from motionpath.sampling.samples import TimeCurve, sample

#: A limit is drawn to scale only if its range is at most this many times the data's range;
#: otherwise the axis follows the data and the limit is named in the panel's corner.
LIMIT_ZOOM = 4.0
PANEL_WIDTH_IN = 3.4
ROW_HEIGHT_IN = 1.9


def select_channels(path: Path, channels: Sequence[str] | None) -> list[int]:
    """Indices of the named channels in path order of the request (all if None)."""
    if channels is None:
        return list(range(len(path.channels)))
    names = path.channel_names
    out = []
    for name in channels:
        if name not in names:
            close = difflib.get_close_matches(name, names, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else f"; known: {', '.join(names)}"
            raise InputError(f"unknown channel {name!r} in {path.source or 'the path'}{hint}")
        out.append(names.index(name))
    if not out:
        raise InputError("no channels selected")
    return out


def keyframe_names(path: Path) -> list[str]:
    """A label per keyframe: its `label:` or its index."""
    return [lab if lab else f"k{i}" for i, lab in enumerate(path.keyframe_labels)]


#: The most keyframe labels a panel gets: more cannot be read, and each costs the figure's
#: layout a text extent (10,000 keys took minutes to draw). Every key keeps its line or marker.
MAX_KEY_LABELS = 40


def labelled_keys(count: int, at_most: int = MAX_KEY_LABELS) -> np.ndarray:
    """Indices of the keys to label: all when they are few, else `at_most` evenly spread ones,
    the first and the last among them."""
    if count <= at_most:
        return np.arange(count)
    return np.unique(np.round(np.linspace(0, count - 1, at_most)).astype(int))


def profile_figure(
    path: Path,
    curve: TimeCurve,
    rate_hz: float,
    channels: Sequence[str] | None = None,
    *,
    knots: Sequence[KnotReport],
    limits: Sequence[LimitReport],
    keyframe_time_s: np.ndarray | None = None,
    title: str | None = None,
    ends: Sequence = (),
) -> Figure:
    """One row per channel, columns position / velocity / acceleration / jerk against time.

    `curve` is any time curve over the path (keyframe timing or a time law); `knots` (times in
    that curve's time) and `limits` are the pre-flight's (`motionpath.checks.preflight`), so the
    figure shows the verdict `check` gives; `keyframe_time_s` (K,) defaults to the file's.
    `ends` are the pre-flight's steps from rest at the path's ends (`Preflight.ends`), flagged on
    the panel of what steps. Lines carry gids `"<channel>:<kind>"`, limit bands
    `"limit:<channel>:<kind>"`, violations `"violation:<channel>:<kind>"`, knots
    `"knot:<channel>:<class>"`, end steps `"end-step:<channel>:<kind>"`.
    """
    index = select_channels(path, channels)
    samples = sample(curve, path.channel_names, rate_hz, derivatives=3)
    key_t = path.keyframe_time_s if keyframe_time_s is None else np.asarray(keyframe_time_s)
    with figure_style():
        fig = new_figure(
            PANEL_WIDTH_IN * 4, ROW_HEIGHT_IN * len(index) + 1.2 + (0.3 if len(index) < 3 else 0)
        )
        axes = fig.subplots(len(index), 4, sharex=True, squeeze=False)
        present: set[str] = set()
        # the data first, then the y ranges: all panels share the time axis, and a y range set
        # while a panel's data is new makes matplotlib rescale the time axis of every panel
        # (once instead of once per panel; each panel's artists keep their order)
        for row, i in enumerate(index):
            ch = path.channels[i]
            for nu in range(4):
                ax = axes[row, nu]
                draw_keyframe_lines(ax, key_t)
                ax.plot(
                    samples.time_s,
                    samples.values[nu][:, i],
                    color=channel_color(i),
                    lw=1.5,
                    gid=f"{ch.name}:{KIND_NAMES[nu]}",
                    zorder=3,
                )
                if nu == 0:
                    keyed_t = key_t[ch.keys.keyframe]
                    ax.plot(
                        keyed_t,
                        ch.keys.values,
                        ls="none",
                        marker="o",
                        ms=5,
                        mfc="white",
                        mec=channel_color(i),
                        mew=1.5,
                        gid=f"keys:{ch.name}",
                        zorder=4,
                    )
                ax.margins(x=0)
        for row, i in enumerate(index):
            ch = path.channels[i]
            for nu in range(4):
                ax = axes[row, nu]
                kind = KIND_NAMES[nu]
                report = _report(limits, ch.name, kind)
                draw_limit(ax, samples.time_s, samples.values[nu][:, i], ch.name, nu,
                           ch.limits.by_kind()[kind], report, ch.unit, present)  # fmt: skip
                ax.set_ylabel(f"{ch.name} [{unit_of(ch.unit, nu)}]")
            _draw_knots(axes[row], [k for k in knots if k.channel == ch.name], present)
            _draw_end_steps(axes[row], [e for e in ends if e.channel == ch.name], present)
        for nu in range(4):
            axes[0, nu].set_title(KIND_NAMES[nu], loc="left")  # the right is the limit's
            axes[-1, nu].set_xlabel("time [s]")
            _label_keyframes(axes[0, nu], key_t, keyframe_names(path))
        fig.suptitle(title or f"{path.name} — motion profile ({rate_hz:g} Hz samples)")
        fig.legend(
            handles=_legend_handles(present),
            loc="outside lower center",
            ncols=6,
            frameon=False,
        )
    return fig


def _report(limits: Sequence[LimitReport], channel: str, kind: str) -> LimitReport | None:
    for r in limits:
        if r.channel == channel and r.kind == kind:
            return r
    return None


def _label_keyframes(ax: Axes, key_t: np.ndarray, names: list[str]) -> None:
    top = ax.secondary_xaxis("top")
    shown = labelled_keys(len(key_t))
    key_t = key_t[shown]
    top.set_xticks(key_t, [names[i] for i in shown], fontsize=8, color="#555555")
    top.tick_params(length=2, pad=1)
    span = float(key_t[-1] - key_t[0]) or 1.0
    if len(key_t) > 1 and np.min(np.diff(key_t)) / span < 0.15:  # crowded: slant the labels
        for label in top.get_xticklabels():
            label.set(rotation=35, ha="left", rotation_mode="anchor")
    top.spines["top"].set_visible(False)


def draw_limit(
    ax: Axes,
    time_s: np.ndarray,
    values: np.ndarray,
    name: str,
    nu: int,
    limit,
    report: LimitReport | None,
    unit: str,
    present: set[str],
    kind: str | None = None,
    magnitude: bool = False,
) -> None:
    """The allowed band of a limit (a range for nu = 0, else +-limit) on `values` (N,) at
    time_s (N,), the parts of the curve outside it, the axis range, and the limit (or the
    violation) named in the panel's right-hand title, off the traces. `kind` names the limit
    in gids (default the derivative's name); `unit` is the unit of `values`' position;
    `magnitude`: the values are magnitudes (>= 0), the band is [0, limit]."""
    d_lo, d_hi = float(np.min(values)), float(np.max(values))
    if limit is None:
        _set_ylim(ax, d_lo, d_hi)
        return
    kind = kind or KIND_NAMES[nu]
    lo, hi = (float(limit[0]), float(limit[1])) if nu == 0 else (-float(limit), float(limit))
    lo = 0.0 if magnitude else lo
    present.add("limit")
    data_span = max(d_hi - d_lo, 1e-12 * max(abs(d_lo), abs(d_hi), 1.0))
    to_scale = (hi - lo) <= LIMIT_ZOOM * data_span or d_lo < lo or d_hi > hi
    view_lo, view_hi = (min(d_lo, lo), max(d_hi, hi)) if to_scale else (d_lo, d_hi)
    view_lo, view_hi = _set_ylim(ax, view_lo, view_hi)
    ax.axhspan(lo, hi, color="#2ca02c", alpha=0.07, lw=0, gid=f"limit:{name}:{kind}")
    for edge in (lo, hi):
        if view_lo <= edge <= view_hi:
            ax.axhline(edge, color="#4a8a4a", lw=0.9, ls="--", zorder=2)
    exceed = (values < lo) | (values > hi)
    shown = f"{float(limit):g}" if magnitude else _fmt_limit(limit, nu)
    text = f"limit {shown} {unit_of(unit, nu)}"
    color = "#4a7a4a"
    if exceed.any():
        ax.fill_between(
            time_s,
            values,
            np.clip(values, lo, hi),
            where=exceed,
            color=VIOLATION_COLOR,
            alpha=0.35,
            lw=0,
            gid=f"violation:{name}:{kind}",
            zorder=2,
        )
    if report is not None and not report.ok:
        present.add("violation")
        color = VIOLATION_COLOR
        text = (  # two short lines: they share the title with the column's name
            f"{report.step_kind} step {report.step:+.4g} {unit_of(unit, nu - 1)}\n"
            f"at {report.time_s:.2f} s: unbounded"
            if getattr(report, "step", 0.0)
            else f"{report.value:+.4g} {unit_of(unit, nu)} at {report.time_s:.2f} s\n"
            f"> limit {shown}"
        )
        on_scale = bool(view_lo <= report.value <= view_hi)
        ax.plot(
            [report.time_s],
            [report.value if on_scale else 0.96],
            marker="X" if on_scale else "v",
            ms=8,
            color=VIOLATION_COLOR,
            ls="none",
            transform=ax.transData if on_scale else ax.get_xaxis_transform(),
            clip_on=False,
            zorder=5,
        )
        for side in ("left", "bottom"):
            ax.spines[side].set_color(VIOLATION_COLOR)
    ax.set_title(text, loc="right", fontsize=8, color=color, pad=3)


def _fmt_limit(limit, nu: int) -> str:
    if nu == 0:
        return f"{limit[0]:g}…{limit[1]:g}"
    return f"±{limit:g}"


def _set_ylim(ax: Axes, lo: float, hi: float) -> tuple[float, float]:
    """Set a y range with margins (and room at the top for the corner note); returns it."""
    span = hi - lo
    if span <= 1e-12 * max(abs(lo), abs(hi), 1.0):
        pad = max(abs(lo) * 0.1, 1.0)
        lo, hi = lo - pad, hi + pad
    else:  # room at the top for the knots' class labels
        lo, hi = lo - 0.08 * span, hi + 0.16 * span
    ax.set_ylim(lo, hi)
    return lo, hi


def _draw_knots(row: Sequence[Axes], knots: Sequence[KnotReport], present: set[str]) -> None:
    """A line in every panel of the channel at each knot below C2, its class on the position
    panel."""
    for k in knots:
        if k.cls == "C2":
            continue
        present.add(k.cls)
        color = KNOT_COLORS[k.cls]
        for ax in row:
            ax.axvline(
                k.time_s,
                color=color,
                lw=1.1,
                ls="-.",
                alpha=0.8,
                gid=f"knot:{k.channel}:{k.cls}",
                zorder=2,
            )
        row[0].annotate(  # at the top, in the room `_set_ylim` leaves above the data
            k.cls,
            xy=(k.time_s, 1.0),
            xycoords=row[0].get_xaxis_transform(),
            xytext=(2, -2),
            textcoords="offset points",
            va="top",
            fontsize=7.5,
            color=color,
            fontweight="bold",
            zorder=6,
        )


#: End steps are drawn in the colour of the knot class they amount to.
END_STEP_CLASS = {"velocity": "C0", "acceleration": "C1"}


def _draw_end_steps(row: Sequence[Axes], ends: Sequence, present: set[str]) -> None:
    """At each end of the path where a channel leaves (or meets) rest with a step: a bar from
    zero to the step on the panel of what steps, marked, so the step from rest shows."""
    for e in ends:
        nu = KIND_NAMES.index(e.kind)
        ax = row[nu]
        color = KNOT_COLORS[END_STEP_CLASS[e.kind]]
        value = e.size if e.end == "start" else -e.size  # the value at the end itself
        ax.plot([e.time_s, e.time_s], [0.0, value], color=color, lw=3.0, alpha=0.8,
                solid_capstyle="butt", zorder=5, clip_on=False,
                gid=f"end-step:{e.channel}:{e.kind}")  # fmt: skip
        ax.plot([e.time_s], [value], marker="D", ms=5, color=color, zorder=5, clip_on=False)
        present.add("end-step")


def _legend_handles(present: set[str]) -> list:
    handles = [Line2D([], [], color=KEYFRAME_COLOR, lw=1, ls=":", label="keyframe")]
    handles.append(Line2D([], [], ls="none", marker="o", mfc="white", mec="#555555", label="key"))
    if "limit" in present:
        handles.append(Patch(fc="#2ca02c", alpha=0.15, ec="#4a8a4a", ls="--", label="allowed"))
    if "violation" in present:
        handles.append(Patch(fc=VIOLATION_COLOR, alpha=0.35, label="limit exceeded"))
    if "end-step" in present:
        handles.append(
            Line2D(
                [], [], color="#7a5a00", lw=3.0, marker="D", ms=5, label="step from rest at an end"
            )
        )
    for cls, what in (("C1", "acceleration step"), ("C0", "velocity step"), ("none", "jump")):
        if cls in present:
            handles.append(
                Line2D([], [], color=KNOT_COLORS[cls], ls="-.", label=f"{cls} knot ({what})")
            )
    return handles

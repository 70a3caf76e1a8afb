"""The stream-log figure: commanded vs measured positions and the following error over time.

It draws a log read by `motionpath.devices.log.read_log` (a `LogData`); plotting does not import
the devices room, so anything with the same attributes works: `channels`, `units`, `meta`,
`end`, and `commanded` / `measured` as (time_s (N,), sample (N,), values (N, C)).

The following error is the streamer's own (`err` rows of the log: measured minus the goal
commanded one cycle before the read), so the figure, the stream's summary and its trip agree.
"""

from __future__ import annotations

import re
import textwrap
from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from motionpath.errors import InputError
from motionpath.plotting.style import (
    VIOLATION_COLOR,
    channel_color,
    figure_style,
    new_figure,
    unit_of,
)


def following_error(log: Any) -> tuple[np.ndarray, np.ndarray]:
    """(time_s (M,), measured minus commanded (M, C)) of `log`, in the channels' units.

    The streamer's own figures where the log has them (`err` rows: measured minus the goal
    commanded one cycle before the read, the number its trip compared with the threshold); for
    an older log without them the same rule applied to its rows: each measurement against the
    command logged before the last one at or before it."""
    errors = getattr(log, "errors", None)
    if errors is not None and len(errors[0]):
        return np.asarray(errors[0], float), np.asarray(errors[2], float)
    ct, _, cv = log.commanded
    mt, _, mv = log.measured
    cv = np.asarray(cv, dtype=float)
    out = np.full((len(mt), cv.shape[1] if cv.ndim == 2 else 0), np.nan)
    before = np.searchsorted(ct, mt, side="right") - 2  # one before the last at or before
    ok = before >= 0
    out[ok] = np.asarray(mv, dtype=float)[ok] - cv[before[ok]]
    return np.asarray(mt, float), out


#: Events drawn with their text (at most; the rest as lines only, counted in a note).
MAX_EVENT_LABELS = 8
TITLE_WIDTH = 110  # characters per line of the figure title (a fault's message wraps)


def _path_span(cmd_t: np.ndarray, cmd_s: np.ndarray) -> tuple[float, float] | None:
    """The time span of the path's own commands (sample >= 0), None if there are none."""
    on_path = np.flatnonzero(np.asarray(cmd_s) >= 0)
    if on_path.size == 0:
        return None
    return float(cmd_t[on_path[0]]), float(cmd_t[on_path[-1]])


def _mark_phases(ax, cmd_t: np.ndarray, span: tuple[float, float] | None) -> None:
    """Shade the approach (before the path's first command) and the stop after its last."""
    if span is None or not len(cmd_t):
        return
    if cmd_t[0] < span[0]:
        ax.axvspan(cmd_t[0], span[0], color="#ececec", zorder=0, lw=0, gid="approach")
    if cmd_t[-1] > span[1]:
        ax.axvspan(span[1], cmd_t[-1], color="#f6e7e7", zorder=0, lw=0, gid="stop")


def _draw_events(axes_column, log: Any, labelled: bool) -> int:
    """Event lines in every panel of a column and, when `labelled`, their text in the first
    (an event closer than 3% of the time span to the last labelled one is not labelled, so
    texts never overlap); returns how many events got no text."""
    times = np.asarray(getattr(log, "event_times_s", np.zeros(0)), float)
    texts = list(getattr(log, "events", ()))[: times.size]
    if not times.size:
        return 0
    for ax in axes_column:
        trans = ax.get_xaxis_transform()
        ax.vlines(times, 0, 1, transform=trans, colors="#8a8a8a", lw=0.7, ls="-.", zorder=1,
                  gid="events")  # fmt: skip
    if not labelled:
        return 0
    top = axes_column[0]
    trans = top.get_xaxis_transform()
    gap = 0.03 * max(float(np.ptp(log.time_s)) if len(log.time_s) else 0.0, 1e-9)
    shown, last = 0, -np.inf
    for t, text in zip(times, texts, strict=True):
        if shown >= MAX_EVENT_LABELS or t - last < gap:
            continue
        text = re.sub(r"^t=[-+0-9.e]+\s+", "", text)  # the time is where the line is
        short = text if len(text) <= 40 else text[:38] + "…"
        top.text(t, 0.98, short + " ", transform=trans, rotation=90, ha="right", va="top",
                 fontsize=7, color="#555555", clip_on=True)  # fmt: skip
        shown, last = shown + 1, t
    return len(texts) - shown


def log_figure(log: Any, channels: Sequence[str] | None = None, title: str | None = None) -> Figure:
    """Per channel: commanded vs measured position (left) and the following error (right, when
    the device measured anything), with the approach and the stop shaded apart from the path,
    the log's events and the trip threshold.

    Lines carry gids `"cmd:<ch>"`, `"meas:<ch>"`, `"error:<ch>"`, `"trip:<ch>"`."""
    names = list(log.channels if channels is None else channels)
    for n in names:
        if n not in log.channels:
            raise InputError(f"channel {n!r} is not in the log (it has {', '.join(log.channels)})")
    err_t, error = following_error(log)
    cmd_t, cmd_s, cmd = log.commanded
    meas_t, _, meas = log.measured
    feedback = len(meas_t) > 0
    trips = getattr(log, "following_limits", np.full(len(log.channels), np.nan))
    span = _path_span(cmd_t, cmd_s)
    trip_drawn = False
    with figure_style():
        fig = new_figure(13.0 if feedback else 9.0, 2.3 * len(names) + 1.6)
        axes = fig.subplots(
            len(names), 2 if feedback else 1, sharex=True, squeeze=False,
            gridspec_kw={"width_ratios": [3, 2]} if feedback else None,
        )  # fmt: skip
        for row, n in enumerate(names):
            i = log.channels.index(n)
            color = channel_color(i)
            unit = unit_of(log.units[i] if i < len(log.units) else "", 0)
            ax = axes[row, 0]
            _mark_phases(ax, cmd_t, span)
            # a rig's log holds each device's rows, NaN in the other devices' channels
            mine_m, mine_c = np.isfinite(meas[:, i]), np.isfinite(cmd[:, i])
            if feedback:  # a wide pale band under the commanded line, so both show
                ax.plot(meas_t[mine_m], meas[mine_m, i], color=color, lw=4.0, alpha=0.35,
                        solid_capstyle="butt", label="measured", gid=f"meas:{n}")  # fmt: skip
            ax.plot(cmd_t[mine_c], cmd[mine_c, i], color="#1a1a1a" if feedback else color,
                    lw=1.0, drawstyle="steps-post", label="commanded", gid=f"cmd:{n}")  # fmt: skip
            ax.set_ylabel(f"{n} [{unit}]")
            if not feedback:
                continue
            ax_err = axes[row, 1]
            _mark_phases(ax_err, cmd_t, span)
            ax_err.axhline(0.0, color="#888888", lw=0.8)
            mine_e = np.isfinite(error[:, i])
            ax_err.plot(err_t[mine_e], error[mine_e, i], color=color, lw=1.1, gid=f"error:{n}")
            ax_err.set_ylabel(f"{n} measured − goal [{unit}]")
            finite = error[:, i][np.isfinite(error[:, i])]
            worst = f"max |error| {np.max(np.abs(finite)):.3g} {unit}" if finite.size else ""
            trip = float(trips[i]) if i < len(trips) else np.nan
            if np.isfinite(trip):
                low, high = ax_err.get_ylim()
                if trip <= 3 * max(abs(low), abs(high)):  # on scale: draw it
                    ax_err.axhline(trip, color=VIOLATION_COLOR, lw=1.0, ls="--", gid=f"trip:{n}")
                    ax_err.axhline(-trip, color=VIOLATION_COLOR, lw=1.0, ls="--")
                    trip_drawn = True
                worst += f"; trips at ±{trip:g} {unit}"
            ax_err.set_title(f"following error: {worst}", fontsize=9, loc="left")
        axes[0, 0].set_title(
            "commanded vs measured position"
            if feedback
            else "commanded position (the device reports no positions)",
            loc="left",
        )
        unlabelled = _draw_events(axes[:, 0], log, labelled=True)
        if feedback:
            _draw_events(axes[:, 1], log, labelled=False)
        for ax in axes[-1]:
            ax.set_xlabel("time [s]")
        fig.legend(handles=_legend_handles(feedback, span, cmd_t, trip_drawn, unlabelled),
                   loc="outside lower center", ncols=6, frameon=False)  # fmt: skip
        device = log.meta.get("device") or ""
        end = getattr(log, "end", None) or "cut short (no end line)"
        text = title or f"Stream log{' — ' + device if device else ''} — {end}"
        fig.suptitle(textwrap.fill(text, TITLE_WIDTH))
    return fig


def _legend_handles(feedback: bool, span, cmd_t, trip_drawn: bool, unlabelled: int) -> list:
    """One legend for the whole figure: what each line and shade is."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [Line2D([], [], color="#1a1a1a" if feedback else "#555555", lw=1.0,
                      label="commanded")]  # fmt: skip
    if feedback:
        handles.append(Line2D([], [], color="#777777", lw=4.0, alpha=0.35, label="measured"))
        if trip_drawn:
            handles.append(Line2D([], [], color=VIOLATION_COLOR, lw=1.0, ls="--",
                                  label="following-error trip"))  # fmt: skip
    if span is not None and len(cmd_t) and cmd_t[0] < span[0]:
        handles.append(Patch(color="#ececec", label="approach"))
    if span is not None and len(cmd_t) and cmd_t[-1] > span[1]:
        handles.append(Patch(color="#f6e7e7", label="stop"))
    more = f" ({unlabelled} more without text)" if unlabelled else ""
    handles.append(Line2D([], [], color="#8a8a8a", lw=0.7, ls="-.", label="event" + more))
    return handles

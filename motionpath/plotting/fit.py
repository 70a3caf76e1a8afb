"""The fit figure: a take, the curve fitted to it and its keys on one figure, with the error band.

Per channel two panels over time: above, the samples (dots), the fitted curve (line) with the
band of +-tolerance around it (the samples must lie inside), the keys (diamonds) and the
outliers left out (red crosses); below, the deviation of every sample from the curve against
the +-tolerance band, with the max and RMS errors written in the corner.

It draws any object with the attributes of `motionpath.fitting.fit.TakeFit` (`take`,
`channels`, `residual`, `outlier`, `key_time_s`, `key_values`, `evaluate`, `path.interval`): the
plotting room does not need the fitting room.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure

from motionpath.plotting.style import (
    VIOLATION_COLOR,
    channel_color,
    draw_keyframe_lines,
    figure_style,
    new_figure,
    unit_of,
)

#: Points along the fitted curve per second (and at least this many in all).
CURVE_POINTS_PER_S = 200
MIN_CURVE_POINTS = 2000


def fit_figure(fit: Any, title: str | None = None) -> Figure:
    """The figure of a fitted take (module docstring). Artists carry gids `samples:<ch>`,
    `curve:<ch>`, `band:<ch>`, `keys:<ch>`, `outliers:<ch>`, `deviation:<ch>`."""
    take = fit.take
    lo, hi = fit.path.interval
    n = max(MIN_CURVE_POINTS, int(CURVE_POINTS_PER_S * (hi - lo)))
    tt = np.linspace(lo, hi, n)
    curve = fit.evaluate(tt)
    at_keys = fit.evaluate(fit.key_time_s)
    channels = len(take.channels)
    with figure_style():
        fig = new_figure(12.0, 3.3 * channels + 1.0)
        axes = fig.subplots(
            2 * channels, 1, sharex=True, squeeze=False,
            gridspec_kw={"height_ratios": [3, 1.3] * channels},
        )[:, 0]  # fmt: skip
        for c, name in enumerate(take.channels):
            report = fit.channels[c]
            color = channel_color(c)
            unit = unit_of(take.units[c], 0)
            tol = report.tolerance
            ax, ax_dev = axes[2 * c], axes[2 * c + 1]
            draw_keyframe_lines(ax, fit.key_time_s)
            ax.fill_between(tt, curve[:, c] - tol, curve[:, c] + tol, color=color, alpha=0.18,
                            lw=0, label=f"±{tol:g} {unit} tolerance",
                            gid=f"band:{name}")  # fmt: skip
            used = np.isfinite(take.values[:, c]) & ~fit.outlier[:, c]
            ax.plot(take.time_s[used], take.values[used, c], ".", color="#333333", ms=2.2,
                    label=f"take ({report.samples} samples)", gid=f"samples:{name}")  # fmt: skip
            ax.plot(tt, curve[:, c], color=color, lw=1.6, label="fitted curve",
                    gid=f"curve:{name}")  # fmt: skip
            ax.plot(fit.key_time_s, at_keys[:, c], "D", color=color, mec="white", mew=0.8, ms=6,
                    label=f"{fit.keys} keys", gid=f"keys:{name}")  # fmt: skip
            bad = fit.outlier[:, c]
            if bad.any():  # drawn at the panel's edge when further off than the move spans
                y_lo, y_hi = _view(curve[:, c], take.values[used, c], tol)
                ax.set_ylim(y_lo, y_hi)
                ax.plot(take.time_s[bad], np.clip(take.values[bad, c], y_lo, y_hi), "x",
                        color=VIOLATION_COLOR, ms=6, mew=1.4, clip_on=False,
                        label=f"{int(bad.sum())} outliers left out",
                        gid=f"outliers:{name}")  # fmt: skip
            ax.set_ylabel(f"{name} [{unit}]")
            ax.legend(loc="best", framealpha=0.85, fontsize=8)
            dev = fit.residual[:, c]
            ax_dev.axhspan(-tol, tol, color=color, alpha=0.15, lw=0)
            ax_dev.axhline(0.0, color="#888888", lw=0.8)
            ax_dev.plot(take.time_s[used], dev[used], ".", color=color, ms=2.2,
                        gid=f"deviation:{name}")  # fmt: skip
            ax_dev.set_ylim(-1.6 * tol, 1.6 * tol)
            ax_dev.set_ylabel(f"take − fit [{unit}]")
            ax_dev.text(
                0.995, 0.92,
                f"max {report.max_error:.3g}, RMS {report.rms_error:.3g} {unit} "
                f"(tolerance {tol:g})",
                transform=ax_dev.transAxes, ha="right", va="top", fontsize=8, color="#444444",
            )  # fmt: skip
        axes[-1].set_xlabel("time [s]")
        rate = take.sample_rate_hz
        fig.suptitle(
            title
            or f"{take.source or 'take'}: {fit.keys} keys over {hi - lo:.3g} s "
            f"({fit.keys_per_s:.3g} keys/s against {rate:.3g} samples/s)"
        )
    return fig


def _view(curve: np.ndarray, samples: np.ndarray, tol: float) -> tuple[float, float]:
    """The value range a panel shows: the move and its band, not a wild outlier."""
    values = np.concatenate([curve, samples])
    lo, hi = float(np.min(values)) - tol, float(np.max(values)) + tol
    pad = 0.08 * (hi - lo)
    return lo - pad, hi + pad

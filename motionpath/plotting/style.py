"""Shared look of every figure: channel colours, fonts, unit labels, headless figure creation.

Figures are built on `matplotlib.figure.Figure` with the Agg canvas attached, never pyplot, so
nothing needs a display (pyplot is used only by the CLI's `--show`).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import matplotlib
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

#: One colour per channel, by the channel's index in the path (tab10 without red and grey,
#: which mean "violation" and "keyframe" here).
CHANNEL_COLORS = (
    "#1f77b4",
    "#ff7f0e",
    "#2ca02c",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#bcbd22",
    "#17becf",
)
VIOLATION_COLOR = "#d62728"
KEYFRAME_COLOR = "#a0a0a0"
CONTROL_COLOR = "#404040"
#: Knots whose continuity is below C2, by class (see `motionpath.checks.continuity.CLASSES`).
KNOT_COLORS = {"C1": "#b07a00", "C0": "#c0392b", "none": "#000000"}
SPEED_CMAP = "viridis"

#: Sizes for a figure read at 100 % on a laptop screen (saved at 100 dpi: 10 pt = 14 px).
STYLE = {
    "font.size": 10,
    "axes.titlesize": 11,
    "axes.labelsize": 10,
    "xtick.labelsize": 9,
    "ytick.labelsize": 9,
    "legend.fontsize": 9,
    "figure.titlesize": 14,
    "figure.titleweight": "bold",
    "axes.grid": True,
    "grid.color": "#e6e6e6",
    "grid.linewidth": 0.7,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.edgecolor": "#555555",
    "axes.axisbelow": True,
    # plain numbers (no "1e3" offsets or scientific notation) unless they do not fit
    "axes.formatter.useoffset": False,
    "axes.formatter.limits": (-5, 6),
    "svg.fonttype": "none",
    "pdf.fonttype": 42,
}

DPI = 100
_SUPERSCRIPT = {1: "", 2: "²", 3: "³"}
KIND_NAMES = ("position", "velocity", "acceleration", "jerk")


def channel_color(index: int) -> str:
    """The colour of the channel at `index` in its path, the same in every figure."""
    return CHANNEL_COLORS[index % len(CHANNEL_COLORS)]


def unit_of(unit: str, nu: int) -> str:
    """The unit of the nu-th time derivative: 'mm', 'mm/s', 'mm/s²', 'mm/s³' ('1' if unitless)."""
    base = unit or "1"
    return base if nu == 0 else f"{base}/s{_SUPERSCRIPT[nu]}"


def draw_keyframe_lines(ax, key_t) -> None:
    """A dotted line across the panel at each keyframe time (K,), drawn as one collection: a
    line per key and panel was an artist of its own to build, lay out and draw (same pixels)."""
    trans = ax.get_xaxis_transform()
    ax.vlines(key_t, 0, 1, transform=trans, colors=KEYFRAME_COLOR, lw=0.8, ls=":", zorder=1)


@contextmanager
def figure_style() -> Iterator[None]:
    """The house style, applied while a figure is built (rcParams are read at artist creation)."""
    with matplotlib.rc_context(STYLE):
        yield


def new_figure(width_in: float, height_in: float) -> Figure:
    """A constrained-layout figure with an Agg canvas: renders with no display."""
    fig = Figure(figsize=(width_in, height_in), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig: Figure, stream, fmt: str, dpi: float = DPI) -> None:
    """Write `fig` as png / svg / pdf to a binary stream (no timestamps, so output is stable)."""
    metadata = {"png": {"Software": None}, "svg": {"Date": None}, "pdf": {"CreationDate": None}}
    fig.savefig(stream, format=fmt, dpi=dpi, metadata=metadata.get(fmt))

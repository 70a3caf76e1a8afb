"""A take fitted as a path: the fewest keys whose curve stays within a tolerance of every sample.

    fit = fit_take(read_take("take.csv"), tolerance=[0.5, 0.5])
    fit.text                  # the path file: Hermite keys with tangents
    fit.channels[0].max_error # per channel: max and RMS deviation, outliers, noise

The steps (each in its module of `motionpath.fitting`):

1. `clean`: dropped samples (gaps, empty fields) are noted; outlier candidates are found
   (Hampel's identifier on a running median) and left out of the fit;
2. `knots` + `lsq`: a least-squares cubic spline (B-spline basis, banded normal equations)
   whose knots are chosen by insertion where the deviation is worst and removal where a knot
   is not needed, until every sample fitted is within `target` (a little under 1) of its
   channel's tolerance. `ends="rest"` (the default) brings the move to rest at both ends (zero
   velocity and acceleration), as a rig must start and stop; "free" fits the ends too;
3. the candidates are confirmed: one within its tolerance of the fit is a sample after all,
   and the fit is made again with it (until no candidate comes back); those that stay out are
   the take's outliers, reported with how far they are off;
4. `keys`: the spline as keys of its knots: natural keys (values only) at rest, Hermite keys
   with tangents with free ends, both the fitted curve exactly; the path file is then read back
   as `motionpath` reads any path file (`io.pathfile.parse_path`, `curves.build`) and its
   deviation from every sample measured again on that: the tolerance is verified on what was
   written, not on the fit in memory.

The deviation is measured at the samples of the take (at their times): between samples the
curve is a cubic, the take says nothing there.
"""

from __future__ import annotations

import math
import textwrap
from dataclasses import dataclass, field

import numpy as np

from motionpath.curves.build import PathCurves, build_curves
from motionpath.errors import InputError, MotionPathError
from motionpath.fitting.clean import Gap, gaps, noise_sigma, outlier_candidates
from motionpath.fitting.keys import decimals_for, hermite_keys, key_arrays, natural_keys
from motionpath.fitting.knots import KnotFit, KnotSelection, select_knots
from motionpath.fitting.lsq import spline_curve
from motionpath.io.frametable import PathText
from motionpath.io.pathfile import parse_path
from motionpath.io.takefile import sample_location
from motionpath.model.path import Path
from motionpath.model.take import Take
from motionpath.model.text import plural

ENDS = ("rest", "free")
#: Outlier candidates are this many robust standard deviations off their running median.
DEFAULT_OUTLIER_SIGMA = 5.0
#: The fit aims at this fraction of the tolerance; the rest covers the keys' rounding.
TARGET = 1.0 - 1e-3
#: Rounds of confirming outlier candidates (each puts back those the fit passes near).
CONFIRM_ROUNDS = 4
#: A tolerance under this many noise sigmas makes the keys follow the noise (said in the report).
NOISE_SIGMAS = 3.0
METHOD = (
    "least-squares cubic spline (B-spline basis) with knots inserted where the deviation is "
    "worst and removed where not needed (Dierckx 1993, section 5.2; Lyche and Morken 1988)"
)


class FitError(InputError):
    """The take cannot be fitted as asked (a tolerance below what its samples allow)."""


@dataclass(frozen=True)
class ChannelFit:
    """How one channel was fitted; errors in its unit, `max_error_time_s` where it is worst."""

    channel: str
    unit: str
    tolerance: float
    max_error: float
    max_error_time_s: float
    rms_error: float
    samples: int  # samples fitted (not missing, not an outlier)
    missing: int  # samples with no value (dropped reads, empty fields)
    outliers: int
    outlier_max_off: float  # how far the worst outlier is from the fitted curve (0: none)
    noise_sigma: float
    peak_velocity: float
    peak_acceleration: float

    @property
    def ok(self) -> bool:
        return self.max_error <= self.tolerance

    @property
    def follows_noise(self) -> bool:
        """The tolerance is so close to the noise that the keys follow it."""
        return self.noise_sigma > 0 and self.tolerance < NOISE_SIGMAS * self.noise_sigma

    def as_dict(self) -> dict:
        return {
            "channel": self.channel,
            "unit": self.unit,
            "tolerance": self.tolerance,
            "max_error": self.max_error,
            "max_error_time_s": self.max_error_time_s,
            "rms_error": self.rms_error,
            "samples": self.samples,
            "missing": self.missing,
            "outliers": self.outliers,
            "outlier_max_off": self.outlier_max_off,
            "noise_sigma": self.noise_sigma,
            "peak_velocity": self.peak_velocity,
            "peak_acceleration": self.peak_acceleration,
            "ok": self.ok,
        }


@dataclass(frozen=True, eq=False)
class TakeFit:
    """A fitted take: the path file's `text`, the `path` and `curves` it loads as, the keys,
    per channel its `ChannelFit`, and per sample (N, C) the deviation `residual` (sample minus
    curve, NaN where missing), `fitted` (the sample was fitted) and `outlier`."""

    take: Take
    text: str
    path: Path
    curves: PathCurves
    key_time_s: np.ndarray
    key_values: np.ndarray
    channels: tuple[ChannelFit, ...]
    residual: np.ndarray
    fitted: np.ndarray
    outlier: np.ndarray
    gaps: tuple[Gap, ...]
    ends: str
    solves: int  # least-squares solves it took
    form: str = ""  # how the keys are written (natural keys, Hermite keys with tangents)
    method: str = METHOD
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def keys(self) -> int:
        return int(self.key_time_s.size)

    @property
    def duration_s(self) -> float:
        lo, hi = self.path.interval
        return hi - lo

    @property
    def keys_per_s(self) -> float:
        return self.keys / self.duration_s if self.duration_s > 0 else math.inf

    @property
    def dropped(self) -> int:
        return sum(g.dropped for g in self.gaps)

    @property
    def ok(self) -> bool:
        return all(c.ok for c in self.channels)

    def evaluate(self, time_s: np.ndarray, nu: int = 0) -> np.ndarray:
        """The fitted curve (as loaded from `text`) at times in the path's interval (N, C)."""
        return self.curves.evaluate(np.asarray(time_s, dtype=float), nu)


def tolerances(take: Take, tolerance) -> np.ndarray:
    """Per channel (C,) from one number, a sequence (one per channel) or a dict by name."""
    if isinstance(tolerance, dict):
        unknown = [n for n in tolerance if n not in take.channels]
        if unknown:
            raise InputError(
                f"tolerance for {', '.join(map(repr, unknown))}: not a channel of the take "
                f"({', '.join(take.channels)})"
            )
        missing = [n for n in take.channels if n not in tolerance]
        if missing:
            raise InputError(f"no tolerance for channel {', '.join(map(repr, missing))}")
        tol = np.array([float(tolerance[n]) for n in take.channels])
    else:
        tol = np.broadcast_to(np.asarray(tolerance, dtype=float), (len(take.channels),)).copy()
    if not np.all(np.isfinite(tol) & (tol > 0)):
        raise InputError(f"a tolerance must be a positive number, got {tol.tolist()}")
    return tol


def time_decimals(take: Take) -> int:
    """Decimal places of a second the key times are placed on: the sample spacing's (10 ms at
    100 Hz: 2, also with a little jitter in the spacing; 5 ms at 200 Hz: 3), at most 6."""
    period = take.median_period_s
    return int(min(6, max(0, math.ceil(-math.log10(period) - 0.1)))) if period > 0 else 3


def fit_take(
    take: Take,
    tolerance,
    *,
    ends: str = "rest",
    outlier_sigma: float | None = DEFAULT_OUTLIER_SIGMA,
    name: str | None = None,
    channel_specs: dict[str, dict] | None = None,
    comments: list[str] | None = None,
) -> TakeFit:
    """Fit `take` within `tolerance` (per channel, in its unit; see `tolerances`) with as few
    keys as the knot selection finds (module docstring). `outlier_sigma` None fits every
    sample. `channel_specs` adds to each channel's entry in the path file (e.g. its `limits`);
    the unit is the take's. Raises FitError when the tolerance cannot be met."""
    if ends not in ENDS:
        raise InputError(f"ends must be one of {', '.join(ENDS)}, got {ends!r}")
    if take.size < 4:
        raise InputError(f"a take needs at least 4 samples, this one has {take.size}")
    tol = tolerances(take, tolerance)
    t, y = take.time_s, take.values
    valid = np.isfinite(y)
    if outlier_sigma is not None and not outlier_sigma > 0:
        raise InputError(f"outlier sigma must be positive, got {outlier_sigma!r}")
    outlier = (
        outlier_candidates(t, y, tol, outlier_sigma) if outlier_sigma else np.zeros_like(valid)
    )
    decimals = time_decimals(take)
    a, b = _on_grid(t[0], decimals, -1), _on_grid(t[-1], decimals, 1)
    solves = 0
    fit: KnotFit | None = None
    for _ in range(CONFIRM_ROUNDS):
        weights = (valid & ~outlier).astype(float)
        selection = KnotSelection(t, y, weights, tol, (a, b), rest=ends == "rest",
                                  decimals=decimals, target=TARGET)  # fmt: skip
        fit = select_knots(selection)
        solves += selection.fits
        if not fit.met:
            raise _cannot_fit(take, tol, selection, fit)
        off = np.abs(np.where(valid, y, 0.0) - fit.fitted)
        back = outlier & (off <= TARGET * tol[None, :])
        if not back.any():
            break
        outlier = outlier & ~back
    assert fit is not None
    text, path, curves, keys, form = _written(take, fit, tol, ends, name, channel_specs, comments)
    residual = np.where(valid, y - _at_samples(curves, t), np.nan)
    outlier = outlier & ~(np.abs(np.nan_to_num(residual)) <= tol[None, :])  # within: a sample
    fitted = valid & ~outlier
    dev = np.where(fitted, np.abs(residual), 0.0)
    if np.any(dev > tol[None, :]):  # the rounding of keys would cost the tolerance: write exact
        text, path, curves, keys, form = _written(take, fit, tol, ends, name, channel_specs,
                                                  comments, rounded=False)  # fmt: skip
        residual = np.where(valid, y - _at_samples(curves, t), np.nan)
        dev = np.where(fitted, np.abs(residual), 0.0)
        if np.any(dev > tol[None, :]):
            raise MotionPathError("the fitted path does not reproduce its fit (a bug)")
    key_t, key_v = key_arrays(keys, take.channels)
    sigma = noise_sigma(y)
    velocity, acceleration = _peaks(curves)
    reports = []
    for c, ch in enumerate(take.channels):
        used = fitted[:, c]
        worst = int(np.argmax(dev[:, c]))
        off_out = np.abs(residual[outlier[:, c], c])
        reports.append(
            ChannelFit(
                channel=ch,
                unit=take.units[c],
                tolerance=float(tol[c]),
                max_error=float(dev[worst, c]),
                max_error_time_s=float(t[worst]),
                rms_error=float(np.sqrt(np.mean(residual[used, c] ** 2))) if used.any() else 0.0,
                samples=int(np.count_nonzero(used)),
                missing=int(np.count_nonzero(~valid[:, c])),
                outliers=int(np.count_nonzero(outlier[:, c])),
                outlier_max_off=float(off_out.max()) if off_out.size else 0.0,
                noise_sigma=float(sigma[c]),
                peak_velocity=float(velocity[c]),
                peak_acceleration=float(acceleration[c]),
            )
        )
    for arr in (residual, fitted, outlier):
        arr.flags.writeable = False
    return TakeFit(
        take=take,
        text=text,
        path=path,
        curves=curves,
        key_time_s=key_t,
        key_values=key_v,
        channels=tuple(reports),
        residual=residual,
        fitted=fitted,
        outlier=outlier,
        gaps=tuple(gaps(t)),
        ends=ends,
        solves=solves,
        form=form,
    )


def _on_grid(time_s: float, decimals: int, side: int) -> float:
    """The grid time at or before (side -1) / at or after (side 1) time_s."""
    step = 10.0**-decimals
    at = round((math.floor if side < 0 else math.ceil)(time_s / step) * step, decimals)
    while (at > time_s) if side < 0 else (at < time_s):
        at = round(at + side * step, decimals)
    return at


def _at_samples(curves: PathCurves, t: np.ndarray) -> np.ndarray:
    return curves.evaluate(t, 0)


def _written(take, fit: KnotFit, tol, ends, name, channel_specs, comments, rounded: bool = True):
    """The path file of a fit (natural keys at rest, Hermite keys with tangents with free ends:
    `motionpath.fitting.keys`), read back as motionpath reads path files."""
    curve = spline_curve(fit.knots, fit.coef)
    if ends == "rest":
        decimals = [decimals_for(float(x)) for x in tol] if rounded else None
        keys = natural_keys(curve, take.channels, decimals)
        interpolation = {"type": "natural", "ends": "rest"}
        form = "natural keys (C2, at rest at both ends)"
    else:
        keys = hermite_keys(curve, take.channels)
        interpolation = {"type": "hermite"}
        form = "Hermite keys with tangents"
    specs = {}
    for ch, unit in zip(take.channels, take.units, strict=True):
        spec = {"unit": unit} if unit else {}
        spec.update((channel_specs or {}).get(ch, {}))
        specs[ch] = spec
    source = take.source or "a take"
    lo, hi = float(take.time_s[0]), float(take.time_s[-1])
    head = [
        f"Fitted by `motionpath fit` from {source}: {plural(take.size, 'sample')}, "
        f"{lo:g} to {hi:g} s, as {plural(len(keys), 'key')}: {form}; tolerance "
        + ", ".join(
            f"{c} {x:g}{' ' + u if u else ''}"
            for c, x, u in zip(take.channels, tol, take.units, strict=True)
        )
        + ".",
        f"A {METHOD}. The keys are the fitted curve; edit them freely and `motionpath check`.",
    ]
    lines = [w for c in head + list(comments or []) for w in textwrap.wrap(c, 96) or [""]]
    doc = PathText(
        name=name or _stem(take.source) or "take",
        comments=lines,
        channels=specs,
        keyframes=keys,
        interpolation=interpolation,
    )
    text = doc.text()
    path = parse_path(text, "<fitted path>")
    return text, path, build_curves(path), keys, form


def _stem(source: str | None) -> str | None:
    if not source:
        return None
    from pathlib import Path as FsPath

    return FsPath(source).stem


def _peaks(curves: PathCurves) -> tuple[np.ndarray, np.ndarray]:
    """Per channel, the largest |velocity| and |acceleration| of the fitted curve (exact)."""
    from motionpath.checks.limits import segment_extrema

    out = []
    for nu in (1, 2):
        peaks = []
        for curve in curves.channels:
            _, values = segment_extrema(curve, nu)
            peaks.append(float(np.max(np.abs(values))) if values.size else 0.0)
        out.append(np.array(peaks))
    return out[0], out[1]


def _cannot_fit(take: Take, tol: np.ndarray, selection: KnotSelection, fit: KnotFit) -> FitError:
    """Where and why no spline meets the tolerance: the worst sample, the noise there."""
    r = np.abs(selection.y - fit.fitted) / tol[None, :]
    r = np.where(selection.w > 0, r, 0.0)
    k, c = np.unravel_index(int(np.argmax(r)), r.shape)
    sigma = noise_sigma(take.values)[c]
    unit = f" {take.units[c]}" if take.units[c] else ""
    where = sample_location(take, int(k))
    at = f" (line {where.line})" if where is not None else ""
    need = ""
    if sigma > 0:
        need = (
            f"; the take's noise on {take.channels[c]} is sigma {sigma:.3g}{unit} (its peaks "
            f"reach about 4 sigma): try a tolerance of {4 * sigma:.2g}{unit} or more"
        )
    lo, hi = take.time_s[0], take.time_s[-1]
    if selection.rest and min(take.time_s[k] - lo, hi - take.time_s[k]) < 0.05 * (hi - lo):
        need += (
            "; the take is still moving at its "
            + ("start" if take.time_s[k] - lo < hi - take.time_s[k] else "end")
            + ": fit it with free ends, or record from and to rest"
        )
    return FitError(
        f"{take.channels[c]}: no spline with knots at least "
        f"{selection.min_gap_s * 1e3:.3g} ms apart stays within {tol[c]:g}{unit} of the take: "
        f"at t={take.time_s[k]:.6g} s{at} the closest is {r[k, c] * tol[c]:.3g}{unit} off{need}"
    )

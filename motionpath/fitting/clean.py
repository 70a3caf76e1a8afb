"""What a recording needs before it is fitted: its dropped samples, its noise, its outliers.

* Dropped samples: a gap between two samples longer than GAP_FACTOR times the take's usual
  spacing is where reads were lost; `gaps` lists them (the fit needs nothing more: it is a
  least-squares fit on the samples there are, and bridges a gap smoothly, see `lsq`). A field
  left empty in a CSV row is a missing value of that channel only (NaN in the take).
* Noise: sigma from the median absolute deviation of second differences (white noise of sigma
  has second differences of sigma * sqrt(6); the motion itself barely shows at the sample
  spacing). It says whether a tolerance is below what the recording can show.
* Outliers: single wrong reads (a glitch, a corrupt reply that passed). A sample is a candidate
  when two robust references agree that it is off, each by more than `sigma` robust standard
  deviations of its departures (1.4826 MAD) and by more than the tolerance (a departure within
  it cannot cost a key): the running median of its 2h+1 neighbours (Hampel's identifier:
  F. R. Hampel, "The influence curve and its role in robust estimation", JASA 69, 1974; L.
  Davies and U. Gather, JASA 88, 1993), which keeps the edges of fast moves but shifts by a
  sample's worth of motion on a ramp next to a spike, and the median of the h straight lines
  through the pairs of neighbours at equal distances on either side, read at the sample's time
  (exact on a ramp, whatever the timing jitter, but not at the edge of a step). A running median
  of 7 cannot flag a run of more than 3 samples: a real motion is never taken for a glitch. The
  fit then confirms each candidate (`motionpath.fitting.fit`): one within the tolerance of the
  fitted curve is kept as a sample after all.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: A gap longer than this many usual sample spacings is where samples were dropped.
GAP_FACTOR = 1.5
#: Half width of the running median of the outlier test (samples each side).
HALF_WINDOW = 3
#: Normal-consistent scale of the median absolute deviation.
MAD_SCALE = 1.4826


@dataclass(frozen=True)
class Gap:
    """Samples missing between two that are there: from `start_s` to `end_s`, about `dropped`
    samples at the take's usual spacing."""

    start_s: float
    end_s: float
    dropped: int


def gaps(time_s: np.ndarray) -> list[Gap]:
    """Where samples were dropped (see the module docstring)."""
    t = np.asarray(time_s, dtype=float)
    if t.size < 3:
        return []
    dt = np.diff(t)
    usual = float(np.median(dt))
    out = []
    for i in np.flatnonzero(dt > GAP_FACTOR * usual):
        out.append(Gap(float(t[i]), float(t[i + 1]), max(1, int(round(dt[i] / usual)) - 1)))
    return out


def noise_sigma(values: np.ndarray) -> np.ndarray:
    """Per channel (C,), the noise of samples values (N, C) (NaN: missing, skipped), from the
    MAD of second differences of the samples there are."""
    x = np.asarray(values, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    out = np.zeros(x.shape[1])
    for c in range(x.shape[1]):
        v = x[np.isfinite(x[:, c]), c]
        if v.size < 5:
            continue
        d2 = np.diff(v, 2)
        out[c] = MAD_SCALE * float(np.median(np.abs(d2 - np.median(d2)))) / np.sqrt(6.0)
    return out


def running_median(v: np.ndarray, h: int = HALF_WINDOW) -> np.ndarray:
    """The median of each sample's neighbourhood: 2h+1 samples, fewer (still centred) near the
    ends, so a monotone stretch's median is its own middle sample everywhere."""
    n = v.size
    out = np.array(v, dtype=float)
    if n >= 2 * h + 1:
        windows = np.lib.stride_tricks.sliding_window_view(v, 2 * h + 1)
        out[h : n - h] = np.median(windows, axis=1)
    for i in range(min(h, n)):
        for j in (i, n - 1 - i):
            half = min(j, n - 1 - j, h)
            out[j] = np.median(v[j - half : j + half + 1])
    return out


def pair_lines(t: np.ndarray, v: np.ndarray, h: int = HALF_WINDOW) -> np.ndarray:
    """At each sample, the median over k = 1..h of the line through samples i-k and i+k read
    at t_i (NaN at the first and last sample, which have no pair)."""
    n = v.size
    refs = np.full((h, n), np.nan)
    for k in range(1, h + 1):
        if n <= 2 * k:
            break
        i = np.arange(k, n - k)
        w = (t[i] - t[i - k]) / (t[i + k] - t[i - k])
        refs[k - 1, i] = v[i - k] + (v[i + k] - v[i - k]) * w
    out = np.full(n, np.nan)
    have = np.isfinite(refs).any(axis=0)
    out[have] = np.nanmedian(refs[:, have], axis=0)
    return out


def _flagged(dev: np.ndarray, sigma: float, tol: float) -> np.ndarray:
    finite = np.isfinite(dev)
    scale = MAD_SCALE * float(np.median(np.abs(dev[finite]))) if finite.any() else 0.0
    return finite & (np.abs(np.nan_to_num(dev)) > max(sigma * scale, tol))


def outlier_candidates(
    time_s: np.ndarray,
    values: np.ndarray,
    tolerance: np.ndarray,
    sigma: float,
    h: int = HALF_WINDOW,
) -> np.ndarray:
    """(N, C) True where a sample is an outlier candidate (module docstring); NaN samples are
    never candidates. `tolerance` (C,) in the channels' units."""
    t = np.asarray(time_s, dtype=float)
    x = np.asarray(values, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    tol = np.broadcast_to(np.asarray(tolerance, dtype=float), (x.shape[1],))
    out = np.zeros(x.shape, dtype=bool)
    for c in range(x.shape[1]):
        have = np.flatnonzero(np.isfinite(x[:, c]))
        if have.size < 2 * h + 1:
            continue
        v, tv = x[have, c], t[have]
        by_median = _flagged(v - running_median(v, h), sigma, tol[c])
        by_lines = _flagged(v - pair_lines(tv, v, h), sigma, tol[c])
        out[have[by_median & by_lines], c] = True
    return out

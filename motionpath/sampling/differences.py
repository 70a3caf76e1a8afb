"""The finite differences of samples as a device is sent them: velocity, acceleration and jerk
from sample to sample, from rest into the first and back to rest after the last."""

from __future__ import annotations

import numpy as np

#: Held samples added on each side: enough for the third difference to see a start or a stop.
HELD_SAMPLES = 2


def sent_differences(
    time_s: np.ndarray, positions: np.ndarray, from_rest: bool = True, to_rest: bool = True
) -> tuple[list[np.ndarray], np.ndarray]:
    """([velocity, acceleration, jerk], index): the k-th finite differences (M' - k, C) of
    `positions` (M, C) at `time_s` (M,, s), with HELD_SAMPLES copies of the first sample before
    it (`from_rest`) and of the last after it (`to_rest`), so that starting or ending in motion
    counts as the jump it is; `index` (M',) maps each padded sample to its sample. Fewer than
    three differences when there are too few samples."""
    t = np.asarray(time_s, dtype=float)
    x = np.asarray(positions, dtype=float)
    pad = HELD_SAMPLES
    dt_nominal = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    tt, xx, index = t, x, np.arange(t.size)
    if from_rest:
        tt = np.concatenate([tt[0] - dt_nominal * np.arange(pad, 0, -1), tt])
        xx = np.vstack([np.repeat(xx[:1], pad, axis=0), xx])
        index = np.concatenate([np.zeros(pad, dtype=int), index])
    if to_rest:
        tt = np.concatenate([tt, tt[-1] + dt_nominal * np.arange(1, pad + 1)])
        xx = np.vstack([xx, np.repeat(xx[-1:], pad, axis=0)])
        index = np.concatenate([index, np.full(pad, t.size - 1)])
    derivs = []
    d, times = xx, tt
    for _ in range(3):
        if d.shape[0] < 2:
            break
        d = np.diff(d, axis=0) / np.diff(times)[:, None]
        times = 0.5 * (times[1:] + times[:-1])
        derivs.append(d)
    return derivs, index

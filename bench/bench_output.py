"""CSV output: motionpath's writer against numpy.savetxt, the Python formatting it replaced, and
the floor (writing the same bytes raw), interleaved, medians of repeats.

    python bench/bench_output.py [--rows 1000000] [--repeat 5]
"""

from __future__ import annotations

import argparse
import io
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from motionpath_cli.output import write_csv

NAMES = ["t", "x", "y", "z"]
CHUNK = 50_000  # rows per chunk, as `sample` streams them


def table(rows: int) -> np.ndarray:
    t = np.arange(rows) / 1000.0
    rng = np.random.default_rng(0)
    return np.column_stack([t, 300 * np.sin(t), 40 * np.cos(t), rng.standard_normal(rows)])


def chunks(data: np.ndarray):
    for start in range(0, data.shape[0], CHUNK):
        yield data[start : start + CHUNK]


def ours(path: Path, data: np.ndarray) -> None:
    with open(path, "w", newline="") as f:
        write_csv(f, NAMES, chunks(data))


def python_format(path: Path, data: np.ndarray) -> None:
    """The writer before: one %-format call per chunk (%.15g, numpy.savetxt's bytes)."""
    row = ",".join(["%.15g"] * len(NAMES)) + "\n"
    with open(path, "w", newline="") as f:
        f.write(",".join(NAMES) + "\n")
        for part in chunks(data):
            f.write((row * part.shape[0]) % tuple(part.ravel().tolist()))


def savetxt(path: Path, data: np.ndarray) -> None:
    np.savetxt(path, data, fmt="%.15g", delimiter=",", header=",".join(NAMES), comments="")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    data = table(args.rows)
    times: dict[str, list[float]] = {"raw": [], "motionpath": [], "python %": [], "savetxt": []}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out.csv"
        ours(out, data)
        payload = out.read_bytes()
        assert np.array_equal(np.loadtxt(io.BytesIO(payload), delimiter=",", skiprows=1), data)
        for _ in range(args.repeat):  # interleaved, so load changes hit every writer alike
            for name, run in (
                ("raw", lambda: out.write_bytes(payload)),
                ("motionpath", lambda: ours(out, data)),
                ("python %", lambda: python_format(out, data)),
                ("savetxt", lambda: savetxt(out, data)),
            ):
                t0 = time.perf_counter()
                run()
                times[name].append(time.perf_counter() - t0)
    raw = statistics.median(times["raw"])
    print(f"{args.rows} rows x {len(NAMES)} columns, {len(payload) / 1e6:.1f} MB, "
          f"medians of {args.repeat}")  # fmt: skip
    print("| writer | median s | x raw |")
    print("| --- | --- | --- |")
    for name, ts in times.items():
        m = statistics.median(ts)
        print(f"| {name} | {m:.3f} | {m / raw:.1f} |")


if __name__ == "__main__":
    main()

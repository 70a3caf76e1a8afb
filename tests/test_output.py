"""The sample writers: NPZ laid out once, readable by numpy and zipfile, bytes counted."""

from __future__ import annotations

import io
import zipfile

import numpy as np
import pytest

from motionpath_cli.output import write_csv, write_npz


class CountingFile(io.BytesIO):
    """A seekable file that counts the bytes written to it."""

    written = 0

    def write(self, data) -> int:
        self.written += len(data)
        return super().write(data)


class Pipe(io.RawIOBase):
    def __init__(self):
        self.data = bytearray()

    def writable(self) -> bool:
        return True

    def write(self, b) -> int:
        self.data += b
        return len(b)


def _chunks(table: np.ndarray, size: int):
    for start in range(0, table.shape[0], size):
        yield table[start : start + size]


@pytest.mark.parametrize("rows, chunk", [(1, 1), (1000, 7), (250_001, 50_000)])
def test_npz_is_written_once_and_reads_back_exactly(rows, chunk):
    rng = np.random.default_rng(rows)
    table = rng.normal(size=(rows, 4)) * 10.0 ** rng.integers(-300, 300, size=(rows, 4))
    names = ["t", "pan", "tilt/roll", "pan.vel"]
    out = CountingFile()
    write_npz(out, names, _chunks(table, chunk), rows)
    data = out.getvalue()
    payload = 8 * rows * len(names)
    assert len(data) > payload and out.written - len(data) < 2_000  # headers patched, no 2nd copy
    with zipfile.ZipFile(io.BytesIO(data)) as zf:
        assert zf.testzip() is None  # every CRC-32 right
        assert all(i.compress_type == zipfile.ZIP_STORED for i in zf.infolist())
    loaded = np.load(io.BytesIO(data))
    assert list(loaded.keys()) == ["t", "pan", "tilt_roll", "pan.vel"]
    for i, key in enumerate(loaded.keys()):
        np.testing.assert_array_equal(loaded[key], table[:, i])


def test_npz_to_a_pipe_is_the_same_bytes():
    table = np.arange(30.0).reshape(10, 3)
    seekable, pipe = io.BytesIO(), Pipe()
    write_npz(seekable, ["a", "b", "c"], _chunks(table, 4), 10)
    write_npz(pipe, ["a", "b", "c"], _chunks(table, 4), 10)
    assert bytes(pipe.data) == seekable.getvalue()


def test_npz_refuses_a_row_count_other_than_announced():
    table = np.zeros((5, 2))
    with pytest.raises(ValueError, match="more than the 4 rows announced"):
        write_npz(io.BytesIO(), ["a", "b"], _chunks(table, 2), 4)
    with pytest.raises(ValueError, match="5 rows written, 6 announced"):
        write_npz(io.BytesIO(), ["a", "b"], _chunks(table, 2), 6)


def test_csv_numbers_read_back_as_the_same_floats():
    rng = np.random.default_rng(7)
    table = np.column_stack([
        np.arange(1000) / 1000.0, rng.standard_normal(1000) * 1e3, rng.standard_normal(1000) * 1e-9,
        np.r_[0.0, -0.0, 1e-300, 1e300, 0.1 + 0.2, rng.standard_normal(995)],
    ])  # fmt: skip
    out = io.StringIO()
    write_csv(out, ["t", "a", "b", "c"], _chunks(table, 333))
    text = out.getvalue()
    lines = text.splitlines()
    assert lines[0] == "t,a,b,c" and len(lines) == 1001
    back = np.loadtxt(io.StringIO(text), delimiter=",", skiprows=1)
    assert np.array_equal(back, table)  # every bit
    assert "0.30000000000000004" in text and "1e-300" in text

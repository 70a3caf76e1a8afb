"""Writing samples: CSV / JSON / NPZ, to stdout or atomically to a file, in chunks."""

from __future__ import annotations

import io
import json
import os
import struct
import sys
import tempfile
import zlib
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # numpy is imported by the writers, not by `motionpath --help`
    import numpy as np

FORMATS = ("csv", "json", "npz")


def format_from_name(output: str | None, given: str | None) -> str:
    """The sample format: --format, else OUT's extension, else csv; an extension that names no
    format we write (out.xlsx) is refused rather than filled with CSV."""
    from motionpath.errors import InputError

    if given:
        return given
    if output and output != "-":
        suffix = Path(output).suffix.lower().lstrip(".")
        if suffix in FORMATS:
            return suffix
        if suffix:
            raise InputError(
                f"{output}: .{suffix} is not a format motionpath writes ({', '.join(FORMATS)}); "
                "name the file .csv/.json/.npz or give --format"
            )
    return "csv"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextmanager
def atomic_output(path: str | None, binary: bool = False, inputs: Iterable[str] = ()) -> Iterator:
    """A stream to `path`: '-'/None is stdout (binary refused on a terminal). A regular file (or
    the file a symlink points to) is replaced only on success, never half-written, keeping its
    mode (a new one gets the umask's); a device node or FIFO (`/dev/stdout`) is written through,
    never replaced. `inputs` are files the command reads: writing over one is refused."""
    from motionpath.errors import InputError

    if path in (None, "-"):
        out = sys.stdout.buffer if binary else sys.stdout
        if binary and sys.stdout.isatty():
            raise InputError("refusing to write binary output to a terminal: give -o FILE")
        yield out
        out.flush()
        return
    target = Path(path)
    for name in inputs:
        if name and target.exists() and Path(name).exists() and target.samefile(name):
            raise InputError(f"{path} is an input of this command: refusing to write over it")
    if target.exists() and not target.resolve().is_file():  # a device, a FIFO: write through
        with open(target, "wb" if binary else "w", newline="" if not binary else None) as f:
            yield f
        return
    target = target.resolve() if target.is_symlink() else target
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(f"{path}: the folder {folder} does not exist")
    mode = target.stat().st_mode & 0o7777 if target.exists() else 0o666 & ~_umask()
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=folder)
    try:
        with os.fdopen(fd, "wb" if binary else "w", newline="" if not binary else None) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    except BaseException:
        os.unlink(tmp)
        raise


def write_csv(stream, names: list[str], chunks: Iterable[np.ndarray]) -> None:
    """A header line, then one line per row: each number the shortest decimal that reads back
    as the same float64 (exact), formatted by polars' CSV writer (Rust; about 2x the time of
    writing the bytes, where Python's own formatting takes 20x; bench/bench_output.py)."""
    import numpy as np
    import polars as pl

    stream.write(",".join(names) + "\n")
    for table in chunks:  # straight to the stream: memory stays flat however long the path
        table = np.asarray(table, dtype=float).reshape(-1, len(names))
        frame = pl.from_numpy(table, schema=[f"c{i}" for i in range(len(names))])
        stream.write(frame.write_csv(include_header=False))


def write_json(stream, names: list[str], chunks: Iterable[np.ndarray], meta: dict) -> None:
    import numpy as np

    table = np.vstack(list(chunks))
    doc = dict(meta, columns=names, data={n: table[:, i].tolist() for i, n in enumerate(names)})
    json.dump(doc, stream)
    stream.write("\n")


def write_npz(stream, names: list[str], chunks: Iterable[np.ndarray], rows: int) -> None:
    """An .npz (an uncompressed zip of one float64 .npy per column) of `rows` rows, written once.

    The zip is laid out by hand (PKWARE APPNOTE 6.3: local headers with Zip64 sizes, the central
    directory, the Zip64 end records): each column's member has its place known in advance, so
    each chunk's columns go straight to their places in the seekable `stream`, and the CRC-32s
    are patched into the local headers at the end. Nothing is held, nothing written twice."""
    import numpy as np

    if not stream.seekable():  # a pipe: lay it out in a temporary file, then copy it over
        with tempfile.TemporaryFile() as tmp:
            write_npz(tmp, names, chunks, rows)
            tmp.seek(0)
            while block := tmp.read(1 << 22):
                stream.write(block)
        return
    members = []
    offset = stream.tell()
    for name in names:
        key = f"{_npz_key(name)}.npy".encode()
        header = _npy_header(np, rows)
        size = len(header) + 8 * rows
        members.append([key, offset, header, size, zlib.crc32(header)])
        offset += _LOCAL.size + len(key) + _ZIP64_LOCAL.size + size
    for key, at, header, size, _ in members:
        stream.seek(at)
        stream.write(_local_header(key, size, 0) + header)
    done = 0
    for table in chunks:
        table = np.asarray(table, dtype="<f8")
        if done + table.shape[0] > rows:
            raise ValueError(f"write_npz: more than the {rows} rows announced")
        for i, member in enumerate(members):
            data = np.ascontiguousarray(table[:, i]).tobytes()
            key, at, header = member[0], member[1], member[2]
            stream.seek(at + _LOCAL.size + len(key) + _ZIP64_LOCAL.size + len(header) + 8 * done)
            stream.write(data)
            member[4] = zlib.crc32(data, member[4])
        done += table.shape[0]
    if done != rows:
        raise ValueError(f"write_npz: {done} rows written, {rows} announced")
    for key, at, _, size, crc in members:
        stream.seek(at)
        stream.write(_local_header(key, size, crc))
    stream.seek(offset)
    directory = b"".join(_central_header(key, size, crc, at) for key, at, _, size, crc in members)
    stream.write(directory)
    n = len(members)
    stream.write(_ZIP64_END.pack(0x06064B50, 44, 45, 45, 0, 0, n, n, len(directory), offset))
    stream.write(_ZIP64_LOCATOR.pack(0x07064B50, 0, offset + len(directory), 1))
    stream.write(_END.pack(0x06054B50, 0, 0, 0xFFFF, 0xFFFF, 0xFFFFFFFF, 0xFFFFFFFF, 0))


# Zip records (little-endian), as APPNOTE.TXT 6.3 sections 4.3.7, 4.3.12, 4.3.14-16, 4.5.3.
_LOCAL = struct.Struct("<IHHHHHIIIHH")
_ZIP64_LOCAL = struct.Struct("<HHQQ")
_CENTRAL = struct.Struct("<IHHHHHHIIIHHHHHII")
_ZIP64_CENTRAL = struct.Struct("<HHQQQ")
_ZIP64_END = struct.Struct("<IQHHIIQQQQ")
_ZIP64_LOCATOR = struct.Struct("<IIQI")
_END = struct.Struct("<IHHHHIIH")
_DOS_DATE = (1980 - 1980) << 9 | 1 << 5 | 1  # 1980-01-01 00:00: stable bytes, no timestamp


def _local_header(key: bytes, size: int, crc: int) -> bytes:
    fixed = _LOCAL.pack(0x04034B50, 45, 0, 0, 0, _DOS_DATE, crc, 0xFFFFFFFF, 0xFFFFFFFF,
                        len(key), _ZIP64_LOCAL.size)  # fmt: skip
    return fixed + key + _ZIP64_LOCAL.pack(0x0001, 16, size, size)


def _central_header(key: bytes, size: int, crc: int, at: int) -> bytes:
    fixed = _CENTRAL.pack(0x02014B50, 45, 45, 0, 0, 0, _DOS_DATE, crc, 0xFFFFFFFF, 0xFFFFFFFF,
                          len(key), _ZIP64_CENTRAL.size, 0, 0, 0, 0, 0xFFFFFFFF)  # fmt: skip
    return fixed + key + _ZIP64_CENTRAL.pack(0x0001, 24, size, size, at)


def _npy_header(np, rows: int) -> bytes:
    """The .npy version 1.0 header of a (rows,) little-endian float64 array."""
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        buf, {"descr": "<f8", "fortran_order": False, "shape": (rows,)}
    )
    return buf.getvalue()


def _npz_key(name: str) -> str:
    return name.replace("/", "_")

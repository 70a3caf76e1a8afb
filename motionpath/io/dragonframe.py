"""Dragonframe-style raw moves: a plain text file, one line per frame, one column per axis, in
each axis' own units, columns separated by white space and no header.

This is the shape Dragonframe's "Import Raw Move" takes (Dragonframe's manual, "Motion
Control" chapter: a raw move gives every axis' position at every frame, which Dragonframe
then shoots as is) and what the BlenderMoco add-on (github.com/Defaultio/BlenderMoco,
`MoCoExportAddon.py`) writes for it: per frame one row, per axis one number, rotations in
degrees. We write tabs between the columns and 17 significant digits (reads back bit for bit);
the axes' order is the order of the columns chosen for export.
"""

from __future__ import annotations

from typing import TextIO

import numpy as np


def write_raw_move(stream: TextIO, values: np.ndarray) -> None:
    """One line per frame of values (frames, axes): tab-separated numbers, no header."""
    for row in np.asarray(values, dtype=float):
        stream.write("\t".join(repr(float(v)) for v in row) + "\n")

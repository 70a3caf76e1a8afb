"""Units as quantities: the one place a unit's text is read (with `pint`, imported on first use).

A channel's or an axis's `unit:` is any unit pint knows (`deg`, `degrees`, `rad`, `mm`,
`millimetre`, `m`, `in`, `turn`, `rev`, `count`, `percent`, ...), or empty (no unit). Two
spellings of one unit are the same unit (`degrees` is `deg`); units of one kind convert
(`mm` and `m`, `deg` and `rad`); units of different kinds never do.

`unit_factor(a, b)`: how many `b` make one `a`; `parse_quantity("5mm", "m")`: 0.005.
"""

from __future__ import annotations

import difflib
import functools
from typing import Any

from motionpath.errors import InputError

#: Units shown as suggestions when a spelling is not known.
COMMON = ("deg", "degree", "rad", "radian", "turn", "rev", "mm", "cm", "m", "in", "ft", "um",
          "count", "percent", "s", "ms", "Hz")  # fmt: skip


@functools.cache
def _registry() -> Any:
    import pint

    ureg = pint.UnitRegistry()
    ureg.define("rev = revolution")  # what motion-control people write for a turn
    return ureg


@functools.lru_cache(maxsize=256)
def _unit(text: str) -> Any:
    """pint's unit for `text` ("" is dimensionless); InputError when it is not a unit."""
    if text == "":
        return _registry().dimensionless
    import pint

    try:
        q = _registry().Quantity(1.0, text)
    except (pint.errors.UndefinedUnitError, pint.errors.DefinitionSyntaxError, AttributeError,
            TypeError, ValueError, SyntaxError, AssertionError) as exc:  # fmt: skip
        close = difflib.get_close_matches(text, COMMON, n=1, cutoff=0.6)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise InputError(f"unknown unit {text!r}{hint}") from exc
    if q.magnitude != 1.0:  # "2 mm", "1e3 m": a quantity, not a unit
        raise InputError(f"unit {text!r} has a number in it: give the unit alone")
    return q.units


def check_unit(text: str) -> str:
    """`text` if it is a unit (or empty), else InputError naming it (and a close one)."""
    _unit(text)
    return text


def canonical(text: str) -> str:
    """One spelling per unit: `degrees` -> `deg`, `millimetre` -> `mm`, "" -> ""."""
    if text == "":
        return ""
    return f"{_unit(text):~}"


def same_unit(a: str, b: str) -> bool:
    return canonical(a) == canonical(b)


def unit_factor(src: str, dst: str) -> float:
    """How many `dst` make one `src` (`unit_factor("m", "mm")` = 1000); InputError when they
    measure different things (mm and deg), naming both."""
    if same_unit(src, dst):
        return 1.0
    import pint

    try:
        return float(_registry().Quantity(1.0, _unit(src)).to(_unit(dst)).magnitude)
    except pint.errors.DimensionalityError as exc:
        raise InputError(
            f"{src or 'no unit'!r} and {dst or 'no unit'!r} measure different things"
        ) from exc


def parse_quantity(text: str, unit: str) -> float:
    """A number with an optional unit (`5`, `5mm`, `0.5 m`, `90deg`) in `unit`: a bare number is
    in `unit` already."""
    text = text.strip()
    try:
        return float(text)
    except ValueError:
        pass
    import pint

    try:
        q = _registry().Quantity(text)
    except (pint.errors.UndefinedUnitError, pint.errors.DefinitionSyntaxError, AttributeError,
            TypeError, ValueError, SyntaxError, AssertionError) as exc:  # fmt: skip
        raise InputError(f"{text!r} is not a number with a unit (e.g. 5mm, 0.5 m)") from exc
    if isinstance(q, (int, float)):
        return float(q)
    return float(q.magnitude) * unit_factor(f"{q.units}", unit)

"""Words in messages: a count with its noun, for every room that talks to a user."""

from __future__ import annotations


def plural(count: int, noun: str, many: str | None = None) -> str:
    """'1 channel', '2 channels', '0 channels'; `many` where adding an s is wrong ('1 axis',
    '3 axes'). Only the last word of `noun` changes: '1 missed deadline', '2 missed deadlines'."""
    return f"{count} {noun if count == 1 else many or noun + 's'}"

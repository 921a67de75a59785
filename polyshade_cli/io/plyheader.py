"""The header of a PLY file: its format, its elements and their properties (``read_header``).

The header is read as the specification has it, one statement a line: ``ply``, ``format``
(``ascii``, ``binary_little_endian`` or ``binary_big_endian``, and a version), ``element
NAME COUNT``, ``property TYPE NAME``, ``property list COUNT_TYPE TYPE NAME``, ``comment``
and ``obj_info``, up to ``end_header``. Anything else is refused with one line naming the
header line; element counts must be ASCII digits (Python's ``int`` also takes ``١`` and
``1_0``).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import NamedTuple

import numpy as np

from polyshade_cli.errors import InputError

PLY_DTYPES = {"char": np.int8, "uchar": np.uint8, "short": np.int16, "ushort": np.uint16,
              "int": np.int32, "uint": np.uint32, "float": np.float32, "double": np.float64,
              "int8": np.int8, "uint8": np.uint8, "int16": np.int16, "uint16": np.uint16,
              "int32": np.int32, "uint32": np.uint32, "float32": np.float32,
              "float64": np.float64}
FORMATS = ("ascii", "binary_little_endian", "binary_big_endian")
MAX_COUNT_DIGITS = 18  # counts fit in int64


class Property(NamedTuple):
    """One property of an element: ``type`` its PLY type; for a list, ``count`` the PLY type
    of its length (None for a scalar)."""

    name: str
    type: str
    count: str | None = None


class Element(NamedTuple):
    """One element of a PLY header: its name, row count and properties in order."""

    name: str
    count: int
    properties: list[Property]

    def lists(self) -> list[Property]:
        """The list properties."""
        return [p for p in self.properties if p.count is not None]


class Header(NamedTuple):
    """A PLY header: the ``format`` (one of ``FORMATS``), the offset ``body`` of the data,
    the line number ``first_line`` of the first data line and the ``elements``."""

    format: str
    body: int
    first_line: int
    elements: list[Element]


def read_header(path: Path, raw: bytes) -> Header:
    """The header of the PLY file ``raw``.

    Parameters
    ----------
    path : Path
        The file, for the messages.
    raw : bytes
        Its contents.

    Returns
    -------
    Header

    Raises
    ------
    InputError
        Not a PLY file, no ``end_header`` line, no or an unknown format, a statement that
        is not one of the header's, an unknown type, a property before any element, a name
        given twice, or an element count that is not ASCII digits.
    """
    lines = _lines(raw)
    if next(lines, b"").strip() != b"ply":
        raise InputError(f"{path}: cannot read mesh: Not a ply file!")  # the message of before
    fmt = None
    elements: list[Element] = []
    for number, (line, offset) in enumerate(lines, start=2):
        words = line.decode("utf-8", errors="replace").split()
        if words == ["end_header"]:
            if fmt is None:
                raise InputError(f"{path}: cannot read mesh: the header has no format line")
            return Header(fmt, min(offset, len(raw)), number + 1, elements)
        fmt = _statement(path, number, words, elements, fmt)
    raise InputError(f"{path}: cannot read mesh: the header has no end_header line")


def _lines(raw: bytes) -> Iterator:
    """The lines of ``raw`` one by one: the first alone, then each with the offset after it
    (the data is not split: only the header's lines are wanted)."""
    end = raw.find(b"\n")
    yield raw if end < 0 else raw[:end]
    while end >= 0:
        start = end + 1
        end = raw.find(b"\n", start)
        yield (raw[start:], len(raw)) if end < 0 else (raw[start:end], end + 1)


def _statement(path: Path, number: int, words: list[str], elements: list[Element],
               fmt: str | None) -> str | None:
    """Read the header line ``number`` of ``words`` into ``elements``; the format (``fmt``
    or the one the line declares)."""
    where = f"{path}: cannot read mesh: header line {number}"
    if not words or words[0] in ("comment", "obj_info"):
        return fmt
    if words[0] == "format":
        if len(words) != 3 or words[1] not in FORMATS:  # any version: there is only 1.0
            raise InputError(f"{where}: unknown format '{' '.join(words[1:])}'")
        return words[1]
    if words[0] == "element" and len(words) == 3:
        if any(e.name == words[1] for e in elements):
            raise InputError(f"{where}: element '{words[1]}' declared twice")
        elements.append(Element(words[1], _element_count(path, number, words), []))
        return fmt
    if words[0] == "property" and elements:
        prop = _property(where, words)
        if any(p.name == prop.name for p in elements[-1].properties):
            raise InputError(f"{where}: property '{prop.name}' declared twice")
        elements[-1].properties.append(prop)
        return fmt
    if words[0] == "property":
        raise InputError(f"{where}: a property before any element")
    raise InputError(f"{where}: '{' '.join(words)[:40]}' is not a PLY header statement")


def _element_count(path: Path, number: int, words: list[str]) -> int:
    """The count of an ``element`` line's ``words``."""
    if not words[2].isascii() or "_" in words[2]:
        raise InputError(f"{path}: header: element '{words[1]}' count '{words[2]}' is not "
                         "an ASCII number")
    if not words[2].isdigit() or len(words[2]) > MAX_COUNT_DIGITS:
        raise InputError(f"{path}: cannot read mesh: header line {number}: element "
                         f"'{words[1]}' count is not a number of at most {MAX_COUNT_DIGITS} "
                         "digits")
    return int(words[2])


def _property(where: str, words: list[str]) -> Property:
    """The property of a ``property`` line's ``words``."""
    if len(words) == 3 and words[1] in PLY_DTYPES:
        return Property(words[2], words[1])
    if len(words) == 5 and words[1] == "list" and {words[2], words[3]} <= set(PLY_DTYPES):
        if np.dtype(PLY_DTYPES[words[2]]).kind not in "iu":
            raise InputError(f"{where}: a list's count type must be an integer type, not "
                             f"'{words[2]}'")
        return Property(words[4], words[3], words[2])
    raise InputError(f"{where}: '{' '.join(words)[:40]}' is not a property of a known type")


def truncated(path: Path, name: str, declared: int, read: int) -> str:
    """The message for a PLY element ``name`` with ``read`` of its ``declared`` rows."""
    noun = {"vertex": "vertices", "face": "faces"}.get(name, f"'{name}' elements")
    return f"{path}: header declares {declared} {noun}, file has {read}"

"""The rows of an ASCII PLY file, one element row a line, as the specification has them
(``read_ascii_elements``).

Each element is first read with array operations (``_fast_element``, by NumPy's C parser
when its rows are all of one length: every row holding
exactly the values its properties and list counts make, ASCII numbers all); at the first
sign of a problem, or for an element of several lists, it is walked row by row
(``_walked_element``), which names the line of the problem: a list count that is not a
count, extra or missing values on a row, a word that is not an ASCII number (Python's
``float`` also takes ``١`` and ``1_0``). A last row too short for its count is the file
cut off there. Values must then be of their declared type (``as_declared``).
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np

from polyshade_cli.errors import InputError
from polyshade_cli.io.plyheader import PLY_DTYPES, Element, Header, Property, truncated
from polyshade_cli.io.text import read_rows

INDEX_NAMES = ("vertex_indices", "vertex_index")


class ElementData(NamedTuple):
    """The values of one element, by property name.

    Attributes
    ----------
    columns : dict of str to (N,) array
        The scalar properties, of their declared types.
    lists : dict of str to ((C,) array, (N,) int64)
        The list properties: all values, row after row, of their declared type, and each
        row's list length.
    """

    columns: dict[str, np.ndarray]
    lists: dict[str, tuple[np.ndarray, np.ndarray]]


def read_ascii_elements(path: Path, raw: bytes, header: Header) -> dict[str, ElementData]:
    """The elements of the ASCII PLY file ``raw`` of ``header``.

    Raises
    ------
    InputError
        A row that contradicts the header (naming its line), fewer rows than the header
        declares, or values not of their declared type (the face indices checked first).
    """
    # surrogateescape: a byte that is not UTF-8 stays one character, refused as a number
    text = str(memoryview(raw)[header.body:], "utf-8", "surrogateescape")  # not copied first
    plain = text.isascii() and "_" not in text  # numbers NumPy's parser reads as the spec
    lines = text.split("\n")
    while lines and not lines[-1].strip():
        lines.pop()  # the blank end of the file
    row = 0
    found: dict[str, tuple[Element, list[np.ndarray], list[np.ndarray | None]]] = {}
    for element in header.elements:
        read = _fast_element(lines, row, element, plain)
        if read is None:
            read, row = _walked_element(path, lines, row, header.first_line, element)
        else:
            row += element.count
        found[element.name] = (element, *read)
    ordered = sorted(found.values(), key=lambda item: item[0].name != "face")
    checked = {e.name: _typed(path, e, values, sizes) for e, values, sizes in ordered}
    return {e.name: checked[e.name] for e in header.elements}


def _typed(path: Path, element: Element, values: list[np.ndarray],
           sizes: list[np.ndarray | None]) -> ElementData:
    """The element's float64 ``values`` (one array per property) cast to their declared
    types (``as_declared``), with the lists' ``sizes``."""
    columns, lists = {}, {}
    for prop, column, size in zip(element.properties, values, sizes, strict=True):
        cast = as_declared(path, column, prop.type, value_name(element.name, prop.name))
        if size is None:
            columns[prop.name] = cast
        else:
            lists[prop.name] = (cast, size)
    return ElementData(columns, lists)


def value_name(element: str, name: str) -> str:
    """How messages name the values of property ``name`` of ``element``."""
    return "face index" if element == "face" and name in INDEX_NAMES else f"{element} {name}"


def as_declared(path: Path, values: np.ndarray, declared: str, what: str) -> np.ndarray:
    """``values`` (any shape) cast to their declared PLY type, as a binary file would hold
    them: floats rounded to float32 (overflowing to inf, refused later) and integers that
    must be whole and within the type's range (else an InputError counting them)."""
    dtype = np.dtype(PLY_DTYPES[declared])
    if dtype.kind == "f":
        with np.errstate(over="ignore"):
            return values.astype(dtype)
    info = np.iinfo(dtype)
    bad = (values < info.min) | (values > info.max)
    if values.dtype.kind == "f":
        bad |= ~np.isfinite(values) | (values != np.round(values))
    if bad.any():
        raise InputError(f"{path}: {int(bad.sum())} values of {what} are not {declared} "
                         f"integers (e.g. {values[bad].flat[0].item():g})")
    return values.astype(dtype)


# --- the fast path ------------------------------------------------------------------------


def _fast_element(lines: list[str], row: int, element: Element, plain: bool
                  ) -> tuple[list[np.ndarray], list[np.ndarray | None]] | None:
    """The values (float64 or int64, one array per property) and list sizes (None for
    scalars) of ``element`` in ``lines[row:]``, or None unless its rows hold exactly their values
    (at most one list); ``plain``: the data is ASCII without underscores."""
    rows = lines[row:row + element.count]
    at = [k for k, p in enumerate(element.properties) if p.count is not None]
    if len(rows) < element.count or len(at) > 1:
        return None
    if not rows:
        return ([np.zeros(0)] * len(element.properties),
                [None if p.count is None else np.zeros(0, np.int64)
                 for p in element.properties])
    split = at[0] if at else None
    uniform = _uniform_columns(rows, element.properties, split) if plain else None
    return uniform if uniform is not None else _columns(rows, element.properties, split)


def _uniform_columns(rows: list[str], props: list[Property], at: int | None
                     ) -> tuple[list[np.ndarray], list[np.ndarray | None]] | None:
    """``_fast_element`` of rows that all hold as many numbers (all triangles, say) by NumPy's
    C parser: None unless every list has the first row's length."""
    integers = all(np.dtype(PLY_DTYPES[p.type]).kind in "iu" for p in props)
    table = read_rows(rows, np.int64, comments=None) if integers else None  # twice as fast
    if table is None:
        table = read_rows(rows, np.float64, comments=None)
    if table is None or table.shape[0] != len(rows) or (at is not None and table.shape[1] <= at):
        return None
    k = 0
    if at is not None:
        k = table[0, at]
        top = np.iinfo(PLY_DTYPES[props[at].count]).max
        if not (0 <= k <= top and k == np.floor(k)) or (table[:, at] != k).any():
            return None
        k = int(k)
    if table.shape[1] != len(props) + k:
        return None
    columns: list[np.ndarray] = []
    for i in range(len(props)):
        if i == at:
            columns.append(table[:, at + 1:at + 1 + k].reshape(-1))
        else:
            columns.append(table[:, i + (k if at is not None and i > at else 0)])
    sizes = [np.full(len(rows), k, np.int64) if i == at else None for i in range(len(props))]
    return columns, sizes


def _columns(rows: list[str], props: list[Property], at: int | None
             ) -> tuple[list[np.ndarray], list[np.ndarray | None]] | None:
    """``_fast_element`` of the non-empty ``rows`` whose list (if any) is property ``at``."""
    joined = "\n".join(rows) + "\n"
    if not joined.isascii() or "_" in joined:
        return None
    text = joined.encode("ascii")
    try:
        values = np.array(text.split(), dtype=np.float64)
    except ValueError:
        return None
    per_row = _tokens_per_row(text, len(rows))
    first = np.cumsum(per_row) - per_row
    if (per_row == 0).any() or (at is not None and (per_row <= at).any()):
        return None
    counts = np.zeros(len(rows), np.int64)
    if at is not None:
        raw_counts = values[first + at]
        top = np.iinfo(PLY_DTYPES[props[at].count]).max
        if not ((raw_counts >= 0) & (raw_counts <= top)
                & (raw_counts == np.floor(raw_counts))).all():
            return None
        counts = raw_counts.astype(np.int64)
    if (per_row != len(props) + counts).any():
        return None
    columns: list[np.ndarray] = []
    for k in range(len(props)):
        if k == at:
            starts = np.repeat(first + at + 1 - np.cumsum(counts) + counts, counts)
            columns.append(values[starts + np.arange(counts.sum())])
        else:
            columns.append(values[first + k + (counts if at is not None and k > at else 0)])
    return columns, [counts if k == at else None for k in range(len(props))]


def _tokens_per_row(text: bytes, n: int) -> np.ndarray:
    """The number of words (n,) on each of the ``n`` lines of ``text`` (ending in a
    newline)."""
    data = np.frombuffer(text, dtype=np.uint8)
    space = np.isin(data, np.frombuffer(b" \t\r\n\v\f", dtype=np.uint8))
    starts = np.flatnonzero(~space & np.concatenate([[True], space[:-1]]))
    newlines = np.flatnonzero(data == ord("\n"))
    return np.bincount(np.searchsorted(newlines, starts), minlength=n)[:n]


# --- row by row ---------------------------------------------------------------------------


def _walked_element(path: Path, lines: list[str], row: int, first_line: int,
                    element: Element
                    ) -> tuple[tuple[list[np.ndarray], list[np.ndarray | None]], int]:
    """``_fast_element`` row by row from ``lines[row]`` (blank lines skipped), and the row
    after the element; an InputError naming the first row that contradicts the header, or
    for fewer rows than it declares."""
    props = element.properties
    columns: list[list[float]] = [[] for _ in props]
    sizes: list[list[int]] = [[] for _ in props]
    taken = 0
    while taken < element.count and row < len(lines):
        tokens = lines[row].split()
        row += 1
        if not tokens:
            continue
        line = first_line + row - 1
        wanted = _split_row(path, line, f"{element.name} {taken}", tokens, props, columns,
                            sizes)
        if wanted > len(tokens) and row == len(lines):
            break  # the file ends in this row
        if wanted != len(tokens):
            raise InputError(f"{path}: line {line}: {element.name} {taken} has "
                             f"{len(tokens)} values, its properties and list counts "
                             f"make {wanted}")
        taken += 1
    if taken < element.count:
        raise InputError(truncated(path, element.name, element.count, taken))
    values = [np.array(c, dtype=np.float64) for c in columns]
    return (values, [None if p.count is None else np.array(s, dtype=np.int64)
                     for p, s in zip(props, sizes, strict=True)]), row


def _split_row(path: Path, line: int, what: str, tokens: list[str], props: list[Property],
               columns: list[list[float]], sizes: list[list[int]]) -> int:
    """Append the values of one row ``tokens`` to the property ``columns`` (and its list
    lengths to ``sizes``): the number of values the properties and the row's list counts
    make (an InputError for a word that is not an ASCII number or a list count that is not
    a count)."""
    numbers = [_number(path, line, word) for word in tokens]
    at = 0
    for prop, column, size in zip(props, columns, sizes, strict=True):
        if prop.count is None:
            column.extend(numbers[at:at + 1])
            at += 1
            continue
        if at >= len(tokens):
            return at + 1
        count = _list_count(path, line, what, tokens[at], numbers[at], prop.count)
        column.extend(numbers[at + 1:at + 1 + count])
        size.append(len(numbers[at + 1:at + 1 + count]))
        at += 1 + count
    return at


def _number(path: Path, line: int, word: str) -> float:
    """The ASCII number ``word`` of the data line ``line``."""
    if word.isascii() and "_" not in word:
        try:
            return float(word)
        except ValueError:
            pass
    shown = word.encode("utf-8", "surrogateescape").decode("utf-8", "replace")
    raise InputError(f"{path}: line {line}: '{shown}' is not an ASCII number")


def _list_count(path: Path, line: int, what: str, token: str, value: float,
                count_type: str) -> int:
    """The list count ``value`` (``token``) of a row, which must be a whole number of the
    list's integer ``count_type``."""
    top = np.iinfo(PLY_DTYPES[count_type]).max
    if not (np.isfinite(value) and value == int(value) and 0 <= value <= top):
        raise InputError(f"{path}: line {line}: {what}: list count {token} is not "
                         f"a {count_type} count")
    return int(value)

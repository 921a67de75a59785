"""The rows of a binary PLY file, either byte order (``read_binary_elements``).

An element of scalars is one structured array over the file's bytes. An element with a
list is located row by row without a Python loop where it can be: runs of rows of one list
length are strided views (all their counts compared at once); after a short run, the next
rows are walked one by one. Lists of mixed lengths (triangles, quads and polygons; triangle
strips) are read so, as are the scalars around them. An element of several lists is walked.
Data shorter than the header declares is refused as the ASCII reader refuses it, naming the
rows read; bytes after the last element are refused too.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np

from polyshade_cli.errors import InputError
from polyshade_cli.io.plyascii import ElementData
from polyshade_cli.io.plyheader import PLY_DTYPES, Element, Header, truncated

ORDERS = {"binary_little_endian": "<", "binary_big_endian": ">"}
SHORT_RUN = 16  # rows: a run shorter than this is walked instead


class _Layout(NamedTuple):
    """One row of an element of scalars and one list: the bytes of the scalars before the
    list, the list's count and value dtypes, the bytes of the scalars after it."""

    before: int
    count: np.dtype
    index: np.dtype
    after: int


def read_binary_elements(path: Path, raw: bytes, header: Header) -> dict[str, ElementData]:
    """The elements of the binary PLY file ``raw`` of ``header``.

    Raises
    ------
    InputError
        Fewer complete rows than the header declares, a negative list count, or bytes
        after the last element.
    """
    order = ORDERS[header.format]
    found: dict[str, ElementData] = {}
    at = header.body
    for element in header.elements:
        found[element.name], at = _element(path, raw, at, element, order)
    if at != len(raw):
        raise InputError(f"{path}: {len(raw) - at} bytes after the data the header "
                         "declares")
    return found


def _dtype(ply_type: str, order: str) -> np.dtype:
    """The NumPy dtype of a PLY type in byte ``order``."""
    return np.dtype(PLY_DTYPES[ply_type]).newbyteorder(order)


def _element(path: Path, raw: bytes, at: int, element: Element, order: str
             ) -> tuple[ElementData, int]:
    """The rows of ``element`` from offset ``at``, and the offset after them."""
    lists = element.lists()
    if not lists:
        row = np.dtype([(p.name, _dtype(p.type, order)) for p in element.properties])
        fit = (len(raw) - at) // row.itemsize if row.itemsize else element.count
        if fit < element.count:
            raise InputError(truncated(path, element.name, element.count, fit))
        data = np.frombuffer(raw, row, element.count, at)
        return (ElementData({n: data[n] for n in row.names}, {}),
                at + row.itemsize * element.count)
    if len(lists) > 1:
        return _walked_element(path, raw, at, element, order)
    return _list_element(path, raw, at, element, order)


def _list_element(path: Path, raw: bytes, at: int, element: Element, order: str
                  ) -> tuple[ElementData, int]:
    """``_element`` of an element of one list and scalars around it."""
    split = next(k for k, p in enumerate(element.properties) if p.count is not None)
    before = np.dtype([(p.name, _dtype(p.type, order)) for p in element.properties[:split]])
    after = np.dtype([(p.name, _dtype(p.type, order))
                      for p in element.properties[split + 1:]])
    prop = element.properties[split]
    layout = _Layout(before.itemsize, _dtype(prop.count, order), _dtype(prop.type, order),
                     after.itemsize)
    blocks, sizes, starts, end = _list_rows(path, raw, at, element, layout)
    values = (np.concatenate([b.reshape(-1) for b in blocks]) if blocks
              else np.zeros(0, layout.index))
    columns = _gathered(raw, starts, before)
    if after.itemsize:
        ends = starts + before.itemsize + layout.count.itemsize + sizes * layout.index.itemsize
        columns |= _gathered(raw, ends, after)
    return ElementData(columns, {prop.name: (values, sizes)}), end


def _gathered(raw: bytes, starts: np.ndarray, row: np.dtype) -> dict[str, np.ndarray]:
    """The scalar columns of ``row`` at the offsets ``starts`` (N,) of ``raw``."""
    if not row.names:
        return {}
    data = np.frombuffer(raw, np.uint8)
    picked = data[starts[:, None] + np.arange(row.itemsize)]
    records = np.ascontiguousarray(picked).view(row).reshape(-1)
    return {n: records[n] for n in row.names}


def _list_rows(path: Path, raw: bytes, at: int, element: Element, layout: _Layout
               ) -> tuple[list[np.ndarray], np.ndarray, np.ndarray, int]:
    """The lists of the element's rows from offset ``at``: their values in blocks (views of
    the index type: (R, k) runs and (k,) single rows), their lengths (N,), the rows' start
    offsets (N,) and the offset after the element."""
    blocks: list[np.ndarray] = []
    sizes: list[np.ndarray] = []
    starts: list[np.ndarray] = []
    done, window, n = 0, element.count, element.count  # one list length: one comparison
    while done < n:
        values, stride = _uniform_run(raw, at, min(n - done, window), layout)
        if len(values) < SHORT_RUN:
            walked, lengths, offsets, end = _walk_rows(raw, at, min(n - done, SHORT_RUN),
                                                       layout)
            blocks.extend(walked)
            sizes.append(lengths)
            starts.append(offsets)
            done += len(walked)
            if end is None:  # a negative count, or the data ends in this row
                raise InputError(truncated(path, element.name, element.count, done))
            at = end
            continue
        window = window * 2 if len(values) == window else 4096
        blocks.append(values)
        sizes.append(np.full(len(values), values.shape[1], dtype=np.int64))
        starts.append(at + stride * np.arange(len(values), dtype=np.int64))
        at += stride * len(values)
        done += len(values)
    return blocks, _joined(sizes), _joined(starts), at


def _joined(parts: list[np.ndarray]) -> np.ndarray:
    """The int64 arrays ``parts`` end to end."""
    return np.concatenate(parts) if parts else np.zeros(0, np.int64)


def _uniform_run(raw: bytes, at: int, n: int, layout: _Layout) -> tuple[np.ndarray, int]:
    """The leading rows (R, k) from offset ``at`` (at most ``n``) whose list length is the
    first row's, k, and their stride; no rows if not even that one fits."""
    head = at + layout.before
    if head + layout.count.itemsize > len(raw):
        return np.zeros((0, 0), layout.index), 0
    k = int(np.frombuffer(raw, layout.count, 1, head)[0])
    stride = layout.before + layout.count.itemsize + k * layout.index.itemsize + layout.after
    fit = min(n, (len(raw) - at) // stride) if k >= 0 else 0
    if fit < 1:
        return np.zeros((0, 0), layout.index), stride
    counts = np.ndarray((fit,), layout.count, raw, head, (stride,))
    differ = np.flatnonzero(counts != k)
    rows = int(differ[0]) if len(differ) else fit
    values = np.ndarray((rows, k), layout.index, raw, head + layout.count.itemsize,
                        (stride, layout.index.itemsize))
    return values, stride


def _walk_rows(raw: bytes, at: int, n: int, layout: _Layout
               ) -> tuple[list[np.ndarray], np.ndarray, np.ndarray, int | None]:
    """Up to ``n`` rows from offset ``at`` one by one: their lists, lengths, start offsets
    and the offset after them (None if a row does not fit or has a negative count: the rows
    before it are returned)."""
    values, offsets = [], []
    end: int | None = at
    for _ in range(n):
        head = at + layout.before
        if head + layout.count.itemsize > len(raw):
            end = None
            break
        k = int(np.frombuffer(raw, layout.count, 1, head)[0])
        start = head + layout.count.itemsize
        after = start + k * layout.index.itemsize + layout.after
        if k < 0 or after > len(raw):
            end = None
            break
        values.append(np.frombuffer(raw, layout.index, k, start))
        offsets.append(at)
        at = end = after
    lengths = np.array([len(v) for v in values], dtype=np.int64)
    return values, lengths, np.array(offsets, dtype=np.int64), end


def _walked_element(path: Path, raw: bytes, at: int, element: Element, order: str
                    ) -> tuple[ElementData, int]:
    """``_element`` of an element of several lists, row by row."""
    columns: dict[str, list] = {p.name: [] for p in element.properties}
    sizes: dict[str, list[int]] = {p.name: [] for p in element.properties}
    for row in range(element.count):
        for prop in element.properties:
            dtype = _dtype(prop.type, order)
            k = 1
            if prop.count is not None:
                count = _dtype(prop.count, order)
                if at + count.itemsize > len(raw):
                    raise InputError(truncated(path, element.name, element.count, row))
                k = int(np.frombuffer(raw, count, 1, at)[0])
                at += count.itemsize
                sizes[prop.name].append(k)
            if k < 0 or at + k * dtype.itemsize > len(raw):
                raise InputError(truncated(path, element.name, element.count, row))
            columns[prop.name].append(np.frombuffer(raw, dtype, k, at))
            at += k * dtype.itemsize
    scalars, lists = {}, {}
    for prop in element.properties:
        parts = columns[prop.name]
        joined = np.concatenate(parts) if parts else np.zeros(0, _dtype(prop.type, order))
        if prop.count is None:
            scalars[prop.name] = joined
        else:
            lists[prop.name] = (joined, np.array(sizes[prop.name], dtype=np.int64))
    return ElementData(scalars, lists), at

"""The structure of an OFF file, checked before trimesh reads it (``check_off``).

trimesh's OFF reader takes the counts line at its word and reads that many rows: a file with
fewer face rows than its header declares loads with fewer faces, a face row's count only
selects how many of its numbers are read, and rows after the faces (or NUL bytes) are
ignored. ``check_off`` refuses those files with one line; what it passes, trimesh reads as
before (and refuses what it cannot read).

The text is split as trimesh splits it: ``#`` starts a comment, blank lines are skipped,
the rows start after the first ``OFF`` (so ``COFF``, ``NOFF`` and the like are read too, and
the counts may follow the keyword on its line). A vertex row is the numbers its keyword's
prefix gives (Geomview's ``[ST][C][N]OFF``): x y z, then a normal (``N``: 3), a colour
(``C``: RGB or RGBA, 3 or 4) and texture coordinates (``ST``: 2); trimesh reads the first
three, and a 4-dimensional (``4OFF``) or ``nOFF`` file, which it would misread, is refused.
A face row is its vertex count ``n`` >= 3, ``n`` indices and an optional colour of 1 (a
colour map index), 3 or 4 numbers.
"""

from __future__ import annotations

import re
from pathlib import Path

from polyshade_cli.errors import InputError

KEYWORD = re.compile("(COFF|OFF)")  # trimesh's split, the first occurrence in the text
INTEGER = re.compile(r"[+-]?[0-9]{1,18}")  # within int64 (and int()'s digit limit)
COLOUR_WORDS = (0, 1, 3, 4)  # after a face's indices: none, a colour map index, RGB, RGBA
PREFIX = re.compile("(ST)?(C)?(N)?")  # the keyword's prefixes whose vertex rows are read
PREFIX_LETTERS = re.compile("[A-Za-z0-9]*$")  # a prefix is what the keyword's word begins with


def check_off(path: Path, raw: bytes) -> None:
    """Refuse an OFF file whose rows contradict its counts line.

    Parameters
    ----------
    path : Path
        The file, for messages.
    raw : bytes
        Its contents.

    Raises
    ------
    InputError
        NUL bytes; a counts line of other than 2 or 3 integers; fewer vertex or face rows
        than it declares; a face row whose count is below 3, is not an integer or disagrees
        with the numbers after it; rows after the last face. Files without the ``OFF``
        keyword or a counts line are left to trimesh, which refuses them.
    """
    if b"\0" in raw:
        raise InputError(f"{path}: binary data (NUL bytes), not a text OFF file")
    found = _rows(raw.decode("latin-1"))
    if found is None or not found[1]:
        return
    keyword, ((line, words), *body) = found
    counts = _counts(path, line, words)
    if counts is None:
        return
    vertices, faces = counts
    if len(body) < vertices + faces:  # rows are not typed: which ones are missing is unsaid
        raise InputError(f"{path}: header declares {vertices} vertices and {faces} faces "
                         f"({vertices + faces} rows), file has {len(body)} rows")
    sizes, shown = _vertex_sizes(path, keyword)
    for line, words in body[:vertices]:
        if len(words) not in sizes:
            raise InputError(f"{path}: line {line}: vertex row of {len(words)} numbers, "
                             f"expected {shown}")
    for row in body[vertices:vertices + faces]:
        _check_face(path, *row)
    if len(body) > vertices + faces:
        raise InputError(f"{path}: line {body[vertices + faces][0]}: more rows than the header "
                         f"declares ({vertices} vertices and {faces} faces)")


def _rows(text: str) -> tuple[str, list[tuple[int, list[str]]]] | None:
    """The keyword (``OFF``, ``COFF``, ``NOFF``... with its prefix) of the OFF ``text`` and
    the rows after it: (1-based line number, words) of each line that holds anything but a
    comment; None without the keyword."""
    rows: list[tuple[int, list[str]]] = []
    keyword = None
    for number, line in enumerate(text.splitlines(), start=1):
        content = line.partition("#")[0]
        if keyword is None:
            match = KEYWORD.search(content)
            if match is None:
                continue
            prefix = PREFIX_LETTERS.search(content[:match.start()]).group()
            keyword, content = prefix + match.group(), content[match.end():]
        words = content.split()
        if words:
            rows.append((number, words))
    return None if keyword is None else (keyword, rows)


def _vertex_sizes(path: Path, keyword: str) -> tuple[tuple[int, ...], str]:
    """How many numbers a vertex row of a file of ``keyword`` holds, and what they are (for
    messages); an ``InputError`` for the keywords trimesh would misread (``4OFF``,
    ``nOFF``)."""
    prefixes = PREFIX.fullmatch(keyword[:-3])
    if prefixes is None:
        raise InputError(f"{path}: {keyword[:40]!r}: only OFF files of 3 dimensions are read "
                         "(OFF, with prefixes ST, C and N)")
    texture, colour, normal = (bool(group) for group in prefixes.groups())
    parts = ["x y z", *["a normal"] * normal, *["a colour of 3 or 4"] * colour,
             *["s t"] * texture]
    base = 3 + 3 * normal + 2 * texture
    sizes = (base + 3, base + 4) if colour else (base,)
    return sizes, f"{' or '.join(map(str, sizes))} ({keyword}: {', '.join(parts)})"


def _counts(path: Path, line: int, words: list[str]) -> tuple[int, int] | None:
    """The vertex and face counts of the counts line ``words`` (its number ``line``); None
    if they are not integers (trimesh refuses that); more than 3 numbers are refused."""
    if len(words) < 2 or not all(INTEGER.fullmatch(w) for w in words):
        return None
    if len(words) > 3:
        raise InputError(f"{path}: line {line}: the counts line has {len(words)} numbers "
                         "(expected vertices, faces and edges)")
    vertices, faces = int(words[0]), int(words[1])
    return (vertices, faces) if vertices >= 0 and faces >= 0 else None


def _check_face(path: Path, line: int, words: list[str]) -> None:
    """Refuse the face row ``words`` (line ``line``) unless it is a count n >= 3, n integer
    indices and a colour of ``COLOUR_WORDS`` numbers."""
    if not INTEGER.fullmatch(words[0]) or int(words[0]) < 3:
        raise InputError(f"{path}: line {line}: a face row starts with its vertex count, at "
                         f"least 3 (not {_shown(words[0])})")
    n, given = int(words[0]), len(words) - 1
    if given < n:
        raise InputError(f"{path}: line {line}: face of {n} vertices lists {given} indices")
    if given - n not in COLOUR_WORDS:
        raise InputError(f"{path}: line {line}: face of {n} vertices has {given - n} numbers "
                         "after its indices (a colour is 1, 3 or 4)")
    bad = next((w for w in words[1:n + 1] if not INTEGER.fullmatch(w)), None)
    if bad is not None:
        raise InputError(f"{path}: line {line}: bad vertex index {_shown(bad)} in a face row")


def _shown(word: str) -> str:
    """``word`` quoted for a message, its middle cut out when it is long."""
    return repr(word if len(word) <= 24 else f"{word[:10]}...{word[-10:]}")

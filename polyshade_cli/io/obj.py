"""Wavefront OBJ, read into a ``MeshData`` (its MTL material libraries by ``mtl``).

Our own reader rather than trimesh's, for what a renderer needs from the format: polygons
triangulated by ``polygons.triangulate_polygons`` (trimesh fans them, which is wrong for
concave ones), relative (negative) indices, ``vn`` normals per corner, the diffuse colour
``Kd`` of ``usemtl`` materials as vertex colours, their ``Ka``, ``Ks`` and ``Ns`` as each
face's material (``MeshData.face_materials``), and one-line errors that give the line. A
missing material library or texture is a warning, not a failure; textures and the other MTL
statements are not used.

A vertex of the result is a distinct (position, normal, material) triple of the face
corners, so positions that are not used by a face are dropped.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from polyshade_cli.errors import InputError
from polyshade_cli.io.color import srgb_decode
from polyshade_cli.io.meshdata import FileMaterial, MeshData
from polyshade_cli.io.mtl import material_terms
from polyshade_cli.io.polygons import polygon_of_triangles, triangulate_polygons
from polyshade_cli.io.text import is_ascii_number, read_rows

NO_INDEX = np.iinfo(np.int64).min  # an empty slot, as in "f 1//3"


V, VN, VT, F, OTHER, SKIP = range(6)
KINDS = {"v ": V, "vn": VN, "vt": VT, "f ": F}



def _join_continued_lines(text: str) -> str:
    """``text`` with each line ending in a backslash joined to the next one; the joined
    statement keeps its first line's number (empty lines take the places of the others)."""
    out: list[str] = []
    pending: list[str] = []
    for line in text.split("\n"):
        if line.endswith("\\"):
            pending.append(line[:-1])
            continue
        out.append(" ".join([*pending, line]))
        out.extend([""] * len(pending))
        pending = []
    if pending:
        out.append(" ".join(pending))
        out.extend([""] * (len(pending) - 1))
    return "\n".join(out)


def _classify(text: str) -> np.ndarray:
    """The kind (L,) int8 of each of the L ``\\n``-separated lines of ``text``, from its first
    two bytes: ``V``, ``VN``, ``VT``, ``F``, ``SKIP`` (empty or a comment) or ``OTHER``
    (anything else, read word by word)."""
    b = np.frombuffer(text.encode("utf-8") + b"\n\n", dtype=np.uint8)
    starts = np.concatenate([[0], np.flatnonzero(b[:-2] == ord("\n")) + 1])
    c0, c1 = b[starts], b[starts + 1]
    blank = (c1 == ord(" ")) | (c1 == ord("\t"))
    kinds = np.full(len(starts), OTHER, dtype=np.int8)
    kinds[(c0 == ord("v")) & blank] = V
    kinds[(c0 == ord("v")) & (c1 == ord("n"))] = VN
    kinds[(c0 == ord("v")) & (c1 == ord("t"))] = VT
    kinds[(c0 == ord("f")) & blank] = F
    kinds[(c0 == ord("#")) | (c0 == ord("\n"))] = SKIP
    return kinds


def read_obj(path: Path, raw: bytes) -> MeshData:
    """Parse OBJ bytes ``raw`` read from ``path``.

    Parameters
    ----------
    path : Path
        The file, for messages and to find its material libraries.
    raw : bytes
        Its contents.

    Returns
    -------
    MeshData
        ``normals`` zero where a corner has no ``vn`` (None if none has); ``colors`` from
        MTL ``Kd`` (white where a face has no material; None if no material has a colour)
        times the ``v`` statements' colours, ``color_sources`` saying which;
        ``warnings`` about the material libraries. No faces give an empty mesh.

    Raises
    ------
    InputError
        Binary data, a malformed statement (with its line number), an index of 0 or out of
        range (positions, texture coordinates and normals alike), a number not spelled in
        ASCII (``1_0``, other scripts' digits).
    """
    text = _decoded(path, raw)
    lines, kinds = text.split("\n"), _classify(text)
    libraries, materials, switches = _read_statements(lines, kinds)
    at = {k: np.flatnonzero(kinds == k) for k in (V, VN, VT, F)}
    v = _coordinates(path, lines, at[V], 1, "a vertex needs 3 coordinates")
    vn = _coordinates(path, lines, at[VN], 2, "a normal needs 3 components")
    if not len(at[F]):
        return MeshData(path=path, vertices=np.zeros((0, 3)),
                        faces=np.zeros((0, 3), dtype=np.int64), normals=None, colors=None)
    *raw_indices, sizes = _face_corner_indices(path, lines, at[F])
    corner_line = np.repeat(at[F], sizes)
    corner_v, corner_vn = _corner_indices(path, raw_indices, corner_line,
                                          (at[V], at[VT], at[VN]))
    warnings: list[str] = []
    sources: list[Path] = []
    kd, terms, read = material_terms(path, libraries, materials, warnings, sources)
    use_colors = any(name in kd for name in materials)
    has_normals = bool((corner_vn >= 0).any())
    corner_mtl = (_corner_materials(switches, corner_line) if use_colors or terms
                  else np.zeros_like(corner_v))
    file_materials = tuple(FileMaterial(name, terms.get(name, {}), kd.get(name))
                           for name in materials)
    face_materials = None
    if terms:  # a face's material is its polygon's first corner's
        first_corner = np.cumsum(sizes) - sizes
        face_materials = np.repeat(corner_mtl[first_corner], sizes - 2)
    unique, inverse = _distinct_triples(corner_v, np.maximum(corner_vn + 1, 0) * has_normals,
                                        corner_mtl + 1)
    vertices = v[unique[:, 0]]
    colors = _material_rows(kd, materials, unique[:, 2]) if use_colors else None
    vertex_colors = _vertex_colors(path, lines, at[V], warnings)
    if vertex_colors is not None:
        own = vertex_colors[unique[:, 0]]
        colors = own if colors is None else colors * own
    return MeshData(
        path=path, vertices=vertices, faces=triangulate_polygons(vertices, inverse, sizes),
        normals=_normal_rows(vn, unique[:, 1]) if has_normals else None,
        colors=colors,
        color_sources=(("vertex",) if vertex_colors is not None else ())
        + (("mtl_kd",) if use_colors else ()),
        polygons=polygon_of_triangles(sizes), face_materials=face_materials,
        materials=file_materials,
        warnings=tuple(warnings), sources=tuple(dict.fromkeys(sources)),
        libraries=tuple(dict.fromkeys(read)))


def _decoded(path: Path, raw: bytes) -> str:
    """The text of OBJ bytes ``raw``: UTF-8 (else Latin-1) without a byte order mark, lines
    ended by ``\\n`` alone, continued lines joined; binary data is refused."""
    if b"\0" in raw:
        raise InputError(f"{path}: binary data, not a text OBJ file")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")  # names in comments and groups may be in any code page
    text = text.removeprefix("\ufeff").replace("\r\n", "\n").replace("\r", "\n")
    return _join_continued_lines(text) if "\\\n" in text else text


def _read_statements(lines: list[str], kinds: np.ndarray
                     ) -> tuple[list[str], dict[str, int], list[tuple[int, int]]]:
    """Read the ``OTHER`` lines: those that are ``v``, ``vn``, ``vt`` or ``f`` after all
    (indented, or a tab after the keyword) get their kind in ``kinds`` (L,) and their words
    rejoined in ``lines`` (L,), in place; ``usemtl`` and ``mtllib`` are collected.

    Returns
    -------
    libraries : list of str
        The material library names, in order.
    materials : dict of str to int
        Each material used, numbered in order of first use.
    switches : list of (int, int)
        The line index and material number of each ``usemtl``.
    """
    libraries: list[str] = []
    materials: dict[str, int] = {}
    switches: list[tuple[int, int]] = []
    for i in np.flatnonzero(kinds == OTHER).tolist():
        words = _uncommented(lines[i]).split()
        if not words:
            continue
        if words[0] in ("v", "vn", "vt", "f"):
            kinds[i], lines[i] = KINDS[(words[0] + " ")[:2]], " ".join(words)
        elif words[0] == "usemtl":
            switches.append((i, materials.setdefault(" ".join(words[1:]), len(materials))))
        elif words[0] == "mtllib":
            libraries.extend(words[1:])
    return libraries, materials, switches


def _corner_materials(switches: list[tuple[int, int]], corner_line: np.ndarray
                      ) -> np.ndarray:
    """The material (C,) int64 of the last ``usemtl`` of ``switches`` before each corner's
    line ``corner_line`` (C,); -1 before the first one."""
    lines_at, ids = (np.array(x, dtype=np.int64) for x in zip(*switches, strict=True))
    before = np.searchsorted(lines_at, corner_line)
    return np.where(before > 0, ids[np.maximum(before - 1, 0)], -1)


def _vertex_colors(path: Path, lines: list[str], at: np.ndarray, warnings: list[str]
                   ) -> np.ndarray | None:
    """The linear colours (N, 3) float32 of the ``v x y z r g b`` lines ``at`` (N,): the
    extension MeshLab and others write, sRGB-encoded values in [0, 1] (PLY's 8-bit colours
    scaled), decoded as PLY's are; None when the first ``v`` line has no colour (3 numbers,
    or 4: x y z w). Colours on some lines only, numbers that are not colours (5, or more
    than 6), colours that are not numbers or lie outside [0, 1] are a warning and
    ignored."""
    numbers = len(_uncommented(lines[at[0]]).split()) - 1 if len(at) else 3
    if numbers in (3, 4):
        return None
    if numbers != 6:
        warnings.append(f"{path}: v lines of {numbers} numbers (neither x y z [w] nor "
                        "x y z r g b): the numbers after x y z are ignored")
        return None
    words, counts = _words(lines, at, 1)
    if not (counts == 6).all():
        warnings.append(f"{path}: vertex colours (v x y z r g b) on some vertices only; "
                        "ignored")
        return None
    colours = words.reshape(-1, 6)[:, 3:].reshape(-1)
    try:
        if _unplain(colours) is not None:
            raise ValueError
        rgb = colours.astype(np.float64).reshape(-1, 3)
    except ValueError:
        warnings.append(f"{path}: vertex colours (v x y z r g b) that are not numbers; "
                        "ignored")
        return None
    if not ((rgb >= 0.0) & (rgb <= 1.0)).all():
        warnings.append(f"{path}: vertex colours outside [0, 1]; ignored")
        return None
    return srgb_decode(rgb)


def _normal_rows(vn: np.ndarray, index: np.ndarray) -> np.ndarray:
    """The normals (U, 3) float64 of the result's vertices: rows of ``vn`` (N, 3) by
    ``index`` (U,), 1-based, zero rows where it is 0 (no ``vn``)."""
    rows = np.zeros((len(index), 3))
    known = index > 0
    rows[known] = vn[index[known] - 1]
    return rows


def _material_rows(kd: dict[str, tuple[float, float, float]], materials: dict[str, int],
                   index: np.ndarray) -> np.ndarray:
    """The colours (U, 3) float32 of the result's vertices: the ``Kd`` of material
    ``index - 1`` (U,) of ``materials``, white without material or ``Kd``."""
    names = {number: name for name, number in materials.items()}
    table = np.array([kd.get(names.get(m, ""), (1.0, 1.0, 1.0))
                      for m in range(-1, len(materials))], dtype=np.float32)
    return table[index]


def _words(lines: list[str], at: np.ndarray, skip: int) -> tuple[np.ndarray, np.ndarray]:
    """The words after the keyword (``skip`` characters) of the lines ``at`` (N,), as one
    string array (W,), and each line's word count (N,): one split of the joined lines, with a
    separator word between them."""
    joined = " \0 ".join([_uncommented(lines[i])[skip:] for i in at]).split()
    words = np.array(joined) if joined else np.zeros(0, dtype="U1")
    sep = np.flatnonzero(words == "\0")
    bounds = np.concatenate([[-1], sep, [len(words)]])
    return words[words != "\0"], np.diff(bounds) - 1


def _uncommented(line: str) -> str:
    """The line without a trailing ``# comment``."""
    return line.partition("#")[0]


def _joined(lines: list[str], at: np.ndarray) -> str:
    """The lines ``at`` (N,) joined by newlines, comments removed."""
    joined = "\n".join([lines[i] for i in at])
    return joined if "#" not in joined else "\n".join(_uncommented(lines[i]) for i in at)


def _coordinates(path: Path, lines: list[str], at: np.ndarray, skip: int, need: str
                 ) -> np.ndarray:
    """(N, 3) float64: the first three numbers of each of the lines ``at`` (N,) (``v`` may
    carry a w or a colour after them)."""
    if not len(at):
        return np.zeros((0, 3))
    # numpy's C parser, for rows of one length (the usual file); else word by word
    rows = read_rows(_joined(lines, at).split("\n"), np.float64, usecols=(1, 2, 3),
                     comments=None)
    if rows is not None:
        return rows
    words, counts = _words(lines, at, skip)
    if (counts < 3).any():
        raise InputError(f"{path}: line {at[np.argmax(counts < 3)] + 1}: {need}")
    first = np.cumsum(counts) - counts
    picked = words[first[:, None] + np.arange(3)]
    try:
        if _unplain(picked.reshape(-1)) is not None:
            raise ValueError
        return picked.astype(np.float64)
    except ValueError:
        bad = next(i for row, i in zip(picked.tolist(), at, strict=True)
                   if not all(is_ascii_number(x) for x in row))
        row = picked[list(at).index(bad)]
        raise InputError(f"{path}: line {bad + 1}: not a number in {' '.join(row)!r}"
                         ) from None


def _unplain(words: np.ndarray) -> int | None:
    """The position of the first of the words (W,) that holds a character other than ASCII
    or an underscore, or None. Python's ``int`` and ``float`` and NumPy's casts of strings
    read ``1_0`` as 10 and other scripts' digits as numbers; OBJ numbers are ASCII, as
    ``np.loadtxt`` (the fast paths) reads them."""
    text = " ".join(words.tolist())
    if text.isascii() and "_" not in text:
        return None
    return next(k for k, word in enumerate(words.tolist())
                if not word.isascii() or "_" in word)


FORMS = {(0, 0): (0, None, None), (1, 0): (0, 1, None), (2, 1): (0, None, 1),
         (2, 0): (0, 1, 2)}  # (slashes, '//'s) of a corner: columns of v, vt and vn


def _face_corner_indices(path: Path, lines: list[str], at: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The raw v, vt, vn indices (C,) int64 of the corners of the ``f`` lines ``at`` (F,)
    (``NO_INDEX`` where a slot is empty) and each face's corner count (F,).

    Fast path: faces of one size whose corners all have the form of the first one (checked
    word by word on the bytes), read by numpy's C parser; otherwise from the words."""
    first = _uncommented(lines[at[0]]).split()[1:]
    form = FORMS.get((first[0].count("/"), first[0].count("//"))) if first else None
    if form is not None:
        joined = _joined(lines, at)
        fields = sum(f is not None for f in form)
        cleaned = ("\n" + joined.replace("//", " ").replace("/", " ")).replace("\nf", "\n")
        numbers = read_rows(cleaned[1:].split("\n"), np.int64, comments=None)
        if numbers is None:
            numbers = np.zeros((0, 1), dtype=np.int64)
        n = numbers.shape[1] // fields
        if (len(numbers) == len(at) and numbers.shape[1] == n * fields and n >= 3
                and _corner_forms_match(joined, len(at), n, first[0].count("/"),
                                        first[0].count("//"))):
            numbers = numbers.reshape(-1, fields)
            empty = np.full(len(numbers), NO_INDEX)
            v, vt, vn = (empty if f is None else numbers[:, f] for f in form)
            return v, vt, vn, np.full(len(at), n)
    corners, sizes = _words(lines, at, 1)
    if (sizes < 3).any():
        raise InputError(f"{path}: line {at[np.argmax(sizes < 3)] + 1}: a face needs at least "
                         "3 corners")
    v, vt, vn = _parse_corners(path, corners, np.repeat(at, sizes))
    return v, vt, vn, sizes


def _corner_forms_match(joined: str, faces: int, n: int, slashes: int, doubles: int) -> bool:
    """Whether the ``faces`` lines of ``joined`` (``f`` and its corners) consist of ``faces *
    (n + 1)`` words, all but the ``f`` ones with ``slashes`` slashes of which ``doubles``
    adjacent pairs: then, given ``n`` corners' worth of numbers per line, every corner has
    the form of the first one."""
    b = np.frombuffer(joined.encode("utf-8"), dtype=np.uint8)
    space = (b == ord(" ")) | ((b >= 9) & (b <= 13))
    start = ~space & np.concatenate([[True], space[:-1]])
    if int(start.sum()) != faces * (n + 1):
        return False
    if not slashes:
        return not (b == ord("/")).any()
    word = np.cumsum(start) - 1
    slash = b == ord("/")
    pair = np.concatenate([slash[:-1] & slash[1:], [False]])
    per_word = np.bincount(word[slash], minlength=faces * (n + 1))
    pairs = np.bincount(word[pair], minlength=faces * (n + 1))
    corner = per_word == slashes
    return bool(corner.sum() == faces * n and (per_word[~corner] == 0).all()
                and (pairs[corner] == doubles).all())


def _corner_indices(path: Path, raw: tuple[np.ndarray, np.ndarray, np.ndarray],
                    line: np.ndarray, statements: tuple[np.ndarray, np.ndarray, np.ndarray]
                    ) -> tuple[np.ndarray, np.ndarray]:
    """The 0-based position and normal index of every face corner (C,) int64 (normals: -1
    where absent), from the raw v, vt, vn indices ``raw`` of corners on the lines ``line``
    (C,); ``statements`` are the line indices of the ``v``, ``vt`` and ``vn`` statements
    (relative indices count back from the corner's line). Texture coordinates are only
    checked: they must exist, like the others."""
    v_idx, vt_idx, vn_idx = raw
    if (v_idx == NO_INDEX).any():  # only the number itself can say so: f 1 2 -2**63
        raise InputError(f"{path}: line {line[np.argmax(v_idx == NO_INDEX)] + 1}: face index "
                         "out of range")
    bad = (v_idx == 0) | (vt_idx == 0) | (vn_idx == 0)
    if bad.any():
        raise InputError(f"{path}: line {line[np.argmax(bad)] + 1}: a face index is 0 (OBJ "
                         "indices start at 1)")
    nouns = ("vertices", "texture coordinates", "normals")
    v, _, vn = (_absolute(path, idx, lines_at, line, noun)
                for idx, lines_at, noun in zip(raw, statements, nouns, strict=True))
    return v, vn


def _absolute(path: Path, idx: np.ndarray, statements: np.ndarray, line: np.ndarray,
              noun: str) -> np.ndarray:
    """The 0-based indices (C,) int64 into the statements at the line indices ``statements``
    of the raw 1-based or relative corner indices ``idx`` (C,) on the lines ``line`` (C,); -1
    where ``idx`` is ``NO_INDEX``. An index that names no statement of the lines before is
    an ``InputError`` naming ``noun``."""
    before = np.searchsorted(statements, line)
    absolute = np.where(idx > 0, idx - 1, before + idx)
    absolute[idx == NO_INDEX] = -1
    bad = (idx != NO_INDEX) & ((absolute < 0) | (absolute >= len(statements)))
    if bad.any():
        k = int(np.argmax(bad))
        raise InputError(f"{path}: line {line[k] + 1}: face index {idx[k]} out of range "
                         f"(the file has {len(statements)} {noun} by then)")
    return absolute


def _parse_corners(path: Path, corners: np.ndarray, line: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """v, vt, vn (C,) int64 of corner words ``v``, ``v/vt``, ``v//vn`` or ``v/vt/vn`` on the
    lines ``line`` (C,) (``NO_INDEX`` where a slot is empty): all at once when every corner
    has the same form, else one by one."""
    unplain = _unplain(corners)
    if unplain is not None:
        raise InputError(f"{path}: line {line[unplain] + 1}: bad face corner "
                         f"{str(corners[unplain])!r} (expected v, v/vt, v//vn or v/vt/vn)")
    slashes, doubles = np.char.count(corners, "/"), np.char.count(corners, "//")
    form = FORMS.get((int(slashes[0]), int(doubles[0])))
    if form is not None and (slashes == slashes[0]).all() and (doubles == doubles[0]).all():
        fields = sum(f is not None for f in form)
        text = " ".join(corners.tolist()).replace("//", " ").replace("/", " ")
        try:
            numbers = np.array(text.split(), dtype=np.int64).reshape(len(corners), fields)
        except (ValueError, OverflowError):  # empty slots ("1/"), words that are not numbers
            pass
        else:
            empty = np.full(len(corners), NO_INDEX)
            return tuple(empty if f is None else numbers[:, f] for f in form)
    out = np.full((len(corners), 3), NO_INDEX, dtype=np.int64)
    for k, corner in enumerate(corners.tolist()):
        parts = corner.split("/")
        try:
            if len(parts) > 3 or not parts[0]:
                raise ValueError
            out[k, :len(parts)] = [int(p) if p else NO_INDEX for p in parts]
        except (ValueError, OverflowError):
            raise InputError(f"{path}: line {line[k] + 1}: bad face corner {corner!r} "
                             "(expected v, v/vt, v//vn or v/vt/vn)") from None
    return out[:, 0], out[:, 1], out[:, 2]


def _distinct_triples(a: np.ndarray, b: np.ndarray, c: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """The distinct rows (U, 3) of the non-negative columns ``a``, ``b``, ``c`` (C,) in
    ascending order and each row's position among them (C,), through one int64 key when it
    fits (``np.unique`` over rows is far slower)."""
    spans = [int(x.max()) + 1 for x in (a, b, c)]
    if spans[0] * spans[1] * spans[2] < 2**62:
        key = (a * spans[1] + b) * spans[2] + c
        values, inverse = np.unique(key, return_inverse=True)
        unique = np.stack([values // (spans[1] * spans[2]), values // spans[2] % spans[1],
                           values % spans[2]], axis=1)
        return unique, inverse.reshape(-1)
    unique, inverse = np.unique(np.stack([a, b, c], axis=1), axis=0, return_inverse=True)
    return unique, inverse.reshape(-1)

"""Bounded fuzz tests of the loading paths: ``load.load_mesh`` (with and without
``drop_invalid``) on every mesh format and ``scenefile.load_scene`` on scene files, then the
command line on a few fuzzed files.

Inputs are random bytes and random keyword text under each supported suffix, and small valid
files written here (ASCII and binary little/big-endian PLY, PLY triangle strips, OBJ with
v/vn/vt/f, usemtl and mtllib, OFF, ASCII and binary STL, a TOML scene naming meshes) and a
few real ones of ../shared/meshes (skipped without it), mutated by byte flips, truncations,
insertions, duplicated, deleted and swapped lines, repeated runs, changed header counts and
TOML values, huge numbers, NaN, infinities, zero and negative indices.

The invariant: a loader either returns valid data (the arrays ``MeshData`` promises; a
``Scene`` whose meshes exist) or raises ``InputError`` with one line starting with the
file's path. Any other exception, a warning (the command line would print it, a second line
on stderr), a load that takes ``TIME_LIMIT_S`` or longer, or a message of several lines
fails; the bugs this file has found are kept as reproductions (``FIXED``). The runs are
derandomized and bounded, for CI
(``--hypothesis-show-statistics`` shows how many examples load and how many fail cleanly).
"""

from __future__ import annotations

import contextlib
import random
import re
import signal
import struct
import tempfile
import time
import warnings
from collections.abc import Callable, Iterator
from functools import partial
from pathlib import Path

import numpy as np
import pytest
from conftest import examples, shared
from hypothesis import HealthCheck, currently_in_test_context, event, given, note, settings
from hypothesis import strategies as st
from inprocess import CliTimeout, run_cli

from polyshade_cli.errors import InputError
from polyshade_cli.io.mesh import SUPPORTED_MESH_SUFFIXES, load_mesh
from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.scene import sections
from polyshade_cli.scene.model import Scene
from polyshade_cli.shading import METHODS

TIME_LIMIT_S = 10.0  # per load; the seeds below load in milliseconds

FUZZ = settings(max_examples=examples(150), deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


# --- seeds: small valid files --------------------------------------------------------------


def ply_header(fmt: str, elements: list[tuple[str, int, list[str]]]) -> bytes:
    """A PLY header: ``elements`` are (name, count, property lines)."""
    lines = ["ply", f"format {fmt} 1.0", "comment polyshade fuzz seed"]
    for name, count, props in elements:
        lines += [f"element {name} {count}", *props]
    return ("\n".join([*lines, "end_header"]) + "\n").encode()


SQUARE_PYRAMID = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (1.0, 1.0, 0.0), (0.0, 1.0, 0.0),
                  (0.5, 0.5, 1.0)]
XYZ_FLOAT = ["property float x", "property float y", "property float z"]

PLY_ASCII_SIMPLE = ply_header("ascii", [
    ("vertex", 4, [*XYZ_FLOAT, "property float nx", "property float ny", "property float nz",
                   "property uchar red", "property uchar green", "property uchar blue"]),
    ("face", 2, ["property list uchar int vertex_indices"]),
]) + (b"0 0 0 0 0 1 255 0 0\n1 0 0 0 0 1 0 255 0\n1 1 0 0 0 1 0 0 255\n"
      b"0 1 0 0 0 1 128 128 128\n3 0 1 2\n3 0 2 3\n")

PLY_ASCII_POLYGONS = ply_header("ascii", [
    ("vertex", 5, ["property double x", "property double y", "property double z",
                   "property float confidence"]),
    ("face", 3, ["property list uchar uint vertex_indices", "property uchar flags"]),
]) + (b"0 0 0 1\n1 0 0 1\n1 1 0 0.5\n0 1 0 1\n0.5 0.5 1 1e-3\n"
      b"4 0 1 2 3 0\n3 0 1 4 1\n5 0 1 2 3 4 2\n")


def ply_binary(order: str) -> bytes:
    """A binary PLY (``order`` '<' or '>'): float xyz and uchar RGBA; triangles ('<') or
    quads ('>') (trimesh reads binary face lists of one length only)."""
    fmt = "binary_little_endian" if order == "<" else "binary_big_endian"
    header = ply_header(fmt, [
        ("vertex", 5, [*XYZ_FLOAT, "property uchar red", "property uchar green",
                       "property uchar blue", "property uchar alpha"]),
        ("face", 4 if order == "<" else 2, ["property list uchar int vertex_indices"]),
    ])
    body = b"".join(struct.pack(f"{order}3f4B", *p, 40 * k, 255 - 40 * k, 7, 255)
                    for k, p in enumerate(SQUARE_PYRAMID))
    faces = ([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]] if order == "<"
             else [[0, 1, 2, 3], [4, 3, 2, 1]])
    for face in faces:
        body += struct.pack(f"{order}B{len(face)}i", len(face), *face)
    return header + body


PLY_BINARY_BE_NORMALS = ply_header("binary_big_endian", [
    ("vertex", 4, ["property double x", "property double y", "property double z",
                   "property float nx", "property float ny", "property float nz"]),
    ("face", 2, ["property list uchar uint vertex_indices"]),
]) + b"".join(struct.pack(">3d3f", *p, 0.0, 0.0, 1.0) for p in SQUARE_PYRAMID[:4]) + (
    struct.pack(">B3I", 3, 0, 1, 2) + struct.pack(">B3I", 3, 0, 2, 3))

PLY_TRISTRIPS = ply_header("binary_little_endian", [
    ("vertex", 5, XYZ_FLOAT),
    ("tristrips", 1, ["property list int int vertex_indices"]),
]) + b"".join(struct.pack("<3f", *p) for p in SQUARE_PYRAMID) + struct.pack(
    "<9i", 8, 0, 1, 3, 2, -1, 2, 3, 4)

OBJ_MIXED = b"""# polyshade fuzz seed
mtllib fuzz.mtl
o thing
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0.5 0.5 1 1.0
vn 0 0 1
vn 0 0 -1
vt 0 0
vt 1 0
vt 1 1
g top
usemtl red
f 1/1/1 2/2/1 3/3/1
usemtl blue
f 1//2 3//2 4//2
s off
f 1 2 5
f 2/2 3/3 5/1
usemtl missing
f -5 -4 -1
f 1 2 3 4 5
"""

OBJ_UNIFORM = b"""mtllib fuzz.mtl
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0.5 0.5 1
vt 0 0
vt 1 0
vt 1 1
vn 0 0 1
vn 0 1 0
usemtl red
f 1/1/1 2/2/1 3/3/1
f 1/1/1 3/3/1 4/2/1
usemtl blue
f 1/1/2 2/2/2 5/3/2
f -3/-1/-1 -2/-2/-1 -1/-3/-1
"""

OBJ_QUADS = b"""v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0 0 1
v 1 0 1
v 1 1 1
v 0 1 1
f 1 4 3 2
f 5 6 7 8
f 1 2 6 5
f -5 -1 -2 -6
"""

MTL = b"""newmtl red
Ka 0 0 0
Kd 1 0 0
Ns 10
newmtl blue
Kd 0 0 1
map_Kd texture.png
"""

OFF = b"""OFF
# polyshade fuzz seed
5 4 0
0 0 0
1 0 0
1 1 0
0 1 0
0.5 0.5 1
4 0 1 2 3
3 0 1 4
3 1 2 4
3 2 3 4
"""

STL_ASCII = b"""solid seed
  facet normal 0 0 1
    outer loop
      vertex 0 0 0
      vertex 1 0 0
      vertex 1 1 0
    endloop
  endfacet
  facet normal 0 0 1
    outer loop
      vertex 0 0 0
      vertex 1 1 0
      vertex 0 1 0
    endloop
  endfacet
endsolid seed
"""

STL_BINARY = b"polyshade fuzz seed".ljust(80, b" ") + struct.pack("<I", 2) + b"".join(
    struct.pack("<12fH", 0, 0, 1, *np.array(t, dtype=float).reshape(-1).tolist(), 0)
    for t in ([[0, 0, 0], [1, 0, 0], [1, 1, 0]], [[0, 0, 0], [1, 1, 0], [0, 1, 0]]))

SCENE = b"""# polyshade fuzz seed
[render]
resolution = [64, 48]
shading = "gouraud"
background = [0.1, 0.2, 0.3]
crease_angle = 45
fps_tolerance = 0.004

[camera]
position = [0, 1, 5]
focal_point = [0, 0.5, 0]
view_up = [0, 1, 0]
view_angle = 45.5
up = "+Y"

[ambient]
color = [0.2, 0.2, 0.2]

[[light]]
type = "directional"
direction = [1, 1, 1]
color = [1, 0.9, 0.8]

[[light]]
type = "point"
position = [0, 3, 0]
attenuation = [1, 0.1, 0.01]

[[object]]
mesh = "tri.obj"
translate = [0, -0.5, 0]
rotate = [0, 30, 0]
scale = 2
shading = "flat"
material = { color = [0.8, 0.2, 0.2], ka = 0.1, kd = 0.7, ks = 0.5, ns = 40 }

[[object]]
mesh = "sub/../pyramid.off"
scale = [1, 2, 1]
material.specular_color = [1, 1, 1]
"""

TRI_OBJ = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"

# name: (file name, contents, other files of its folder)
SEEDS: dict[str, tuple[str, bytes, dict[str, bytes]]] = {
    "ply_ascii_simple": ("seed.ply", PLY_ASCII_SIMPLE, {}),
    "ply_ascii_polygons": ("seed.ply", PLY_ASCII_POLYGONS, {}),
    "ply_binary_le": ("seed.ply", ply_binary("<"), {}),
    "ply_binary_be": ("seed.ply", ply_binary(">"), {}),
    "ply_binary_be_normals": ("seed.ply", PLY_BINARY_BE_NORMALS, {}),
    "ply_tristrips": ("seed.ply", PLY_TRISTRIPS, {}),
    "obj_mixed": ("seed.obj", OBJ_MIXED, {"fuzz.mtl": MTL}),
    "obj_uniform": ("seed.obj", OBJ_UNIFORM, {"fuzz.mtl": MTL}),
    "obj_quads": ("seed.obj", OBJ_QUADS, {}),
    "off": ("seed.off", OFF, {}),
    "stl_ascii": ("seed.stl", STL_ASCII, {}),
    "stl_binary": ("seed.stl", STL_BINARY, {}),
    "scene": ("seed.toml", SCENE, {"tri.obj": TRI_OBJ, "pyramid.off": OFF}),
}


# --- mutations -----------------------------------------------------------------------------

TOKENS = [b"nan", b"-nan", b"NaN", b"inf", b"-inf", b"1e400", b"-1e400", b"1e308", b"3.5e38",
          b"1e10", b"1000000001", b"0", b"-0", b"-1", b"-2", b"-6", b"-99", b"1", b"2", b"3",
          b"4", b"5", b"255", b"256", b"65536", b"2147483647", b"2147483648", b"4294967295",
          b"4294967296", b"9223372036854775807", b"9223372036854775808", b"1" * 30,
          b"9" * 5000, b"0x10", b"1_0", b"1.5", b".", b"e5", b"", b" ", b"\n", b"\r", b"\r\n",
          b"\t", b"\\\n", b"#", b"/", b"//", b"/-1/", b"\0", b"\xff", b"\xc3", b"\xe2\x80\xa8",
          b"\x0c", b"\x1c", b'"', b"'", b"[", b"]", b"{", b"}", b"=", b",", b"true", b"\\u0000",
          b"[[object]]", b"[" * 600, b"v 1 2 3\n", b"f 1 2 3\n", b"f 0 0 0\n", b"vn\n",
          b"usemtl red\n", b"mtllib /\n", b"mtllib fuzz.mtl fuzz.mtl\n", b"\nend_header\n",
          b"element face 1\n", b"property list uchar int vertex_indices\n",
          b"property float x\n", b"format binary_little_endian 1.0\n", b"solid x\n",
          b"endsolid\n", b"facet normal 0 0 1\n", b"vertex 1 2\n"]

PACKED = [struct.pack(fmt, value) for fmt, value in [
    ("<f", float("nan")), ("<f", float("inf")), ("<f", -3e38), (">f", float("nan")),
    (">f", float("-inf")), ("<d", float("nan")), (">d", 1e300), ("<i", -1), (">i", -1),
    ("<i", 5), (">i", 5), ("<I", 2**31), ("<I", 2**32 - 1), (">I", 2**32 - 1), ("<i", 0),
    ("<Q", 2**63), ("B", 0), ("B", 1), ("B", 2), ("B", 4), ("B", 255),
]]

TOML_VALUES = [b"nan", b"inf", b"-inf", b"1e400", b"-1", b"0", b"0.0", b"1e-7", b"1e9", b"1e10",
               b"1e308", b"16384", b"16385", b"9223372036854775807", b"9223372036854775808",
               b"1" * 5000, b"true", b"[]", b"{}", b"[0, 0, 0]", b"[1e9, -1e9, 1e9]",
               b"[1e308, -1e308, 1e308]", b"[nan, 0, 0]", b"[1, 2]", b"[1, 2, 3, 4]",
               b"[[1, 2, 3]]", b"[16384, 16384]", b"[0, 1]", b'"flat"', b'"fast-phong"',
               b'"phong"', b'"point"', b'"Z"', b'"-X"', b'"tri.obj"', b'"/"', b'"sub"',
               b'"missing.obj"', b'"\\u0000"', b'"\\u2028"', b'""', b'"x' + b"y" * 300 + b'"',
               b"1979-05-27T07:32:00Z", b"{ color = [1, 1, 1], ns = -1 }", b"[" * 300]
KEY_VALUE = re.compile(rb"(?m)^(\s*[\w.\"-]+\s*=\s*)(.*)$")
NUMBER = re.compile(rb"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
NUMBER_TOKENS = [t for t in TOKENS if NUMBER.fullmatch(t) or t.lstrip(b"-").isalpha()]
COUNT_VALUES = [0, 1, 2, 3, 4, 5, 6, 7, 8, 100, 255, 256, 65535, 2**31 - 1, 2**31, 2**32 - 1,
                2**32, 10**12, -1, -3]

# An operation: (kind, a, b, payload); a and b pick places and values (taken modulo the
# sizes), the payload is inserted or written where the kind uses one.
OP_KINDS = ["flip", "truncate", "insert", "overwrite", "dup_line", "del_line", "swap_lines",
            "repeat", "number", "value", "header_count", "binary"]
OP = st.tuples(
    st.sampled_from(OP_KINDS),
    st.integers(0, 2**16),
    st.integers(0, 2**16),
    st.one_of(st.sampled_from(TOKENS), st.binary(min_size=1, max_size=8)),
)
OPS = st.lists(OP, min_size=1, max_size=4)


def header_counts(data: bytes) -> list[tuple[int, int, str]]:
    """Spans (start, end, kind) of the counts in a file's header: PLY element counts, the
    OFF counts line, the binary STL triangle count ('u32': a little-endian uint32; 'text':
    digits)."""
    spans = []
    if data.startswith(b"ply"):
        end = data.find(b"end_header")
        header = data[:end if end >= 0 else len(data)]
        spans = [(m.start(1), m.end(1), "text")
                 for m in re.finditer(rb"element \S+ (\d+)", header)]
    elif data.startswith(b"OFF"):
        lines = data.split(b"\n")
        offset = 0
        for line in lines[:4]:
            if line and not line.startswith((b"OFF", b"#")):
                spans = [(offset + m.start(), offset + m.end(), "text")
                         for m in NUMBER.finditer(line)]
                break
            offset += len(line) + 1
    elif len(data) >= 84 and not data.startswith(b"solid"):
        spans = [(80, 84, "u32")]
    return spans


def mutate(data: bytes, ops: list[tuple[str, int, int, bytes]]) -> bytes:
    """``data`` with the operations applied in turn."""
    for kind, a, b, payload in ops:
        size = len(data)
        lines = data.split(b"\n")
        if kind == "flip" and size:
            data = data[:a % size] + bytes([data[a % size] ^ (b % 255 + 1)]) + data[a % size + 1:]
        elif kind == "truncate":
            data = data[:a % (size + 1)]
        elif kind == "insert":
            data = data[:a % (size + 1)] + payload + data[a % (size + 1):]
        elif kind == "overwrite":
            at = a % (size + 1)
            data = data[:at] + payload + data[at + len(payload):]
        elif kind == "dup_line":
            i = a % len(lines)
            data = b"\n".join(lines[:i + 1] + [lines[i]] * (b % 3 + 1) + lines[i + 1:])
        elif kind == "del_line":
            i = a % len(lines)
            data = b"\n".join(lines[:i] + lines[i + 1 + b % 2:])
        elif kind == "swap_lines":
            i, j = a % len(lines), b % len(lines)
            lines[i], lines[j] = lines[j], lines[i]
            data = b"\n".join(lines)
        elif kind == "repeat":  # a run of bytes repeated, e.g. a record or a line
            at = a % (size + 1)
            chunk = data[at:at + b % 64 + 1]
            data = data[:at] + chunk * (b % 7 + 2) + data[at:]
        elif kind == "value":  # the value of a TOML key
            matches = list(KEY_VALUE.finditer(data))
            if matches:
                m = matches[a % len(matches)]
                data = data[:m.start(2)] + TOML_VALUES[b % len(TOML_VALUES)] + data[m.end(2):]
        elif kind == "number":
            matches = list(NUMBER.finditer(data))
            if matches:
                m = matches[a % len(matches)]
                token = TOKENS[b % len(TOKENS)] if b % 2 else NUMBER_TOKENS[b % len(NUMBER_TOKENS)]
                data = data[:m.start()] + token + data[m.end():]
        elif kind == "header_count":
            spans = header_counts(data)
            if spans:
                start, end, form = spans[a % len(spans)]
                digits = data[start:end]
                if form == "u32":
                    (old,) = struct.unpack("<I", digits)
                else:
                    old = int(digits) if digits.isdigit() and len(digits) < 30 else 0
                new = [old + 1, old - 1, old * 2, *COUNT_VALUES][b % (len(COUNT_VALUES) + 3)]
                raw = (str(new).encode() if form == "text"
                       else struct.pack("<I", new % 2**32))
                data = data[:start] + raw + data[end:]
        elif kind == "binary":
            at = a % (size + 1)
            value = PACKED[b % len(PACKED)]
            data = data[:at] + value + data[at + len(value):]
    return data



# --- the invariants ------------------------------------------------------------------------


class Hang(BaseException):
    """A load ran past its time limit (not an ``Exception``: nothing may turn it into an
    ``InputError``)."""


@contextlib.contextmanager
def time_limit(seconds: float) -> Iterator[None]:
    """Interrupt the block with ``Hang`` after ``seconds``; fail it, however it ends, if the
    clock says it took that long (a signal waits for a C function to return)."""
    def on_alarm(signum, frame):
        raise Hang(f"still running after {seconds} s")

    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    start = time.monotonic()
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        elapsed = time.monotonic() - start
        if elapsed >= seconds:
            raise Hang(f"took {elapsed:.1f} s (limit {seconds} s)")


def check_message(exc: InputError, path: Path) -> None:
    """An ``InputError``'s message: one line that starts with the path."""
    message = str(exc)
    assert len(message.splitlines()) == 1, f"not one line: {message!r}"
    assert message.startswith(f"{path}: "), f"does not start with the path: {message!r}"


def check_mesh(mesh: MeshData, path: Path) -> None:
    """The arrays ``MeshData`` promises."""
    assert isinstance(mesh, MeshData)
    v, f = mesh.vertices, mesh.faces
    assert isinstance(v, np.ndarray) and v.dtype == np.float64 and v.ndim == 2
    assert v.shape[1] == 3
    assert np.isfinite(v).all()
    assert isinstance(f, np.ndarray) and f.dtype == np.int64 and f.ndim == 2
    assert f.shape[1] == 3 and len(f) > 0
    assert f.min() >= 0 and f.max() < len(v)
    if mesh.normals is not None:
        assert mesh.normals.dtype == np.float64 and mesh.normals.shape == v.shape
    if mesh.colors is not None:
        assert mesh.colors.dtype == np.float32 and mesh.colors.shape == v.shape
        assert ((mesh.colors >= 0) & (mesh.colors <= 1)).all()
    assert isinstance(mesh.warnings, tuple)
    for warning in mesh.warnings:
        assert isinstance(warning, str) and len(warning.splitlines()) == 1, warning


def check_scene(scene: Scene, path: Path) -> None:
    """A scene with at least one object, each naming an existing mesh file."""
    assert isinstance(scene, Scene) and scene.source == path
    assert len(scene.objects) >= 1
    for obj in scene.objects:
        assert obj.mesh.is_absolute() and obj.mesh.is_file(), obj.mesh


def check_load(path: Path, load: Callable[[Path], object],
               check: Callable[[object, Path], None], *, limit: float = TIME_LIMIT_S) -> str:
    """Load ``path`` and check the result or the ``InputError``; a warning counts as an
    exception (the command line would print it, a second line on stderr). Returns 'ok' or
    'error'."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            with time_limit(limit):
                result = load(path)
        except InputError as exc:
            check_message(exc, path)
            return "error"
        except Hang:
            pytest.fail(f"{path}: loading did not return within {limit} s")
    check(result, path)
    return "ok"


def write_case(folder: Path, name: str, data: bytes, extras: dict[str, bytes]) -> Path:
    """Write the fuzzed file ``name`` and its companions into ``folder``."""
    (folder / "sub").mkdir(exist_ok=True)
    for other, content in extras.items():
        (folder / other).write_bytes(content)
    path = folder / name
    path.write_bytes(data)
    return path


def run_case(name: str, data: bytes, extras: dict[str, bytes], drop_invalid: bool = False
             ) -> str:
    """Write and load one fuzzed file (its contents noted for a failure's report)."""
    if currently_in_test_context():
        note(f"file {name!r}, drop_invalid={drop_invalid}, contents {data!r}")
        note(f"next to it: {extras!r}")
    with tempfile.TemporaryDirectory() as folder:
        path = write_case(Path(folder), name, data, extras)
        if path.suffix.lower() == ".toml":
            outcome = check_load(path, partial(sections.load_scene, methods=METHODS), check_scene)
        else:
            outcome = check_load(path, partial(load_mesh, drop_invalid=drop_invalid),
                                 check_mesh)
    if currently_in_test_context():
        event(f"outcome: {outcome}")  # --hypothesis-show-statistics shows how often
    return outcome


# --- the seeds are valid -------------------------------------------------------------------


@pytest.mark.parametrize("seed", list(SEEDS))
def test_every_seed_loads(seed: str) -> None:
    """The unmutated seeds load (so the mutations start from files that reach the end of
    the parsers)."""
    name, data, extras = SEEDS[seed]
    assert run_case(name, data, extras) == "ok"
    with tempfile.TemporaryDirectory() as folder:
        path = write_case(Path(folder), name, data, extras)
        if name.endswith(".toml"):
            scene = sections.load_scene(path, METHODS)
            assert len(scene.objects) == 2 and len(scene.lights) == 2
        else:
            assert len(load_mesh(path).faces) >= 2


def test_the_checks_can_fail(tmp_path: Path) -> None:
    """The invariant checks catch what they are for: another exception, a bad message, bad
    arrays, a warning, a hang."""
    path = tmp_path / "x.obj"
    path.write_bytes(TRI_OBJ)

    def raising(exc: BaseException) -> Callable[[Path], object]:
        def load(p: Path) -> object:
            raise exc
        return load

    def warning(p: Path) -> object:
        warnings.warn("overflow", RuntimeWarning, stacklevel=1)
        return load_mesh(p)

    def sleeping(p: Path) -> object:
        time.sleep(3)

    mesh = load_mesh(path)
    bad_mesh = MeshData(path=path, vertices=mesh.vertices, faces=mesh.faces + 1,
                        normals=None, colors=None)
    cases: list[tuple[Callable[[Path], object], type[BaseException]]] = [
        (raising(IndexError("boom")), IndexError),
        (raising(InputError("no path in this message")), AssertionError),
        (raising(InputError(f"{path}: two\nlines")), AssertionError),
        (lambda p: bad_mesh, AssertionError),
        (warning, RuntimeWarning),
    ]
    for load, expected in cases:
        with pytest.raises(expected):
            check_load(path, load, check_mesh)
    assert check_load(path, load_mesh, check_mesh) == "ok"
    with pytest.raises(pytest.fail.Exception, match="did not return"):
        check_load(path, sleeping, check_mesh, limit=0.5)


# --- fuzzing -------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", list(SEEDS))
@FUZZ
@given(ops=OPS, companion_ops=st.lists(OP, max_size=2), drop_invalid=st.booleans())
def test_mutated_files(seed: str, ops, companion_ops, drop_invalid: bool) -> None:
    """Mutations of a valid file (and of its MTL or meshes) load or fail cleanly."""
    name, data, extras = SEEDS[seed]
    if extras and companion_ops:
        first = next(iter(extras))
        extras = {**extras, first: mutate(extras[first], companion_ops)}
    run_case(name, mutate(data, ops), extras, drop_invalid)


SHARED_CASES = {  # small files of ../shared/meshes, and the files they name
    "box.obj": ["box.mtl"],
    "concave_polygon.obj": ["concave_polygon.mtl"],
    "spider.obj": ["spider.mtl"],
    "negative_indices.obj": [],
    "pentagon_nonplanar.obj": [],
    "vertex_colors_binary.ply": [],
    "vertex_colors_ascii.ply": [],
    "cow_binary_be.ply": [],
    "bad_nonmanifold_bunny_res4.ply": [],
    "empty_header_only.ply": [],
}


@pytest.fixture(scope="module", params=list(SHARED_CASES))
def shared_case(request) -> tuple[str, bytes, dict[str, bytes]]:
    """A real file (skipped without ../shared/meshes) with its companions."""
    name = request.param
    return name, shared(name).read_bytes(), {
        other: shared(other).read_bytes() for other in SHARED_CASES[name]}


@settings(FUZZ, max_examples=examples(40))
@given(ops=OPS, companion_ops=st.lists(OP, max_size=2), drop_invalid=st.booleans())
def test_mutated_shared_files(shared_case, ops, companion_ops, drop_invalid: bool) -> None:
    """Mutations of real files (and of their MTL files) load or fail cleanly."""
    name, data, extras = shared_case
    if extras and companion_ops:
        first = next(iter(extras))
        extras = {**extras, first: mutate(extras[first], companion_ops)}
    run_case(name, mutate(data, ops), extras, drop_invalid)


MAGIC = [b"", b"ply\n", b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n",
         b"ply\nformat binary_little_endian 1.0\nelement vertex 1\n",
         b"ply\nformat binary_big_endian 1.0\nelement face 1\n", b"solid ", b"OFF\n", b"COFF\n",
         b"v ", b"f ", b" " * 80, b"[[object]]\nmesh = ", b"[render]\n"]
SUFFIXES = [*SUPPORTED_MESH_SUFFIXES, ".toml"]


@FUZZ
@given(suffix=st.sampled_from(SUFFIXES), magic=st.sampled_from(MAGIC),
       body=st.binary(max_size=600), drop_invalid=st.booleans())
def test_random_bytes(suffix: str, magic: bytes, body: bytes, drop_invalid: bool) -> None:
    """Random bytes, after a format's opening words or none, under every suffix."""
    run_case("random" + suffix, magic + body, {"fuzz.mtl": MTL, "tri.obj": TRI_OBJ},
             drop_invalid)


ALPHABET = st.sampled_from(["v ", "vn ", "vt ", "f ", "0", "1", "2", "3", "-1", "-", ".", "e",
                            "5", " ", "\n", "/", "//", "#", "nan", "inf", "1e400", "usemtl red",
                            "mtllib fuzz.mtl", "\t", "\r\n", "\\\n", "OFF", "3 ", "4 ",
                            "solid", "facet normal", "outer loop", "vertex", "endloop",
                            "endfacet", "endsolid", "mesh = ", '"tri.obj"', "[[object]]",
                            "[", "]", "=", ",", "{", "}", "ply", "element vertex ",
                            "property float x", "end_header"])


@FUZZ
@given(suffix=st.sampled_from(SUFFIXES), words=st.lists(ALPHABET, max_size=120),
       drop_invalid=st.booleans())
def test_random_text(suffix: str, words: list[str], drop_invalid: bool) -> None:
    """Random text made of the formats' keywords, numbers and separators."""
    run_case("text" + suffix, "".join(words).encode(), {"fuzz.mtl": MTL, "tri.obj": TRI_OBJ},
             drop_invalid)


# --- the bugs found, reproduced ------------------------------------------------------------

PLY_XYZ_HEADER = (b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                  b"property float y\nproperty float z\n")
PLY_TRIANGLE = b"element face 1\nproperty list uchar int vertex_indices\nend_header\n"
FIXED = [  # bugs the fuzzing found that have been fixed since: (file name, contents, drop_invalid)
    # quads and n-gons with non-finite or huge coordinates were triangulated (polygons.py)
    # before _validate refused them: RuntimeWarnings, several lines on stderr (with
    # --drop-invalid, exit 0 with them)
    ("quad.obj", b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 inf\nf 1 2 3 4\n", False),
    ("pentagon.obj", b"v 0 0 0\nv 1e308 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 2 0\nf 1 2 3 4 5\n", True),
    ("quad.ply", PLY_XYZ_HEADER.replace(b"vertex 3", b"vertex 4") + PLY_TRIANGLE
     + b"0 0 0\n1 0 0\n1 1 0\n0 1 inf\n4 0 1 2 3\n", False),
    # load_mesh(drop_invalid=True) of a mesh trimesh read without faces: AxisError in
    # load._drop_invalid (exit 1 with --drop-invalid)
    ("empty.off", b"OFF\n0 0 0\n", True),
    # a PLY element count of more than 4300 digits raised ValueError (int() in the fast
    # ASCII PLY reader): exit 1
    ("digits.ply", b"ply\nelement vertex " + b"9" * 4301 + b"\nend_header\n", False),
    # the fast ASCII PLY reader cast values to their declared type with RuntimeWarnings
    # (float 1e39; a NaN, inf or huge uchar colour)
    ("float.ply", PLY_XYZ_HEADER + PLY_TRIANGLE + b"0 0 0\n1 0 0\n0 1 1e39\n3 0 1 2\n", False),
    ("colour.ply", PLY_XYZ_HEADER + b"property uchar red\nproperty uchar green\n"
     b"property uchar blue\n" + PLY_TRIANGLE
     + b"0 0 0 nan 0 0\n1 0 0 0 0 0\n0 1 0 0 0 0\n3 0 1 2\n", False),
    # OBJ f lines of slashes only reached np.loadtxt with no data: a UserWarning on stderr
    ("slash.obj", b"f /", False),
    # issue 12: ASCII PLY face rows whose list count contradicts the row, fractional indices,
    # extra vertex values and values outside their type on trimesh's path, non-ASCII digits
    # and 1_0 rendered (exit 0); a binary PLY mixing polygon sizes was refused
    ("count.ply", PLY_XYZ_HEADER + PLY_TRIANGLE.replace(b"face 1", b"face 2")
     + b"0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n3 0 1 2\n", False),
    ("short.ply", PLY_XYZ_HEADER + PLY_TRIANGLE.replace(b"face 1", b"face 2")
     + b"0 0 0\n1 0 0\n0 1 0\n3 0 2\n3 0 1 2\n", False),
    ("huge.ply", PLY_XYZ_HEADER + PLY_TRIANGLE + b"0 0 0\n1 0 0\n0 1 0\n3000000000 0 1 2\n",
     False),
    ("frac.ply", PLY_XYZ_HEADER + PLY_TRIANGLE.replace(b"face 1", b"face 2")
     + b"0 0 0\n1 0 0\n0 1 0\n3 0 1 2.5\n4 0 1 2 1\n", False),
    ("extra.ply", PLY_XYZ_HEADER + PLY_TRIANGLE + b"0 0 0 9\n1 0 0\n0 1 0\n3 0 1 2\n", False),
    ("char.ply", PLY_XYZ_HEADER + b"property char c\n" + PLY_TRIANGLE.replace(b"face 1", b"face 2")
     + b"0 0 0 300\n1 0 0 0\n0 1 0 0\n3 0 1 2\n4 0 1 2 1\n", False),
    ("arabic.ply", PLY_XYZ_HEADER + PLY_TRIANGLE + "0 0 0\n1 0 0\n0 1 0\n3 0 1 \u0662\n".encode(),
     False),
    ("underscore.ply", PLY_XYZ_HEADER.replace(b"vertex 3", b"vertex 0_3") + PLY_TRIANGLE
     + b"0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", False),
    ("floatlist.ply", PLY_XYZ_HEADER.replace(b"ascii", b"binary_little_endian")
     + PLY_TRIANGLE.replace(b"uchar int", b"uchar float") + struct.pack("<9f", 0, 0, 0, 1, 0, 0,
                                                                        0, 1, 0)
     + struct.pack("<B3f", 3, 0, 1, 2.5), False),
    ("mixed.ply", PLY_XYZ_HEADER.replace(b"ascii", b"binary_big_endian").replace(b"vertex 3",
                                                                                 b"vertex 4")
     + PLY_TRIANGLE.replace(b"face 1", b"face 2") + struct.pack(">12f", 0, 0, 0, 1, 0, 0, 1, 1,
                                                                0, 0, 1, 0)
     + struct.pack(">B3i", 3, 0, 1, 2) + struct.pack(">B4i", 4, 0, 1, 2, 3), False),
    # library warnings and log records while loading (issue 12): NumPy's cast of NaN and
    # 1e30 face indices in trimesh (3 lines on stderr; 5 for a binary list of doubles), an
    # STL inf vertex, trimesh's 'unable to convert colors!', stored normals holding inf
    # (a RuntimeWarning in transform_mesh on success)
    ("nan.ply", PLY_XYZ_HEADER + PLY_TRIANGLE + b"0 0 0\n1 0 0\n0 1 0\n3 0 1 nan\n", False),
    ("big.ply", PLY_XYZ_HEADER + PLY_TRIANGLE + b"0 0 0\n1 0 0\n0 1 0\n3 0 1 1e30\n", True),
    ("double.ply", PLY_XYZ_HEADER.replace(b"ascii", b"binary_little_endian")
     + PLY_TRIANGLE.replace(b" int ", b" double ")
     + struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0) + struct.pack("<B3d", 3, 0, 1, np.nan),
     False),
    ("inf.stl", b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
     b"vertex 0 1 inf\nendloop\nendfacet\nendsolid x\n", True),
    ("colours.ply", PLY_XYZ_HEADER.replace(b"vertex 3", b"vertex 4")
     + b"property uchar red\nproperty uchar green\nproperty uchar blue\n" + PLY_TRIANGLE
     + b"0 0 0 255 0 0\n1 0 0 0 255 0\n0 1 0 0 0 255\n1 1 1 0 0\n", False),
    ("normals.ply", PLY_XYZ_HEADER + b"property float nx\nproperty float ny\n"
     b"property float nz\n" + PLY_TRIANGLE
     + b"0 0 0 0 0 inf\n1 0 0 0 0 1\n0 1 0 nan 0 1\n3 0 1 2\n", False),
    ("normals.obj", TRI_OBJ.replace(b"f 1 2 3", b"vn 0 0 -inf\nf 1//1 2//1 3//1"), False),
    # OBJ corners naming texture coordinates that do not exist, indices that are not ASCII
    # digits: loaded (issue 12)
    ("vt.obj", TRI_OBJ.replace(b"f 1 2 3", b"f 1/1 2/2 3/3"), False),
    ("vt_relative.obj", TRI_OBJ.replace(b"f 1 2 3", b"vt 0 0\nf 1/-5 2/1 3/1"), True),
    ("digits.obj", TRI_OBJ.replace(b"f 1 2 3", "f 1 2 \u0663".encode()), False),
    ("underscore.obj", TRI_OBJ * 4 + b"f 1 2 1_0\n", False),
    # OFF rows contradicting the counts line: loaded with what trimesh took (issue 12)
    ("faces.off", b"OFF\n3 5 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", False),
    ("count.off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n", False),
    ("extra.off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2 7 8\n", True),
    ("nul.off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n\0\0\0", False),
]


@pytest.mark.parametrize("name, data, drop_invalid", FIXED)
def test_fixed_bugs_stay_fixed(name: str, data: bytes, drop_invalid: bool) -> None:
    """The reproductions of bugs the fuzzing found that have been fixed."""
    run_case(name, data, {}, drop_invalid)


ISSUE_12 = ("count.ply", "short.ply", "huge.ply", "frac.ply", "extra.ply", "char.ply",
            "arabic.ply", "underscore.ply", "floatlist.ply", "mixed.ply")


@pytest.mark.parametrize("name, data, drop_invalid",
                         [case for case in FIXED if case[0] in ISSUE_12])
def test_issue_12_files_are_refused_or_read(name: str, data: bytes, drop_invalid: bool
                                            ) -> None:
    """Issue 12's malformed PLY files are refused; the binary one of mixed polygons reads
    (a triangle and a quad: three triangles)."""
    assert run_case(name, data, {}, drop_invalid) == ("ok" if name == "mixed.ply" else "error")
    if name == "mixed.ply":
        with tempfile.TemporaryDirectory() as folder:
            assert load_mesh(write_case(Path(folder), name, data, {})).faces.shape == (3, 3)


# --- the command line ----------------------------------------------------------------------

def cli_cases() -> list[tuple[str, bytes, dict[str, bytes]]]:
    """15 fuzzed files, the same every run: two seeds as they are (which must render), each
    seed mutated, and random bytes."""
    rng = random.Random(20240613)
    cases = [SEEDS["obj_mixed"], SEEDS["scene"]]
    seeds = list(SEEDS.values())
    while len(cases) < 13:
        name, data, extras = seeds[len(cases) % len(seeds)]
        ops = [(rng.choice(OP_KINDS), rng.randrange(2**16), rng.randrange(2**16),
                rng.choice(TOKENS)) for _ in range(rng.randint(1, 3))]
        cases.append((name, mutate(data, ops), extras))
    for suffix in (".ply", ".stl"):
        cases.append(("random" + suffix, rng.randbytes(200), {}))
    return cases


def render_case(case: tuple[str, bytes, dict[str, bytes]], folder: Path,
            options: tuple[str, ...] = ()) -> tuple[int | None, str | None]:
    """Render one fuzzed file with the command line (in this process: ``run_cli`` gives
    what a fresh interpreter would, warnings included): its exit status and what went wrong
    (None if nothing)."""
    name, data, extras = case
    folder.mkdir()
    path = write_case(folder, name, data, extras)
    out = folder / "out" / "out.png"
    out.parent.mkdir()
    # a small image: a fuzzed scene file may ask for a huge one
    try:
        proc = run_cli("render", str(path), "-o", str(out), "--resolution", "96,72",
                       *options, cwd=folder, timeout=120)
    except CliTimeout:
        return None, f"{name} {data!r}: no exit within 120 s"
    what = f"{name} {data!r}: exit {proc.returncode}, stderr {proc.stderr!r}"
    lines = proc.stderr.splitlines()
    if "Traceback" in proc.stderr:
        return proc.returncode, what
    if proc.returncode == 0:
        if any(not line.startswith(("polyshade: warning: ", "wrote ")) for line in lines):
            return 0, what + " (lines on stderr that are not polyshade's)"
        return 0, None if out.is_file() else what + " (and no out.png)"
    if proc.returncode == 2:
        if len(lines) != 1 or not lines[0].startswith("polyshade: error:"):
            return 2, what
        if out.exists() or list(out.parent.iterdir()):
            return 2, what + " (and an output was written)"
        return 2, None
    return proc.returncode, what


def test_cli_on_fuzzed_files(tmp_path: Path) -> None:
    """The command line on 15 fuzzed files: 0 and an image, or 2 with one error line and no
    image; never a traceback or another status."""
    cases = cli_cases()
    assert len(cases) == 15
    results = [render_case(case, tmp_path / f"case{k:02d}") for k, case in enumerate(cases)]
    problems = [problem for _, problem in results if problem is not None]
    assert not problems, "\n".join(problems)
    statuses = [status for status, _ in results]
    assert statuses.count(0) >= 2 and statuses.count(2) >= 2, statuses  # both paths taken


@pytest.mark.parametrize("name, data, drop_invalid", FIXED)
def test_cli_on_fixed_bugs(tmp_path: Path, name: str, data: bytes, drop_invalid: bool) -> None:
    """The fixed bugs' reproductions through the command line."""
    options = ("--drop-invalid",) if drop_invalid else ()
    _, problem = render_case((name, data, {}), tmp_path / "case", options)
    assert problem is None, problem

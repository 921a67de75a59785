"""The catalogue of bad and awkward inputs, and the script that writes docs/reliability.md.

Each ``Case`` builds its input files in a fresh folder and runs ``polyshade render`` on them;
``tests/cli/test_reliability.py`` asserts every expected outcome, and

    python tests/reliability.py            (or: make reliability)

runs the same cases and writes their actual outcomes to docs/reliability.md, followed by the
property, fuzz and fault tests of the suite (read from the test modules).
"""

from __future__ import annotations

import ast
import json
import os
import re
import struct
import subprocess
import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from conftest import REPO, SHARED_MESHES
from inprocess import run_cli

from polyshade_cli.io.temporaries import Writer, host_id, process_start, temporary_path

TRIANGLE = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"
PLY_HEADER = ("ply\nformat {fmt} 1.0\nelement vertex {nv}\nproperty float x\nproperty float y\n"
              "property float z\nelement face {nf}\nproperty list uchar int vertex_indices\n"
              "end_header\n")


@dataclass(frozen=True)
class Case:
    """One input class: ``build(folder)`` writes the files and returns the arguments after
    ``polyshade COMMAND`` (for ``render``, the output is appended); the run must exit with
    ``status``, and its stderr contain ``needle`` (on its one line when the status is 2)."""

    group: str
    name: str
    build: Callable[[Path], list[str]]
    status: int
    needle: str = ""
    shared: bool = False  # uses ../shared/meshes
    command: str = "render"  # or batch, compare, info: their arguments are build's alone


def text_file(name: str, text: str, *extra: str) -> Callable[[Path], list[str]]:
    def build(folder: Path) -> list[str]:
        (folder / name).write_text(text)
        return [str(folder / name), *extra]
    return build


def output_named(name: str) -> Callable[[Path], list[str]]:
    """A triangle rendered to ``name`` in the case's folder (the output the runner appends
    comes later on the command line and is overridden by this one)."""
    def build(folder: Path) -> list[str]:
        (folder / "t.obj").write_text(TRIANGLE)
        return [str(folder / "t.obj"), "--resolution", "8,8", "-o", str(folder / name)]
    return build


def beside_a_killed_writers_temporary(option: str, name: str) -> Callable[[Path], list[str]]:
    """A triangle rendered with ``option`` (``-o`` or ``--depfile``) naming ``name`` in the
    case's folder, where a writer of that file killed before (an exited process of this
    host) left its temporary: the run must remove it."""
    def build(folder: Path) -> list[str]:
        killed = subprocess.Popen(["sleep", "30"])
        start, _ = process_start(killed.pid)
        killed.kill()
        killed.wait()
        temporary_path(folder / name, Writer(host_id(), killed.pid, start)).touch()
        (folder / "t.obj").write_text(TRIANGLE)
        return [str(folder / "t.obj"), "--resolution", "8,8", option, str(folder / name)]
    return build


def bytes_file(name: str, data: bytes, *extra: str) -> Callable[[Path], list[str]]:
    def build(folder: Path) -> list[str]:
        (folder / name).write_bytes(data)
        return [str(folder / name), *extra]
    return build


def shared_file(name: str, *extra: str) -> Callable[[Path], list[str]]:
    return lambda folder: [str(SHARED_MESHES / name), *extra]


def scene_file(body: str, object_body: str = "") -> Callable[[Path], list[str]]:
    """A scene of ``body`` and one object, ``tri.obj`` (written next to it), with
    ``object_body`` added to the object."""
    def build(folder: Path) -> list[str]:
        (folder / "tri.obj").write_text(TRIANGLE)
        (folder / "scene.toml").write_text(
            body + '\n[[object]]\nmesh = "tri.obj"\n' + object_body + "\n")
        return [str(folder / "scene.toml")]
    return build


def scene_naming(target: Callable[[Path], Path]) -> Callable[[Path], list[str]]:
    """A scene whose one mesh is the path ``target(folder)`` makes."""
    def build(folder: Path) -> list[str]:
        path = target(folder)
        (folder / "scene.toml").write_text(f'[[object]]\nmesh = "{path}"\n')
        return [str(folder / "scene.toml")]
    return build


def binary_ply(vertices: list[tuple[float, float, float]], faces: list[list[float]],
               order: str = "<", element: str = "face", count: str = "B", index: str = "i"
               ) -> bytes:
    """A binary PLY of byte ``order``, its ``element`` lists of struct codes ``count`` and
    ``index``."""
    fmt = {"<": "binary_little_endian", ">": "binary_big_endian"}[order]
    types = {"B": "uchar", "i": "int", "f": "float"}
    head = PLY_HEADER.format(fmt=fmt, nv=len(vertices), nf=len(faces)).replace(
        "face", element).replace("uchar int", f"{types[count]} {types[index]}")
    body = b"".join(struct.pack(order + "3f", *v) for v in vertices)
    body += b"".join(struct.pack(f"{order}{count}{len(f)}{index}", len(f), *f) for f in faces)
    return head.encode() + body


PLY_ROWS = PLY_HEADER.format(fmt="ascii", nv=3, nf="{nf}") + "0 0 0\n1 0 0\n0 1 0\n"
PLY_FLAG = ("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
            "property float z\nproperty {t} flag\nelement face 2\n"
            "property list uchar int vertex_indices\nend_header\n"
            "0 0 0 {v}\n1 0 0 0\n0 1 0 0\n1 1 0 0\n3 0 1 2\n4 0 1 3 2\n")
MIXED_POLYGONS = ([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (2, 0, 0), (4, 0, 0),
                   (4, 2, 0), (3, 1.5, 0), (2, 2, 0)], [[0, 1, 3], [0, 1, 2, 3], [4, 5, 6, 7, 8]])
MIXED_STRIPS = ([(0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0), (2, 0, 0), (2, 1, 0), (3, 0, 0)],
                [[0, 1, 2, 3, 5], [4, 6, 5]])
def binary_ply_double_indices(index: float) -> bytes:
    """A binary PLY triangle whose ``list uchar double`` indices are 0, 1 and ``index``."""
    head = PLY_HEADER.format(fmt="binary_little_endian", nv=3, nf=1).replace(" int ", " double ")
    body = b"".join(struct.pack("<3f", *v) for v in [(0, 0, 0), (1, 0, 0), (0, 1, 0)])
    return head.encode() + body + struct.pack("<B3d", 3, 0.0, 1.0, index)


def depfile_on_material(folder: Path) -> list[str]:
    """An OBJ with its material library, and ``--depfile`` naming that library."""
    (folder / "m.mtl").write_text("newmtl red\nKd 1 0 0\n")
    (folder / "t.obj").write_text("mtllib m.mtl\nusemtl red\n" + TRIANGLE)
    return [str(folder / "t.obj"), "--depfile", str(folder / "m.mtl")]


def depfile_naming(mesh: str, output: str = "out.png") -> Callable[[Path], list[str]]:
    """A triangle OBJ named ``mesh`` rendered to ``output`` with ``--depfile``, both names
    in the case's folder."""
    def build(folder: Path) -> list[str]:
        (folder / mesh).write_text(TRIANGLE)
        return [str(folder / mesh), "-o", str(folder / output), "--depfile",
                str(folder / "out.d")]
    return build


def manifest_job(job: str, *folders: str) -> Callable[[Path], list[str]]:
    """A manifest ``m.toml`` of one ``[[job]]`` of the lines ``job`` beside a triangle
    ``t.obj`` and the empty ``folders``."""
    def build(folder: Path) -> list[str]:
        (folder / "t.obj").write_text(TRIANGLE)
        for name in folders:
            (folder / name).mkdir()
        (folder / "m.toml").write_text(f"[[job]]\nresolution = [8, 8]\n{job}\n")
        return [str(folder / "m.toml")]
    return build


def truncated_png(folder: Path) -> list[str]:
    """A render of a triangle (a PNG) and its first 60 bytes, whose end libpng also
    reports on file descriptor 2 (not seen here: ``test_compare.py`` checks it)."""
    (folder / "t.obj").write_text(TRIANGLE)
    run_cli("render", str(folder / "t.obj"), "-o", str(folder / "a.png"), "--resolution",
            "8,8", "--quiet")
    (folder / "cut.png").write_bytes((folder / "a.png").read_bytes()[:60])
    return [str(folder / "a.png"), str(folder / "cut.png")]


def texture_outside(folder: Path) -> list[str]:
    """A manifest in ``root/`` whose OBJ's MTL names a texture in the folder above."""
    (folder / "root").mkdir()
    (folder / "t.png").write_bytes(b"never read")
    (folder / "root" / "m.mtl").write_text("newmtl red\nKd 1 0 0\nmap_Kd ../t.png\n")
    (folder / "root" / "t.obj").write_text("mtllib m.mtl\nusemtl red\n" + TRIANGLE)
    (folder / "root" / "m.toml").write_text('[[job]]\ninput = "t.obj"\noutput = "o.png"\n'
                                            "resolution = [8, 8]\n")
    return [str(folder / "root" / "m.toml"), "--quiet"]


def batch_with_record(record: bytes | None) -> Callable[[Path], list[str]]:
    """A manifest ``m.toml`` of one triangle's image beside a record of the last runs
    holding ``record`` (None: a folder in its place)."""
    def build(folder: Path) -> list[str]:
        args = manifest_job('input = "t.obj"\noutput = "out.png"')(folder)
        path = folder / ".m.toml.polyshade-record.json"
        if record is None:
            path.mkdir()
        else:
            path.write_bytes(record)
        return args
    return build


def fifo(folder: Path) -> Path:
    os.mkfifo(folder / "pipe.ply")
    return folder / "pipe.ply"


def scheduler_file_fifo(folder: Path) -> list[str]:
    """A manifest of one triangle into ``out.png``, with ``--scheduler-file`` naming a
    FIFO (Dask would wait on it)."""
    (folder / "t.obj").write_text(TRIANGLE)
    (folder / "m.toml").write_text('[[job]]\ninput = "t.obj"\noutput = "out.png"\n')
    os.mkfifo(folder / "scheduler.json")
    return [str(folder / "m.toml"), "--scheduler-file", str(folder / "scheduler.json")]


def directory(folder: Path) -> Path:
    (folder / "dir.ply").mkdir()
    return folder / "dir.ply"


REPEATED_STL = (bytes(80) + struct.pack("<I", 100_000)
                + struct.pack("<12fH", 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0) * 100_000)
CUBE_QUADS = ("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
              "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n")
L_HEXAGON = "v 0 0 0\nv 2 0 0\nv 2 1 0\nv 1 1 0\nv 1 2 0\nv 0 2 0\nf 4 5 6 1 2 3\n"
BAD, AWKWARD, SCENE, OPTION, SAFETY = ("broken mesh files", "awkward but valid meshes",
                                       "scene files", "options and limits", "paths and safety")
QUIET, OBJ_INDICES, OFF_ROWS = ("library warnings and log lines while loading",
                                "OBJ texture-coordinate indices and number spelling",
                                "OFF rows against the counts line")
BATCH = "batches: templates, views, depfiles"
DEPFILE_NAMES = "depfiles: names GNU make reads"
FOREIGN, REFUSED, VALUES = ("internal errors and foreign lines (issue 24)",
                            "accepted what should be refused (issue 24)",
                            "one value, one meaning (issue 24)")
CLUSTER_OPTIONS = "batch: cluster options"
XYZ_ROWS = "0 0 0\n1 0 0\n0 1 0\n"
NOT_INTEGERS = "values of face index are not int integers"  # read_ply checks them first
COLOUR_PLY = PLY_HEADER.format(fmt="ascii", nv=4, nf=1).replace(
    "property float z\n", "property float z\nproperty uchar red\nproperty uchar green\n"
    "property uchar blue\n")
NORMAL_PLY = PLY_HEADER.format(fmt="ascii", nv=3, nf=1).replace(
    "property float z\n", "property float z\nproperty float nx\nproperty float ny\n"
    "property float nz\n")
OFF_TRIANGLE = "0 0 0\n1 0 0\n0 1 0\n"
TEMPORARIES = "temporaries of killed writers"
LONG_NAME, LONG_UTF8, LONG_DEPFILE = "a" * 246 + ".png", "é" * 125 + "x.png", "d" * 248 + ".d"

CASES = [
    Case(BAD, "empty PLY", bytes_file("e.ply", b""), 2, "e.ply: empty file"),
    Case(BAD, "empty OBJ", bytes_file("e.obj", b""), 2, "e.obj: empty file"),
    Case(BAD, "empty STL", bytes_file("e.stl", b""), 2, "e.stl: empty file"),
    Case(BAD, "empty OFF", bytes_file("e.off", b""), 2, "e.off: empty file"),
    Case(BAD, "OBJ without faces", text_file("v.obj", "v 0 0 0\nv 1 0 0\n"), 2,
         "v.obj: mesh has no faces"),
    Case(BAD, "PLY header without data",
         text_file("h.ply", PLY_HEADER.format(fmt="ascii", nv=3, nf=1)), 2,
         "header declares 3 vertices, file has 0"),
    Case(BAD, "truncated ASCII PLY (a face missing)",
         text_file("t.ply", PLY_HEADER.format(fmt="ascii", nv=3, nf=2)
                   + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"), 2, "header declares 2 faces, file has 1"),
    Case(BAD, "truncated binary PLY",
         bytes_file("t.ply", binary_ply([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [[0, 1, 2]])[:-5]),
         2, "t.ply: header declares 1 faces, file has 0"),
    Case(BAD, "NaN, Inf and 1e400 coordinates",
         text_file("n.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv nan 0 0\nv 1e400 0 0\n"
                   "f 1 2 3\nf 1 2 4\nf 1 2 5\n"), 2,
         "2 vertices have non-finite coordinates (NaN or Inf; --drop-invalid"),
    Case(BAD, "NaN coordinates with --drop-invalid",
         text_file("n.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv nan 0 0\nf 1 2 3\nf 1 2 4\n",
                   "--drop-invalid"), 0, "dropped 1 face using 1 vertex"),
    Case(BAD, "coordinates beyond 1e9",
         text_file("h.obj", "v 0 0 0\nv 1 0 0\nv 0 2e9 0\nf 1 2 3\n"), 2,
         "1 vertex has coordinates beyond +-1e+09"),
    Case(BAD, "out-of-range face index (PLY)",
         text_file("i.ply", PLY_HEADER.format(fmt="ascii", nv=3, nf=1)
                   + "0 0 0\n1 0 0\n0 1 0\n3 0 1 9\n"), 2,
         "1 face has vertex indices out of range"),
    Case(BAD, "out-of-range face index (OBJ)", text_file("i.obj", TRIANGLE + "f 1 2 7\n"), 2,
         "line 5: face index 7 out of range"),
    Case(BAD, "face index 0 (OBJ)", text_file("z.obj", TRIANGLE + "f 0 1 2\n"), 2,
         "a face index is 0"),
    Case(BAD, "garbage bytes (.ply)", bytes_file("g.ply", b"\x00\xff\x13garbage" * 20), 2,
         "g.ply: cannot read mesh"),
    Case(BAD, "garbage bytes (.obj)", bytes_file("g.obj", b"\x00\xff\x13garbage" * 20), 2,
         "binary data, not a text OBJ file"),
    Case(BAD, "garbage bytes (.stl)", bytes_file("g.stl", b"\x00\xff\x13garbage" * 20), 2,
         "g.stl:"),
    Case(BAD, "garbage bytes (.off)", bytes_file("g.off", b"\x00\xff\x13garbage" * 20), 2,
         "g.off:"),
    Case(BAD, "unknown extension", text_file("m.xyz", TRIANGLE), 2,
         "unsupported mesh format '.xyz'"),
    Case(BAD, "shared: bad_empty.ply", shared_file("bad_empty.ply"), 2, "empty file",
         shared=True),
    Case(BAD, "shared: empty_header_only.ply", shared_file("empty_header_only.ply"), 2,
         "mesh has no faces", shared=True),
    Case(BAD, "shared: bad_truncated_ascii.ply", shared_file("bad_truncated_ascii.ply"), 2,
         "header declares 224 faces, file has 117", shared=True),
    Case(BAD, "shared: bad_truncated_binary.ply", shared_file("bad_truncated_binary.ply"), 2,
         "header declares 96966 faces, file has 48483", shared=True),
    Case(BAD, "shared: bad_nan_coords.obj", shared_file("bad_nan_coords.obj"), 2,
         "5 vertices have non-finite coordinates", shared=True),
    Case(AWKWARD, "degenerate (zero-area) faces",
         text_file("d.obj", TRIANGLE + "f 1 1 2\nf 1 2 2\n", "--json"), 0,
         '"skipped_degenerate": 2'),
    Case(AWKWARD, "duplicate vertices", text_file("dup.obj", TRIANGLE + "v 0 0 0\nf 4 3 2\n"),
         0),
    Case(AWKWARD, "non-manifold edge (three faces on one edge)",
         text_file("nm.obj", TRIANGLE + "v 0 0 1\nv 0 0 -1\nf 1 2 4\nf 2 1 5\n"), 0),
    Case(AWKWARD, "inconsistent winding", text_file("w.obj", CUBE_QUADS.replace(
        "f 1 4 3 2", "f 1 2 3 4")), 0),
    Case(AWKWARD, "negative (relative) OBJ indices",
         text_file("neg.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n"), 0),
    Case(AWKWARD, "quads", text_file("q.obj", CUBE_QUADS), 0),
    Case(AWKWARD, "concave hexagon (ear clipping, not a fan)",
         text_file("l.obj", L_HEXAGON, "--json"), 0, '"input": 4'),
    Case(AWKWARD, "concave polygon in a PLY",
         text_file("l.ply", PLY_HEADER.format(fmt="ascii", nv=6, nf=1)
                   + "0 0 0\n2 0 0\n2 1 0\n1 1 0\n1 2 0\n0 2 0\n6 3 4 5 0 1 2\n"), 0),
    Case(AWKWARD, "OBJ with vn and vt",
         text_file("n.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\n"
                   "f 1/1/1 2/2/1 3/3/1\n"), 0),
    Case(AWKWARD, "OBJ naming a missing MTL file",
         text_file("m.obj", "mtllib nowhere.mtl\nusemtl red\n" + TRIANGLE), 0,
         "material library nowhere.mtl not found"),
    Case(AWKWARD, "shared: igea_tristrips.ply (triangle strips)",
         shared_file("igea_tristrips.ply", "--json"), 0, '"input": 268686', shared=True),
    Case(AWKWARD, "shared: concave_polygon.obj", shared_file("concave_polygon.obj"), 0,
         shared=True),
    Case(AWKWARD, "shared: pentagon_nonplanar.obj (missing MTL)",
         shared_file("pentagon_nonplanar.obj"), 0, "surface.mtl not found", shared=True),
    Case(AWKWARD, "shared: spider.obj (MTL with missing textures)", shared_file("spider.obj"),
         0, "texture maps are not applied", shared=True),
    Case(AWKWARD, "shared: bad_degenerate_faces.obj", shared_file("bad_degenerate_faces.obj"),
         0, shared=True),
    Case(AWKWARD, "shared: bad_flipped_faces.obj", shared_file("bad_flipped_faces.obj"), 0,
         shared=True),
    Case(AWKWARD, "shared: bad_nonmanifold_bunny_res4.ply",
         shared_file("bad_nonmanifold_bunny_res4.ply"), 0, shared=True),
    # PLY rows, numbers and lists (issue 12)
    Case(BAD, "PLY face list count contradicting its row (4 0 1 2 before a quad)",
         text_file("c.ply", PLY_ROWS.format(nf=2) + "4 0 1 2\n4 0 1 2 1\n"), 2,
         "line 13: face 0 has 4 values, its properties and list counts make 5"),
    Case(BAD, "PLY face list count contradicting its row (3 0 2)",
         text_file("c.ply", PLY_ROWS.format(nf=2) + "3 0 2\n3 0 1 2\n"), 2,
         "line 13: face 0 has 3 values"),
    Case(BAD, "PLY face list count contradicting its row (3 0 1 2 3)",
         text_file("c.ply", PLY_ROWS.format(nf=1) + "3 0 1 2 3\n"), 2,
         "line 13: face 0 has 5 values"),
    Case(BAD, "PLY list count beyond its type (3000000000 0 1 2)",
         text_file("c.ply", PLY_ROWS.format(nf=1) + "3000000000 0 1 2\n"), 2,
         "list count 3000000000 is not a uchar count"),
    Case(BAD, "fractional face index (ASCII PLY, 2.5)",
         text_file("f.ply", PLY_ROWS.format(nf=2) + "3 0 1 2.5\n4 0 1 2 1\n"), 2,
         "1 values of face index are not int integers (e.g. 2.5)"),
    Case(BAD, "fractional face index (binary PLY, list uchar float)",
         bytes_file("f.ply", binary_ply([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [[0, 1, 2.5]],
                                        index="f")), 2,
         "1 values of face index are not int integers (e.g. 2.5)"),
    Case(BAD, "extra value on a PLY vertex row",
         text_file("x.ply", PLY_ROWS.replace("1 0 0\n", "1 0 0 5\n").format(nf=1)
                   + "3 0 1 2\n"), 2, "line 11: vertex 1 has 4 values"),
    Case(BAD, "PLY value outside its type on trimesh's path (char 300)",
         text_file("t.ply", PLY_FLAG.format(t="char", v="300")), 2,
         "1 values of vertex flag are not char integers (e.g. 300)"),
    Case(BAD, "PLY value outside its type on trimesh's path (uchar -1)",
         text_file("t.ply", PLY_FLAG.format(t="uchar", v="-1")), 2,
         "1 values of vertex flag are not uchar integers (e.g. -1)"),
    Case(BAD, "PLY value outside its type on trimesh's path (int 1.5)",
         text_file("t.ply", PLY_FLAG.format(t="int", v="1.5")), 2,
         "1 values of vertex flag are not int integers (e.g. 1.5)"),
    Case(BAD, "Arabic-Indic digit in a PLY value",
         text_file("a.ply", PLY_ROWS.format(nf=1) + "3 0 1 \u0662\n"), 2,
         "line 13: '\u0662' is not an ASCII number"),
    Case(BAD, "1_0 in a PLY value",
         text_file("a.ply", PLY_ROWS.replace("1 0 0\n", "1_0 0 0\n").format(nf=1)
                   + "3 0 1 2\n"), 2, "line 11: '1_0' is not an ASCII number"),
    Case(BAD, "Arabic-Indic digits in a PLY element count",
         text_file("a.ply", PLY_ROWS.replace("vertex 3", "vertex \u0663").format(nf=1)
                   + "3 0 1 2\n"), 2,
         "header: element 'vertex' count '\u0663' is not an ASCII number"),
    Case(BAD, "1_0 in a PLY element count",
         text_file("a.ply", PLY_ROWS.format(nf="0_1") + "3 0 1 2\n"), 2,
         "header: element 'face' count '0_1' is not an ASCII number"),
    Case(AWKWARD, "binary PLY of a triangle, a quad and a concave pentagon (little endian)",
         bytes_file("m.ply", binary_ply(*MIXED_POLYGONS), "--json"), 0, '"input": 6'),
    Case(AWKWARD, "binary PLY of a triangle, a quad and a concave pentagon (big endian)",
         bytes_file("m.ply", binary_ply(*MIXED_POLYGONS, order=">"), "--json"), 0,
         '"input": 6'),
    Case(AWKWARD, "binary PLY tristrips of different lengths",
         bytes_file("s.ply", binary_ply(*MIXED_STRIPS, element="tristrips", count="i"),
                    "--json"), 0, '"input": 4'),
    Case(QUIET, "ASCII PLY face index nan",
         text_file("n.ply", PLY_HEADER.format(fmt="ascii", nv=3, nf=1) + XYZ_ROWS
                   + "3 0 1 nan\n"), 2, NOT_INTEGERS),
    Case(QUIET, "ASCII PLY face index 1e30",
         text_file("b.ply", PLY_HEADER.format(fmt="ascii", nv=3, nf=1) + XYZ_ROWS
                   + "3 0 1 1e30\n"), 2, NOT_INTEGERS),
    Case(QUIET, "binary PLY list uchar double vertex_indices holding a NaN",
         bytes_file("d.ply", binary_ply_double_indices(float("nan"))), 2, NOT_INTEGERS),
    Case(QUIET, "STL with an inf vertex",
         text_file("i.stl", "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n"
                   "vertex 1 0 0\nvertex 0 1 inf\nendloop\nendfacet\nendsolid x\n"), 2,
         "1 vertex has non-finite coordinates"),
    Case(QUIET, "truncated ASCII PLY with colours (trimesh logs 'unable to convert colors!')",
         text_file("c.ply", COLOUR_PLY + "0 0 0 255 0 0\n1 0 0 0 255 0\n0 1 0 0 0 255\n"
                   "1 1 1 0 0\n"), 2, "header declares 4 vertices, file has 3"),
    Case(QUIET, "PLY normals holding inf",
         text_file("n.ply", NORMAL_PLY + "0 0 0 0 0 inf\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n",
                   "--json"), 0, "1 stored vertex normal is not finite; computed instead"),
    Case(QUIET, "OBJ vn holding inf",
         text_file("n.obj", TRIANGLE.replace("f 1 2 3", "vn 0 0 inf\nf 1//1 2//1 3//1")), 0,
         "3 stored vertex normals are not finite; computed instead"),
    Case(OBJ_INDICES, "OBJ corners naming vt without any vt",
         text_file("t.obj", TRIANGLE.replace("f 1 2 3", "f 1/1 2/2 3/3")), 2,
         "line 4: face index 1 out of range (the file has 0 texture coordinates by then)"),
    Case(OBJ_INDICES, "OBJ relative vt index before the first vt (1/-5)",
         text_file("t.obj", TRIANGLE.replace("f 1 2 3", "vt 0 0\nf 1/-5 2/1 3/1")), 2,
         "line 5: face index -5 out of range (the file has 1 texture coordinates by then)"),
    Case(OBJ_INDICES, "OBJ face index in Arabic-Indic digits",
         text_file("a.obj", TRIANGLE.replace("f 1 2 3", "f 1 2 \u0663")), 2,
         "line 4: bad face corner"),
    Case(OBJ_INDICES, "OBJ face index 1_0",
         text_file("u.obj", TRIANGLE * 4 + "f 1 2 1_0\n"), 2, "bad face corner '1_0'"),
    Case(OFF_ROWS, "OFF header claiming more faces than the file holds",
         text_file("f.off", "OFF\n3 5 0\n" + OFF_TRIANGLE + "3 0 1 2\n"), 2,
         "header declares 3 vertices and 5 faces (8 rows), file has 4 rows"),
    Case(OFF_ROWS, "OFF header claiming more vertices than the file holds",
         text_file("v.off", "OFF\n4 1 0\n" + OFF_TRIANGLE + "3 0 1 2\n"), 2,
         "header declares 4 vertices and 1 faces (5 rows), file has 4 rows"),
    Case(OFF_ROWS, "OFF face row whose count contradicts the row",
         text_file("c.off", "OFF\n3 1 0\n" + OFF_TRIANGLE + "4 0 1 2\n"), 2,
         "line 6: face of 4 vertices lists 3 indices"),
    Case(OFF_ROWS, "OFF face row with extra tokens",
         text_file("e.off", "OFF\n3 1 0\n" + OFF_TRIANGLE + "3 0 1 2 7 8\n"), 2,
         "line 6: face of 3 vertices has 2 numbers after its indices"),
    Case(OFF_ROWS, "OFF rows after the last face",
         text_file("r.off", "OFF\n3 1 0\n" + OFF_TRIANGLE + "3 0 1 2\n3 0 1 2\n"), 2,
         "line 7: more rows than the header declares"),
    Case(OFF_ROWS, "OFF with trailing NUL bytes",
         bytes_file("z.off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n\0\0\0"), 2,
         "binary data (NUL bytes), not a text OFF file"),
    Case(OFF_ROWS, "COFF with comments, blank lines, a polygon and face colours",
         text_file("ok.off", "# made by hand\nCOFF\n\n4 2 0\n0 0 0 255 0 0 255\n"
                   "1 0 0 0 255 0 255\n1 1 0 0 0 255 255\n0 1 0 9 9 9 255\n# faces\n"
                   "4 0 1 2 3 255 0 0\n3 0 2 3 0.5 0.5 0.5 1\n", "--json"), 0,
         '"input": 3'),
    Case(SCENE, "unknown key", scene_file("[render]\nresolutoin = [4, 4]"), 2,
         "unknown key [render] resolutoin"),
    Case(SCENE, "wrong type", scene_file('[render]\nresolution = "big"'), 2,
         "[render] resolution"),
    Case(SCENE, "negative resolution", scene_file("[render]\nresolution = [-4, 4]"), 2,
         "[render] resolution"),
    Case(SCENE, "ns < 0", scene_file("", object_body="[object.material]\nns = -1"), 2,
         "object[1].material.ns"),
    Case(SCENE, "zero-length light direction",
         scene_file('[[light]]\ntype = "directional"\ndirection = [0, 0, 0]'), 2,
         "light[1].direction"),
    Case(SCENE, "view-up parallel to the view direction",
         scene_file("[camera]\nposition = [0, 0, 5]\nfocal_point = [0, 0, 0]\n"
                    "view_up = [0, 0, 1]"), 2, "[camera] view_up"),
    Case(SCENE, "camera at its focal point",
         scene_file("[camera]\nposition = [1, 2, 3]\nfocal_point = [1, 2, 3]"), 2,
         "[camera] position"),
    Case(SCENE, "invalid TOML", text_file("s.toml", "[render\n"), 2, "invalid TOML"),
    Case(OPTION, "--resolution 100000,100000", text_file("t.obj", TRIANGLE, "--resolution",
                                                         "100000,100000"), 2, "--resolution"),
    Case(OPTION, "more pixels than --max-pixels",
         text_file("t.obj", TRIANGLE, "--resolution", "16000,16000"), 2, "--max-pixels"),
    Case(OPTION, "an option's value out of range",
         text_file("t.obj", TRIANGLE, "--material", "ns=-1"), 2, "--material"),
    Case(OPTION, "NaN for a ranged number (--crease-angle, --camera-view-angle)",
         text_file("t.obj", TRIANGLE, "--crease-angle", "nan"), 2, "--crease-angle"),
    Case(OPTION, "NaN for the field of view, with no camera position given",
         text_file("t.obj", TRIANGLE, "--camera-view-angle", "nan"), 2, "--camera-view-angle"),
    Case(OPTION, "a 5,000-digit --resolution",
         text_file("t.obj", TRIANGLE, "--resolution", "9" * 5000 + ",10"), 2, "--resolution"),
    Case(OPTION, "a 5,000-digit integer option",
         text_file("t.obj", TRIANGLE, "--threads", "9" * 5000), 2, "--threads"),
    Case(OPTION, "Arabic-Indic digits in a number",
         text_file("t.obj", TRIANGLE, "--crease-angle", "\u0661\u0660"), 2, "--crease-angle"),
    Case(OPTION, "1_0 (Python's digit separator) in a number",
         text_file("t.obj", TRIANGLE, "--background", "0.1_0,0,0"), 2, "--background"),
    Case(OPTION, "an output file name longer than the file system takes",
         output_named("a" * 300 + ".png"), 2, "File name too long"),
    Case(OPTION, "an output file name just within the file system's 255 bytes",
         output_named("a" * 251 + ".png"), 0),
    Case(SAFETY, "mesh path is a directory", scene_naming(directory), 2,
         "mesh is not a regular file"),
    Case(SAFETY, "mesh path is a FIFO (not opened: it would block)", scene_naming(fifo), 2,
         "mesh is not a regular file"),
    Case(SAFETY, "mesh path is a device", scene_naming(lambda folder: Path("/dev/zero")), 2,
         "mesh is not a regular file"),
    Case(SAFETY, "missing mesh", text_file("s.toml", '[[object]]\nmesh = "gone.ply"\n'), 2,
         "mesh file not found"),
    Case(SAFETY, "missing input path", lambda folder: [str(folder / "gone.ply")], 2,
         "no such file"),
    # adversarial cost: each is refused or rendered in about the time of an ordinary input
    Case(AWKWARD, "one triangle repeated 10^5 times (binary STL: 3N coincident vertices)",
         bytes_file("same.stl", REPEATED_STL), 0),
    Case(AWKWARD, "one triangle and its reverse repeated 5 x 10^4 times over 3 vertices",
         text_file("same.obj", TRIANGLE + "f 1 3 2\nf 1 2 3\n" * 50_000), 0),
    Case(SCENE, "a dotted table header 50,000 levels deep",
         text_file("s.toml", "[" + ".".join(["a"] * 50_000) + "]\n"), 2,
         "invalid TOML: nested deeper than 32 levels"),
    Case(SCENE, "a scene file larger than 1 MiB",
         text_file("s.toml", '[[object]]\nmesh = "gone.ply"\n' + "#\n" * (1 << 19)), 2,
         "invalid TOML: larger than 1 MiB"),
    Case(BATCH, "an unknown field in the output template", output_named("{modle}.png"), 2,
         "unknown field {modle}"),
    Case(BATCH, "a format spec that does not apply", output_named("{model:d}.png"), 2,
         "cannot format model"),
    Case(BATCH, "two shadings into one file", text_file("t.obj", TRIANGLE, "--shading",
                                                         "flat,phong"), 2, "would both write"),
    Case(BATCH, "a turntable into one file", text_file("t.obj", TRIANGLE, "--turntable", "3"),
         2, "put {view} in the output name"),
    Case(BATCH, "--turntable 0", text_file("t.obj", TRIANGLE, "--turntable", "0"), 2,
         "--turntable"),
    Case(BATCH, "--view of a bare mesh", text_file("t.obj", TRIANGLE, "--view", "front"), 2,
         "a mesh has no views"),
    Case(BATCH, "two [[view]] tables of one name",
         scene_file("[[view]]\nname = 'a'\n[[view]]\nname = 'a'\n"), 2,
         "is already the name of view[1]"),
    Case(BATCH, "--depfile naming the input's material library", depfile_on_material, 2,
         "is also a file the run reads"),
    Case(TEMPORARIES, "an output name of 250 bytes, a killed writer's temporary beside it",
         beside_a_killed_writers_temporary("-o", LONG_NAME), 0),
    Case(TEMPORARIES, "an output name of 255 bytes of 2-byte characters, a killed writer's "
         "temporary beside it", beside_a_killed_writers_temporary("-o", LONG_UTF8), 0),
    Case(TEMPORARIES, "a --depfile name of 250 bytes, a killed writer's temporary beside it",
         beside_a_killed_writers_temporary("--depfile", LONG_DEPFILE), 0),
    Case(DEPFILE_NAMES, "a ';' in an input's name with --depfile",
         depfile_naming("ico.obj;touch${IFS}PWNED;x.obj"), 2, "';' would start a recipe"),
    Case(DEPFILE_NAMES, "'=' in an input's name with --depfile", depfile_naming("a=b.obj"), 2,
         "'=' would make a variable assignment"),
    Case(DEPFILE_NAMES, "a tab in the output's name with --depfile",
         depfile_naming("t.obj", "a\tb.png"), 2, "'\\t': a control character"),
    Case(FOREIGN, "a NUL in a manifest's output path", manifest_job(
        'input = "t.obj"\noutput = "o\\u0000.png"'), 2,
         r"job[1].output: 'o\x00.png': a control character (U+0000) in a path",
         command="batch"),
    Case(FOREIGN, "a truncated PNG", truncated_png, 2, "cut.png: cannot read image: ",
         command="compare"),
    Case(REFUSED, "--threshold nan", lambda folder: [*truncated_png(folder)[:1] * 2,
                                                     "--threshold", "nan"], 2,
         "--threshold", command="compare"),
    Case(REFUSED, "a glob that matches folders only", manifest_job(
        'input = "*/"\noutput = "o/{model}.png"', "sub"), 2,
         "job[1].input: '*/' matches no file, only 1 folder", command="batch"),
    Case(REFUSED, "a manifest view name --view refuses", manifest_job(
        'input = "t.obj"\noutput = "o/{view}.png"\nview = "a b"'), 2,
         "job[1].view: expected a view name", command="batch"),
    Case(REFUSED, "an MTL's map_Kd outside the manifest's folder (textures are never read)",
         texture_outside, 0, command="batch"),
    Case(REFUSED, "OFF vertex row with an extra number",
         text_file("x.off", "OFF\n3 1 0\n0 0 0 7\n1 0 0\n0 1 0\n3 0 1 2\n"), 2,
         "line 3: vertex row of 4 numbers, expected 3 (OFF: x y z)"),
    Case(VALUES, "[camera] up = \"z\" (as --up z)", scene_file('[camera]\nup = "z"'), 0),
]

# work bounded up front, planning refusals, repeated warnings (issue 24, classes 6 and 7)
BOUNDS = "bounds: work, planning and repeated warnings"


def manifest_of(jobs: str) -> Callable[[Path], list[str]]:
    """A manifest ``m.toml`` of ``jobs`` beside the triangle ``t.obj``: ``batch``'s
    arguments."""
    def build(folder: Path) -> list[str]:
        (folder / "t.obj").write_text(TRIANGLE)
        (folder / "m.toml").write_text(jobs)
        return [str(folder / "m.toml")]
    return build


CASES += [
    Case(BOUNDS, "--samples 16 at 4096x4096 (4.3 G samples: minutes of work)",
         text_file("t.obj", TRIANGLE, "--samples", "16", "--resolution", "4096,4096"), 2,
         "more than --max-samples"),
    Case(BOUNDS, "a scene file's samples = 16 at --resolution 4096,4096",
         lambda folder: [*scene_file("[render]\nsamples = 16\n")(folder), "--resolution",
                         "4096,4096"], 2, "more than --max-samples"),
    Case(BOUNDS, "a job's tolerance with Phong alone",
         manifest_of('[[job]]\ninput = "t.obj"\noutput = "o/a.png"\nshading = "phong"\n'
                     'tolerance = 2\n'), 2, "job[1]: tolerance: applies to", command="batch"),
    Case(BOUNDS, "one job's file in the folder another job's file would need",
         manifest_of('[[job]]\ninput = "t.obj"\noutput = "new/a.png"\n'
                     '[[job]]\ninput = "t.obj"\noutput = "new/a.png/b.png"\n'), 2,
         "would be both a file and the folder of", command="batch"),
    Case(BOUNDS, "2,000 missing mtllib libraries (counted in one line)",
         text_file("t.obj", "".join(f"mtllib m{k}.mtl\n" for k in range(2000)) + TRIANGLE),
         0, "... and 1,997 more: missing material library"),
    Case(CLUSTER_OPTIONS, "--scheduler-file naming a FIFO", scheduler_file_fifo, 2,
         "scheduler.json: not a regular file", command="batch"),
]


# what the independent review of issue 24's fixes found: files compared by identity, make's
# archive groups, texture names with spaces, control characters a glob or a scene brings
REVIEW = "review of issue 24's fixes"
RERUN = "reruns: the record beside a manifest (issue 26)"


def through_a_symlinked_folder(option: str, name: str) -> Callable[[Path], list[str]]:
    """A scene ``w/link/scene.toml`` (``link`` a symlink to ``real/sub``) naming
    ``../m.obj``, whose MTL ``m.mtl`` is beside it in ``real``: rendered with ``option``
    naming ``real/NAME``."""
    def build(folder: Path) -> list[str]:
        (folder / "real" / "sub").mkdir(parents=True)
        (folder / "w").mkdir()
        (folder / "w" / "link").symlink_to(folder / "real" / "sub")
        (folder / "real" / "m.mtl").write_text("newmtl red\nKd 1 0 0\n")
        (folder / "real" / "m.obj").write_text("mtllib m.mtl\nusemtl red\n" + TRIANGLE)
        (folder / "real" / "sub" / "scene.toml").write_text('[[object]]\nmesh = "../m.obj"\n')
        return [str(folder / "w" / "link" / "scene.toml"), option, str(folder / "real" / name)]
    return build


def obj_with_mtl(mtllib: str, libraries: list[str], statement: str = ""
                 ) -> Callable[[Path], list[str]]:
    """A triangle OBJ ``t.obj`` whose ``mtllib`` statement is ``mtllib``, the material
    ``libraries`` it names (holding ``statement``) and the files ``statement`` names, with
    ``--depfile out.d``."""
    def build(folder: Path) -> list[str]:
        for library in libraries:
            (folder / library).write_text(f"newmtl red\nKd 1 0 0\n{statement}\n")
        (folder / "t.obj").write_text(f"mtllib {mtllib}\nusemtl red\n" + TRIANGLE)
        return [str(folder / "t.obj"), "--depfile", str(folder / "out.d")]
    return build


def texture_named_with_a_space(folder: Path) -> list[str]:
    """An MTL's ``map_Kd -s 1 1 1 my tex.png``, and ``--depfile`` naming that texture."""
    (folder / "my tex.png").write_bytes(b"not read")
    return [*obj_with_mtl("m.mtl", ["m.mtl"], "map_Kd -s 1 1 1 my tex.png")(folder)[:2],
            str(folder / "my tex.png")]


def scene_mesh_in_a_batch(folder: Path) -> list[str]:
    """A manifest whose job renders a scene file naming ``m\\u0001.obj`` (which exists)."""
    (folder / "m\x01.obj").write_text(TRIANGLE)
    (folder / "s.toml").write_text('[[object]]\nmesh = "m\\u0001.obj"\n')
    return manifest_of('[[job]]\ninput = "s.toml"\noutput = "o/s.png"\n')(folder)


def glob_matching(name: str) -> Callable[[Path], list[str]]:
    """A manifest whose job's glob ``g/*.obj`` matches ``g/NAME.obj``."""
    def build(folder: Path) -> list[str]:
        (folder / "g").mkdir()
        (folder / "g" / f"{name}.obj").write_text(TRIANGLE)
        return manifest_of('[[job]]\ninput = "g/*.obj"\noutput = "o/{model}.png"\n')(folder)
    return build


CASES += [
    Case(REVIEW, "--depfile naming the mesh a scene reads through a symlinked folder and ..",
         through_a_symlinked_folder("--depfile", "m.obj"), 2, "is also a file the run reads"),
    Case(REVIEW, "--depfile naming the MTL of that mesh",
         through_a_symlinked_folder("--depfile", "m.mtl"), 2, "is also a file the run reads"),
    Case(REVIEW, "mtllib a(b.mtl c) with --depfile (make reads a(b.mtl) a(c))",
         obj_with_mtl("a(b.mtl c)", ["a(b.mtl", "c)"]), 2, "would name archive members"),
    Case(REVIEW, "map_Kd -s 1 1 1 my tex.png, --depfile naming my tex.png",
         texture_named_with_a_space, 2, "is also a file the run reads"),
    Case(REVIEW, "a manifest's glob matching a name with a line break",
         glob_matching("a\nb"), 2, "a control character (U+000A) in a path", command="batch"),
    Case(REVIEW, "a manifest's glob matching a name with DEL",
         glob_matching("a\x7fb"), 2, "a control character (U+007F) in a path",
         command="batch"),
    Case(REVIEW, "a batch job's scene naming the mesh m\\u0001.obj", scene_mesh_in_a_batch, 2,
         "its mesh 'DIR/m\\x01.obj': a control character (U+0001)", command="batch"),
    Case(REVIEW, "an output folder whose name is not UTF-8 (OpenImageIO takes UTF-8 only)",
         output_named("q\udcff/a.png"), 2, "OpenImageIO takes folder names in UTF-8 only"),
    Case(RERUN, "a corrupt record of the last runs (every image renders, one warning)",
         batch_with_record(b'{"format": 1, "outputs": {"o/t.png": '), 0,
         "the record of the last runs is unreadable", command="batch"),
    Case(RERUN, "a record nested 100,000 deep (JSON's recursion limit)",
         batch_with_record(b"[" * 100_000), 0, "the record of the last runs is unreadable",
         command="batch"),
    Case(RERUN, "a folder where the record is (read and written: two warnings)",
         batch_with_record(None), 0, "cannot write the record of this run",
         command="batch"),
]


@dataclass(frozen=True)
class Outcome:
    """What a run did: exit status, stderr lines (the folder's path replaced by ``DIR``),
    and whether the output file was written."""

    status: int
    lines: tuple[str, ...]
    wrote: bool


def run_case(case: Case, folder: Path) -> Outcome:
    """Build ``case`` in ``folder`` and run the CLI on it in this process (``run_cli``:
    stderr with the warnings a fresh interpreter would print)."""
    args = case.build(folder)
    out = Path(args[args.index("-o") + 1]) if "-o" in args else folder / "out.png"
    argv = [case.command, *args]
    if case.command == "render":
        argv += [] if "-o" in args else ["-o", str(out)]  # the case may name its own
        argv += [] if "--resolution" in args else ["--resolution", "32,24"]
    proc = run_cli(*argv)
    status = proc.returncode
    lines = [line.replace(str(folder), "DIR") for line in proc.stderr.splitlines()
             if not line.startswith("wrote ")]
    if "--json" in argv and status == 0:
        counts = json.loads(proc.stdout)["triangles"]
        lines.append("triangles: " + json.dumps(counts))
    return Outcome(status, tuple(lines), os.path.exists(out))  # False for names too long


def test_functions(path: Path) -> list[tuple[str, str, str]]:
    """(name, first docstring line, hypothesis examples) of the property tests (those with
    ``@given``) in a test module."""
    tree = ast.parse(path.read_text())
    found = []
    for node in tree.body:
        if not isinstance(node, ast.FunctionDef) or not node.name.startswith("test"):
            continue
        decorators = [ast.unparse(d) for d in node.decorator_list]
        if not any(d.startswith("given") for d in decorators):
            continue
        examples = re.search(r"max_examples=(?:examples\()?(\d+)", " ".join(decorators))
        doc = (ast.get_docstring(node) or "").split("\n\n")[0].replace("\n", " ")
        found.append((node.name, doc, examples.group(1) if examples else "100"))
    return found


def report() -> str:
    """docs/reliability.md: every case's outcome, then the suite's property tests."""
    rows = ["# Reliability", "",
            "Made by `make reliability` (`tests/reliability.py`) from the catalogue that "
            "`tests/cli/test_reliability.py` asserts. Each case is one run of `polyshade render "
            "INPUT -o out.png`, or of the command its name begins with; `DIR` stands for "
            "the folder of the case's files. Exit status 2 "
            "means one line on stderr naming the file and the problem, no traceback, and no "
            "output written (an existing one is left untouched).", ""]
    group = None
    for case in CASES:
        if case.group != group:
            group = case.group
            rows += ["", f"## {group[0].upper()}{group[1:]}", "",
                     "| input | exit | output written | stderr |", "|---|---|---|---|"]
        if case.shared and not SHARED_MESHES.is_dir():
            rows.append(f"| {case.name} | not run: ../shared/meshes absent | | |")
            continue
        with tempfile.TemporaryDirectory() as tmp:
            outcome = run_case(case, Path(tmp))
        text = "<br>".join(f"`{line}`".replace("|", "\\|") for line in outcome.lines)
        text = text.replace(str(SHARED_MESHES), "../shared/meshes") or "(nothing)"
        name = case.name if case.command == "render" else f"{case.command}: {case.name}"
        rows.append(f"| {name} | {outcome.status} | {'yes' if outcome.wrote else 'no'} | "
                    f"{text} |")
    rows += ["", "## Property, fuzz and fault tests", "",
             "Generated inputs, run by `make test` with the number of examples given (hypothesis "
             "keeps the failing examples it finds in its database and replays them first).", "",
             "| test | examples | what it checks |", "|---|---|---|"]
    for path in sorted((REPO / "tests").rglob("test_*.py")):
        shown = path.relative_to(REPO / "tests").as_posix()
        for name, doc, examples in test_functions(path):
            rows.append(f"| `{shown}::{name}` | {examples} | {doc} |")
    rows += ["", "Faults, tested in `tests/cli/test_cli.py`: SIGTERM and SIGINT in the middle "
             "of a batch (exit 143 / 130, no partial or temporary file), four processes writing "
             "one output at once (one complete file, byte-identical to a single writer's), "
             "internal errors (exit 1, one line, the traceback only with `--debug`); in "
             "`tests/cli/test_signals.py`: signals at seeded random moments of `render`, "
             "`batch` and `batch --workers 2` (one line, only complete images, no process "
             "left); in `tests/io/test_temporaries.py`: concurrent runs writing one output and "
             "a worker killed while it writes a long name; in `tests/cli/test_depfile.py`: "
             "names through GNU make; in `tests/cli/test_cli_property.py`: identical PNG and "
             "EXR bytes across thread counts and chunk sizes.", ""]
    return "\n".join(rows)


if __name__ == "__main__":
    sys.path.insert(0, str(REPO))
    target = REPO / "docs" / "reliability.md"
    target.write_text(report())
    print(f"wrote {target}")

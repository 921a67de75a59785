"""Tests of polyshade_cli.io.mesh: reading meshes, their normals and colours, and refusing bad
files with one-line messages."""

from __future__ import annotations

import os
import struct
from pathlib import Path

import numpy as np
import pytest
from conftest import shared

from polyshade_cli.errors import InputError
from polyshade_cli.io.mesh import SUPPORTED_MESH_SUFFIXES, load_mesh
from polyshade_cli.io.meshdata import MeshData


def load_error(path: Path) -> str:
    """The message of the InputError that loading ``path`` raises."""
    with pytest.raises(InputError) as caught:
        load_mesh(path)
    message = str(caught.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: ")
    return message


def write_ply(path: Path, vertices: list[str], faces: list[str], properties: str) -> Path:
    """An ASCII PLY with the given vertex property lines and data rows."""
    header = [
        "ply",
        "format ascii 1.0",
        f"element vertex {len(vertices)}",
        *properties.strip().splitlines(),
        f"element face {len(faces)}",
        "property list uchar int vertex_indices",
        "end_header",
    ]
    path.write_text("\n".join(header + vertices + faces) + "\n")
    return path


XYZ = "property float x\nproperty float y\nproperty float z"


def check_arrays(mesh: MeshData) -> None:
    """The dtypes and shapes MeshData promises."""
    assert mesh.vertices.dtype == np.float64 and mesh.vertices.shape[1] == 3
    assert mesh.faces.dtype == np.int64 and mesh.faces.shape[1] == 3
    assert mesh.faces.min() >= 0 and mesh.faces.max() < len(mesh.vertices)
    if mesh.normals is not None:
        assert mesh.normals.dtype == np.float64 and mesh.normals.shape == mesh.vertices.shape
    if mesh.colors is not None:
        assert mesh.colors.dtype == np.float32 and mesh.colors.shape == mesh.vertices.shape


# --- normals from the file ---------------------------------------------------------------


def test_obj_vn_normals_are_the_files() -> None:
    path = shared("suzanne.obj")
    mesh = load_mesh(path)
    check_arrays(mesh)
    lines = path.read_text().splitlines()
    v = np.array([line.split()[1:4] for line in lines if line.startswith("v ")], dtype=float)
    vn = np.array([line.split()[1:4] for line in lines if line.startswith("vn ")], dtype=float)
    # suzanne's faces are `f a//a`, so trimesh keeps vertex i with normal i
    np.testing.assert_array_equal(mesh.vertices, v)
    np.testing.assert_array_equal(mesh.normals, vn)
    assert len(mesh.faces) == 968  # 468 quads and 32 triangles, fan-triangulated
    assert mesh.colors is None


def test_ply_normals_are_the_files() -> None:
    path = shared("horse.ply")
    mesh = load_mesh(path)
    check_arrays(mesh)
    data = path.read_bytes()
    start = data.index(b"end_header\n") + len(b"end_header\n")
    # binary little-endian, vertex properties x y z nx ny nz as float32
    raw = np.frombuffer(data, dtype="<f4", count=48485 * 6, offset=start).reshape(-1, 6)
    np.testing.assert_array_equal(mesh.vertices, raw[:, :3])
    np.testing.assert_array_equal(mesh.normals, raw[:, 3:])
    assert mesh.faces.shape == (96966, 3)


def test_mesh_without_normals_or_colours() -> None:
    mesh = load_mesh(shared("bunny.ply"))
    check_arrays(mesh)
    assert mesh.vertices.shape == (35947, 3)
    assert mesh.faces.shape == (69451, 3)
    assert mesh.normals is None
    assert mesh.colors is None


def test_obj_parts_without_vn_get_zero_normals(tmp_path: Path) -> None:
    path = tmp_path / "mixed.obj"
    path.write_text(
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvn 0 0 1\n"
        "usemtl a\nf 1//1 2//1 3//1\nusemtl b\nf 1 2 4\n"
    )
    mesh = load_mesh(path)
    check_arrays(mesh)
    with_normal = mesh.normals.any(axis=1)
    # trimesh splits the parts by material, each with its own copies of the vertices
    assert with_normal.sum() == 3
    np.testing.assert_array_equal(mesh.normals[with_normal], [[0, 0, 1]] * 3)
    corners = mesh.vertices[mesh.faces]
    assert {tuple(map(tuple, c)) for c in corners} == {
        ((0, 0, 0), (1, 0, 0), (0, 1, 0)),
        ((0, 0, 0), (1, 0, 0), (0, 0, 1)),
    }


# --- colours -------------------------------------------------------------------------------


def test_vertex_colours_decoded_from_srgb(tmp_path: Path) -> None:
    props = XYZ + "\nproperty uchar red\nproperty uchar green\nproperty uchar blue"
    path = write_ply(
        tmp_path / "c.ply",
        ["0 0 0 255 128 0", "1 0 0 10 11 200", "0 1 0 1 2 3"],
        ["3 0 1 2"],
        props,
    )
    colors = load_mesh(path).colors
    assert colors.dtype == np.float32
    assert colors[0, 0] == 1.0
    assert colors[0, 1] == pytest.approx(0.21586, abs=1e-5)  # ((128/255 + .055) / 1.055)^2.4
    assert colors[0, 2] == 0.0
    assert colors[1, 0] == pytest.approx(10 / 255 / 12.92, rel=1e-6)  # linear segment
    assert colors[2, 2] == pytest.approx(3 / 255 / 12.92, rel=1e-6)


def test_colour_ply_binary_and_ascii_agree() -> None:
    binary = load_mesh(shared("vertex_colors_binary.ply"))
    ascii_ = load_mesh(shared("vertex_colors_ascii.ply"))
    check_arrays(binary)
    np.testing.assert_allclose(binary.vertices, ascii_.vertices, atol=1e-6)  # ASCII: 6 digits
    np.testing.assert_array_equal(binary.faces, ascii_.faces)
    np.testing.assert_array_equal(binary.colors, ascii_.colors)
    assert len(np.unique(binary.colors, axis=0)) == 20
    assert binary.colors.min() >= 0.0 and binary.colors.max() <= 1.0


# --- other formats -------------------------------------------------------------------------


def write_binary_stl(path: Path, triangles: np.ndarray) -> Path:
    """A binary STL of (n, 3, 3) corner positions (facet normals left zero)."""
    records = b"".join(
        struct.pack("<12fH", 0, 0, 0, *tri.reshape(-1).tolist(), 0) for tri in triangles
    )
    path.write_bytes(b"\0" * 80 + struct.pack("<I", len(triangles)) + records)
    return path


def test_stl_soup_is_welded(tmp_path: Path) -> None:
    square = np.array([[[0, 0, 0], [1, 0, 0], [1, 1, 0]], [[0, 0, 0], [1, 1, 0], [0, 1, 0]]])
    mesh = load_mesh(write_binary_stl(tmp_path / "square.stl", square))
    check_arrays(mesh)
    assert len(mesh.vertices) == 4
    np.testing.assert_array_equal(mesh.vertices[mesh.faces], square)


def test_off_and_uppercase_suffix(tmp_path: Path) -> None:
    path = tmp_path / "TRI.OFF"
    path.write_text("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
    mesh = load_mesh(path)
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 2]])
    assert mesh.normals is None and mesh.colors is None


OFF_PYRAMID_ROWS = ("0 0 0\n1 0 0\n1 1 0\n0 1 0\n0.5 0.5 1\n4 0 1 2 3\n3 0 1 4\n3 1 2 4\n"
                    "3 2 3 4\n")


@pytest.mark.parametrize("text", [
    "OFF\n5 4 0\n" + OFF_PYRAMID_ROWS,
    "OFF 5 4 0\n" + OFF_PYRAMID_ROWS,  # the counts on the keyword's line
    "# a comment\nOFF\n\n# another\n5 4 10\n\n" + OFF_PYRAMID_ROWS + "\n\n# the end\n",
    ("OFF\r\n5 4 0\r\n" + OFF_PYRAMID_ROWS).replace("\n", "\r\n").replace("\r\r", "\r"),
    "OFF\n5\t4\n" + OFF_PYRAMID_ROWS.replace(" ", "  \t"),  # no edge count, tabs
    # a colour (RGBA or RGB) on every vertex row, a normal on every one
    "COFF\n5 4 0\n" + OFF_PYRAMID_ROWS.replace("0\n", "0 255 0 0 255\n", 4).replace(
        "0.5 0.5 1\n", "0.5 0.5 1 9 9 9\n"),
    "NOFF\n5 4 0\n" + OFF_PYRAMID_ROWS.replace("0\n", "0 0 0 1\n", 4).replace(
        "0.5 0.5 1\n", "0.5 0.5 1 0 0 1\n"),
    # face colours: RGB, RGBA (integers or floats), a colour map index
    "OFF\n5 4 0\n" + OFF_PYRAMID_ROWS.replace("3 0 1 4", "3 0 1 4 255 0 0").replace(
        "3 1 2 4", "3 1 2 4 0.5 0.5 0.5 1").replace("3 2 3 4", "3 2 3 4 7"),
])
def test_valid_off_variants_load_as_trimesh_reads_them(tmp_path: Path, text: str) -> None:
    """The OFF check passes what trimesh reads, which then reads it as before: a pyramid,
    its triangles first, then its square base split."""
    path = tmp_path / "p.off"
    path.write_text(text)
    mesh = load_mesh(path)
    np.testing.assert_array_equal(mesh.vertices[:, 2], [0, 0, 0, 0, 1])
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 4], [1, 2, 4], [2, 3, 4], [0, 1, 2],
                                               [2, 3, 0]])
    assert mesh.warnings == ()


OFF_TRIANGLE = "0 0 0\n1 0 0\n0 1 0\n"


@pytest.mark.parametrize("text, message", [
    ("OFF\n3 5 0\n" + OFF_TRIANGLE + "3 0 1 2\n",
     "header declares 3 vertices and 5 faces (8 rows), file has 4 rows"),
    ("OFF\n3 2 0\n" + OFF_TRIANGLE + "3 0 1 2\n",
     "header declares 3 vertices and 2 faces (5 rows), file has 4 rows"),
    ("OFF\n4 1 0\n" + OFF_TRIANGLE + "3 0 1 2\n",
     "header declares 4 vertices and 1 faces (5 rows), file has 4 rows"),
    ("OFF\n3 1 0\n" + OFF_TRIANGLE + "4 0 1 2\n", "line 6: face of 4 vertices lists 3 indices"),
    ("OFF\n3 1 0\n" + OFF_TRIANGLE + "2 0 1\n",
     "line 6: a face row starts with its vertex count, at least 3 (not '2')"),
    ("OFF\n3 1 0\n" + OFF_TRIANGLE + "3.0 0 1 2\n",
     "line 6: a face row starts with its vertex count, at least 3 (not '3.0')"),
    ("OFF\n3 1 0\n" + OFF_TRIANGLE + "3 0 1 2 7 8\n",
     "line 6: face of 3 vertices has 2 numbers after its indices (a colour is 1, 3 or 4)"),
    ("OFF\n3 1 0\n" + OFF_TRIANGLE + "3 0 1 2 1 2 3 4 5\n",
     "line 6: face of 3 vertices has 5 numbers after its indices (a colour is 1, 3 or 4)"),
    ("OFF\n3 1 0\n" + OFF_TRIANGLE + "3 0 1 2.5\n", "line 6: bad vertex index '2.5' in a face row"),
    ("OFF\n3 1 0\n" + OFF_TRIANGLE + "3 0 1 2\n3 0 1 2\n",
     "line 7: more rows than the header declares (3 vertices and 1 faces)"),
    ("OFF\n3 1 0\n" + OFF_TRIANGLE + "3 0 1 2\n\0\0\0",
     "binary data (NUL bytes), not a text OFF file"),
    ("OFF\n3 1 0 0 0\n" + OFF_TRIANGLE + "3 0 1 2\n",
     "line 2: the counts line has 5 numbers (expected vertices, faces and edges)"),
])
def test_off_rows_that_contradict_the_counts_are_refused(tmp_path: Path, text: str,
                                                         message: str) -> None:
    path = tmp_path / "bad.off"
    path.write_text(text)
    with pytest.raises(InputError) as caught:
        load_mesh(path)
    assert str(caught.value) == f"{path}: {message}"


@pytest.mark.parametrize(
    "name, vertices, faces",
    [
        ("cow_binary_be.ply", 2903, 5804),
        ("negative_indices.obj", 24, 12),
        ("spot_quads.obj", 2930, 5856),  # vt seams do not split vertices
        ("concave_polygon.obj", 64, 64),
        ("pentagon_nonplanar.obj", 5, 3),
        # valid but awkward: these must load
        ("bad_degenerate_faces.obj", 5, 4),
        ("bad_flipped_faces.obj", 2903, 5804),
        ("bad_nonmanifold_bunny_res4.ply", 453, 948),
    ],
)
def test_loads(name: str, vertices: int, faces: int) -> None:
    mesh = load_mesh(shared(name))
    check_arrays(mesh)
    assert mesh.vertices.shape == (vertices, 3)
    assert mesh.faces.shape == (faces, 3)
    assert np.isfinite(mesh.vertices).all()


# --- errors --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "name, expected",
    [
        ("bad_empty.ply", "empty file"),
        ("bad_empty.obj", "empty file"),
        ("empty_header_only.ply", "mesh has no faces"),
        ("bad_nan_coords.obj", "5 vertices have non-finite coordinates (NaN or Inf; "
                               "--drop-invalid drops the faces that use them)"),
        ("bad_truncated_ascii.ply", "header declares 224 faces, file has 117"),
        ("bad_truncated_binary.ply", "header declares 96966 faces, file has 48483"),
        ("box.mtl", "unsupported mesh format '.mtl' (supported: .obj, .ply, .stl, .off)"),
    ],
)
def test_bad_shared_files(name: str, expected: str) -> None:
    path = shared(name)
    assert load_error(path) == f"{path}: {expected}"


def test_every_bad_shared_file_is_refused_and_the_awkward_ones_load() -> None:
    awkward = {
        "bad_degenerate_faces.obj",
        "bad_flipped_faces.obj",
        "bad_nonmanifold_bunny_res4.ply",
    }
    bad = sorted(p for p in shared("").glob("bad_*") if p.name not in awkward)
    assert len(bad) == 5
    for path in bad:
        load_error(path)
    for name in sorted(awkward):
        assert len(load_mesh(shared(name)).faces) > 0


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "bunny.ply"
    assert load_error(path) == f"{path}: no such file"


def test_directory(tmp_path: Path) -> None:
    path = tmp_path / "x.ply"
    path.mkdir()
    assert load_error(path) == f"{path}: is a directory"


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_fifo_is_not_opened(tmp_path: Path) -> None:
    path = tmp_path / "x.obj"
    os.mkfifo(path)
    assert load_error(path) == f"{path}: not a regular file"  # and does not block


def test_paths_stat_cannot_take(tmp_path: Path) -> None:
    (tmp_path / "f").write_text("v 0 0 0\n")
    through_a_file = tmp_path / "f" / "x.obj"
    assert load_error(through_a_file) == f"{through_a_file}: cannot access: Not a directory"
    with_nul = tmp_path / "a\0.obj"  # an uncaught ValueError before files.file_status
    assert load_error(with_nul) == f"{with_nul}: cannot access: embedded null byte"


def test_unsupported_suffix(tmp_path: Path) -> None:
    path = tmp_path / "x.xyz"
    path.write_text("0 0 0\n")
    supported = ", ".join(SUPPORTED_MESH_SUFFIXES)
    assert load_error(path) == f"{path}: unsupported mesh format '.xyz' (supported: {supported})"


def test_face_index_out_of_range(tmp_path: Path) -> None:
    path = write_ply(tmp_path / "x.ply", ["0 0 0", "1 0 0", "0 1 0"], ["3 0 1 7", "3 0 1 2"], XYZ)
    message = load_error(path)
    assert message == (f"{path}: 1 face has vertex indices out of range (the mesh has 3 vertices; "
                       "--drop-invalid drops such faces)")


def test_obj_index_out_of_range_names_the_line(tmp_path: Path) -> None:
    path = tmp_path / "x.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n")
    assert load_error(path) == (f"{path}: line 4: face index 4 out of range (the file has 3 "
                                "vertices by then)")


def test_garbage_stl(tmp_path: Path) -> None:
    path = tmp_path / "x.stl"
    path.write_bytes(b"garbage\0\xff\n")
    assert load_error(path).startswith(f"{path}: cannot read mesh: ")


def test_truncated_vertex_list(tmp_path: Path) -> None:
    path = tmp_path / "x.ply"
    path.write_text(
        "ply\nformat ascii 1.0\nelement vertex 4\n"
        + XYZ
        + "\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n"
    )
    assert load_error(path) == f"{path}: header declares 4 vertices, file has 2"


def test_directory_without_suffix(tmp_path: Path) -> None:
    path = tmp_path / "d"
    path.mkdir()
    assert load_error(path) == f"{path}: is a directory"


def trimesh_read(path: Path) -> MeshData:
    """The same file read by trimesh's PLY reader (``trimesh.exchange.ply.load_ply``, whose
    keyword arguments for a ``Trimesh`` hold what the file stores), an independent reading
    to compare ours with."""
    from trimesh.exchange.ply import load_ply

    from polyshade_cli.io.color import srgb_to_linear

    with path.open("rb") as file:
        read = load_ply(file)
    colors = read.get("vertex_colors")
    normals = read.get("vertex_normals")
    return MeshData(path=path, vertices=np.asarray(read["vertices"], dtype=np.float64),
                    faces=np.asarray(read["faces"], dtype=np.int64),
                    normals=None if normals is None else np.asarray(normals, dtype=np.float64),
                    colors=None if colors is None else srgb_to_linear(
                        np.asarray(colors)[:, :3].astype(np.uint8)))


def assert_same_mesh(a: MeshData, b: MeshData) -> None:
    for name in ("vertices", "faces", "normals", "colors"):
        x, y = getattr(a, name), getattr(b, name)
        assert (x is None) == (y is None), name
        if x is not None:
            assert x.dtype == y.dtype and x.shape == y.shape, name
            np.testing.assert_array_equal(x, y, err_msg=name)


@pytest.mark.parametrize("name", ["bunny.ply", "vertex_colors_ascii.ply",
                                  "bad_nonmanifold_bunny_res4.ply"])
def test_ascii_ply_reads_what_trimesh_reads(name: str) -> None:
    path = shared(name)
    assert_same_mesh(load_mesh(path), trimesh_read(path))


@pytest.mark.parametrize("name", ["horse.ply", "cow_binary_be.ply", "vertex_colors_binary.ply",
                                  "igea_1m.ply"])
def test_binary_ply_reads_what_trimesh_reads(name: str) -> None:
    path = shared(name)
    assert_same_mesh(load_mesh(path), trimesh_read(path))


def test_ascii_ply_with_normals_and_colours_quads_truncation_and_garbage(tmp_path: Path
                                                                         ) -> None:
    props = ("property double x\nproperty double y\nproperty double z\nproperty float nx\n"
             "property float ny\nproperty float nz\nproperty uchar red\nproperty uchar green\n"
             "property uchar blue\n")
    vertices = ["0 0 0 0 0 1 255 0 0", "1 0 0 0 0.6 0.8 0 128 0", "0 1 0.1 0 0 1 0 0 7",
                "1 1 0.3 0.1 0.2 0.3 9 9 9"]
    good = write_ply(tmp_path / "good.ply", vertices, ["3 0 1 2", "3 1 3 2"], props)
    mesh = load_mesh(good)
    assert mesh.normals is not None and mesh.colors is not None
    assert_same_mesh(mesh, trimesh_read(good))
    quad = write_ply(tmp_path / "quad.ply", vertices, ["4 0 1 3 2"], props)
    short = write_ply(tmp_path / "short.ply", vertices, ["3 0 1 2", "3 1 3 2"], props)
    short.write_text(short.read_text().rsplit("3 1 3 2", 1)[0])  # the last face cut off
    garbage = write_ply(tmp_path / "garbage.ply", vertices, ["3 0 1 x", "3 1 3 2"], props)
    assert len(load_mesh(quad).faces) == 2
    assert "header declares 2 faces, file has 1" in load_error(short)
    assert load_error(garbage)


def test_ascii_ply_textures_odd_indices_and_bad_headers(tmp_path: Path) -> None:
    vertices = ["0 0 0 0.1 0.2 255 0 0", "1 0 0 0.3 0.4 0 255 0", "0 1 0 0.5 0.6 0 0 255"]
    textured = write_ply(tmp_path / "uv.ply", vertices, ["3 0 1 2"], XYZ + (
        "\nproperty float s\nproperty float t\nproperty uchar red\nproperty uchar green\n"
        "property uchar blue"))
    assert load_mesh(textured).colors is None  # a textured file: its colours are not used
    # a value its declared type cannot hold (uchar 258; trimesh would wrap it to 2) is an error
    wrap = write_ply(tmp_path / "wrap.ply", [v.rsplit(" ", 5)[0] for v in vertices],
                     ["3 0 1 258"], XYZ)
    wrap.write_text(wrap.read_text().replace("list uchar int", "list uchar uchar"))
    assert load_error(wrap) == (f"{wrap}: 1 values of face index are not uchar integers "
                                "(e.g. 258)")
    # headers that are not PLY headers, each refused with its line
    plain = [v.rsplit(" ", 5)[0] for v in vertices]
    for bad in ("property list uchar vertex_indices", "property list uchar bogus vertex_indices"):
        path = write_ply(tmp_path / "bad.ply", plain, ["3 0 1 2"], XYZ)
        path.write_text(path.read_text().replace("property list uchar int vertex_indices", bad))
        assert load_error(path) == (f"{path}: cannot read mesh: header line 8: '{bad}' is not "
                                    "a property of a known type")
    no_format = write_ply(tmp_path / "nofmt.ply", plain, ["3 0 1 2"], XYZ)
    no_format.write_text(no_format.read_text().replace("format ascii 1.0\n", ""))
    assert load_error(no_format) == f"{no_format}: cannot read mesh: the header has no format line"
    # rows of the wrong length, even with the right total
    split = write_ply(tmp_path / "split.ply", ["0 0 0 1", "0 0 1 0 0", "1 0"], ["3 0 1 2"], XYZ)
    assert load_error(split) == (f"{split}: line 10: vertex 0 has 4 values, its properties and "
                                 "list counts make 3")


# --- polygons and triangle strips in PLY -------------------------------------------------


def test_ascii_ply_polygons_are_triangulated_not_fanned(tmp_path: Path) -> None:
    """An L-shaped hexagon (concave at corner 3): a fan from corner 0 would stick out."""
    corners = ["0 0 0", "2 0 0", "2 1 0", "1 1 0", "1 2 0", "0 2 0"]
    path = write_ply(tmp_path / "l.ply", corners, ["6 3 4 5 0 1 2", "3 0 1 2"], XYZ)
    mesh = load_mesh(path)
    p = mesh.vertices[mesh.faces]
    areas = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 2] / 2
    assert mesh.faces.shape == (5, 3)
    assert (areas > 0).all() and areas.sum() == pytest.approx(3.0 + 1.0)


def test_binary_ply_concave_quad_takes_the_other_diagonal(tmp_path: Path) -> None:
    header = ("ply\nformat binary_little_endian 1.0\nelement vertex 4\n" + XYZ
              + "\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n")
    vertices = np.array([[0, 0, 0], [1, 0.2, 0], [2, 0, 0], [1, 2, 0]], dtype="<f4")
    path = tmp_path / "q.ply"
    path.write_bytes(header.encode() + vertices.tobytes() + bytes([4])
                     + np.arange(4, dtype="<i4").tobytes())
    mesh = load_mesh(path)
    p = mesh.vertices[mesh.faces]
    assert (np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 2] > 0).all()


def test_strips_alternate_their_winding_and_drop_stitches() -> None:
    from polyshade_cli.io.ply import strip_triangles

    # a strip over a row of quads, a stitch (repeated 5), and a second strip after -1
    tris = strip_triangles(np.array([0, 1, 2, 3, 4, 5, 5, -1, 6, 7, 8]))
    np.testing.assert_array_equal(tris, [[0, 1, 2], [2, 1, 3], [2, 3, 4], [4, 3, 5],
                                         [6, 7, 8]])


def test_shared_tristrips_decode_to_a_closed_consistently_wound_mesh() -> None:
    mesh = load_mesh(shared("igea_tristrips.ply"))
    assert mesh.faces.shape == (268686, 3)
    directed = np.concatenate([mesh.faces[:, [0, 1]], mesh.faces[:, [1, 2]],
                               mesh.faces[:, [2, 0]]])
    key = directed[:, 0] * len(mesh.vertices) + directed[:, 1]
    reverse = directed[:, 1] * len(mesh.vertices) + directed[:, 0]
    assert len(np.unique(key)) == len(key)  # no edge used twice in one direction
    assert np.isin(key, reverse).all()  # closed: every edge has its twin
    p = mesh.vertices[mesh.faces]
    volume = np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6
    assert volume > 0  # wound outwards


def test_ascii_strips_of_several_rows_restart_and_keep_normals_and_colours(tmp_path: Path
                                                                           ) -> None:
    header = ("ply\nformat ascii 1.0\nelement vertex 8\n" + XYZ + "\nproperty float nx\n"
              "property float ny\nproperty float nz\nproperty uchar red\nproperty uchar green\n"
              "property uchar blue\nelement tristrips 2\nproperty list int int vertex_indices\n"
              "end_header\n")
    rows = [f"{x} {y} 0 0 0 1 255 255 255" for x, y in
            [(0, 0), (1, 0), (0, 1), (1, 1), (5, 0), (6, 0), (5, 1), (6, 1)]]
    path = tmp_path / "s.ply"
    path.write_text(header + "\n".join(rows) + "\n4 0 1 2 3\n4 4 5 6 7\n")
    mesh = load_mesh(path)
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 2], [2, 1, 3], [4, 5, 6], [6, 5, 7]])
    np.testing.assert_array_equal(mesh.normals, [[0, 0, 1]] * 8)
    np.testing.assert_allclose(mesh.colors, 1.0)


def test_drop_invalid_on_a_mesh_without_faces_or_with_unused_bad_vertices(tmp_path: Path
                                                                         ) -> None:
    off = tmp_path / "none.off"
    off.write_text("OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n")
    with pytest.raises(InputError, match="mesh has no faces"):
        load_mesh(off, drop_invalid=True)
    path = write_ply(tmp_path / "u.ply", ["0 0 0", "1 0 0", "0 1 0", "nan 0 0"], ["3 0 1 2"],
                     XYZ)
    mesh = load_mesh(path, drop_invalid=True)
    assert len(mesh.vertices) == 3 and mesh.warnings == (
        f"{path}: dropped 1 unused vertex with non-finite or huge coordinates "
        "(--drop-invalid)",)
    every = write_ply(tmp_path / "e.ply", ["0 0 0", "1 0 0", "nan 1 0"], ["3 0 1 2"], XYZ)
    assert load_error_dropping(every) == (f"{every}: every face uses invalid vertices or "
                                          "indices: nothing is left after --drop-invalid")


def load_error_dropping(path: Path) -> str:
    with pytest.raises(InputError) as caught:
        load_mesh(path, drop_invalid=True)
    return str(caught.value)


# --- PLY rows that contradict the header, numbers that are not ASCII (issue 12) ------------


TRIANGLE_ROWS = ["0 0 0", "1 0 0", "0 1 0", "1 1 0"]
QUAD_FACES = ["3 0 1 2", "4 0 1 3 2"]  # a quad: trimesh reads the file, not the fast path


@pytest.mark.parametrize("face, expected", [
    ("4 0 1 2", "line 13: face 0 has 4 values, its properties and list counts make 5"),
    ("3 0 2", "line 13: face 0 has 3 values, its properties and list counts make 4"),
    ("3 0 1 2 3", "line 13: face 0 has 5 values, its properties and list counts make 4"),
    ("3000000000 0 1 2", "line 13: face 0: list count 3000000000 is not a uchar count"),
    ("-3 0 1 2", "line 13: face 0: list count -3 is not a uchar count"),
    ("3 0 1 2.5", "1 values of face index are not int integers (e.g. 2.5)"),
    ("3 0 1 \u0662", "line 13: '\u0662' is not an ASCII number"),
    ("3 0 1 1_0", "line 13: '1_0' is not an ASCII number"),
])
@pytest.mark.parametrize("second", ["", "3 0 1 2", "4 0 1 2 1"])
def test_ascii_ply_face_rows_must_match_their_counts(tmp_path: Path, face: str, expected: str,
                                                     second: str) -> None:
    """A bad first face alone (the fast reader's layout), before a triangle and before a
    quad (trimesh's files): one message for all three; a last row too short for its count
    is a file cut off there."""
    faces = [face, second] if second else [face]
    if not second and face in ("4 0 1 2", "3 0 2"):
        expected = "header declares 1 faces, file has 0"
    path = write_ply(tmp_path / "f.ply", TRIANGLE_ROWS[:3], faces, XYZ)
    assert load_error(path) == f"{path}: {expected}"


def test_ascii_ply_vertex_rows_must_have_their_values(tmp_path: Path) -> None:
    extra = write_ply(tmp_path / "x.ply", ["0 0 0 7", *TRIANGLE_ROWS[1:]], QUAD_FACES, XYZ)
    assert load_error(extra) == (f"{extra}: line 10: vertex 0 has 4 values, its properties "
                                 "and list counts make 3")
    short = write_ply(tmp_path / "s.ply", ["0 0", *TRIANGLE_ROWS[1:]], ["3 0 1 2"], XYZ)
    assert load_error(short) == (f"{short}: line 10: vertex 0 has 2 values, its properties "
                                 "and list counts make 3")
    value = write_ply(tmp_path / "v.ply", ["0 0 \u0661", *TRIANGLE_ROWS[1:]], QUAD_FACES, XYZ)
    assert load_error(value) == f"{value}: line 10: '\u0661' is not an ASCII number"


@pytest.mark.parametrize("declared, value", [("char", "300"), ("uchar", "-1"), ("int", "1.5"),
                                             ("uchar", "256"), ("short", "inf")])
@pytest.mark.parametrize("faces", [["3 0 1 2"], QUAD_FACES])
def test_both_ply_readers_refuse_values_outside_their_type(tmp_path: Path, declared: str,
                                                           value: str, faces: list[str]
                                                           ) -> None:
    """The fast reader (triangles, colours) and the trimesh path (a quad) give one message."""
    names = ("red", "green", "blue") if declared == "uchar" else ("flag",)
    props = XYZ + "".join(f"\nproperty {declared} {n}" for n in names)
    rows = [f"{r} " + " ".join("0" * len(names)) for r in TRIANGLE_ROWS]
    rows[2] = f"{TRIANGLE_ROWS[2]} {value}" + " 0" * (len(names) - 1)
    path = write_ply(tmp_path / "t.ply", rows, faces, props)
    assert load_error(path) == (f"{path}: 1 values of vertex {names[0]} are not {declared} "
                                f"integers (e.g. {float(value):g})")


@pytest.mark.parametrize("count", ["\u0664", "1_0", "\u0664\u0662"])
def test_ply_element_counts_are_ascii_numbers(tmp_path: Path, count: str) -> None:
    path = write_ply(tmp_path / "c.ply", TRIANGLE_ROWS, ["3 0 1 2"], XYZ)
    path.write_text(path.read_text().replace("element vertex 4", f"element vertex {count}"))
    assert load_error(path) == (f"{path}: header: element 'vertex' count '{count}' is not an "
                                "ASCII number")


def test_valid_ascii_ply_rows_on_the_trimesh_path_still_load(tmp_path: Path) -> None:
    """A quad with a triangle loads; a file cut off in its last row keeps the truncation
    message."""
    path = write_ply(tmp_path / "q.ply", TRIANGLE_ROWS, QUAD_FACES, XYZ)
    np.testing.assert_array_equal(load_mesh(path).faces, [[0, 1, 2], [0, 1, 3], [0, 3, 2]])
    cut = write_ply(tmp_path / "cut.ply", TRIANGLE_ROWS, ["4 0 1 3 2", "3 0 1"], XYZ)
    assert load_error(cut) == f"{cut}: header declares 2 faces, file has 1"


# --- binary PLY lists of mixed lengths (issue 12) ------------------------------------------


PENTAGON_MESH = ([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (2, 0, 0), (4, 0, 0), (4, 2, 0),
                  (3, 1.5, 0), (2, 2, 0)],  # a concave pentagon: 4..8, dented at corner 7
                 [[0, 1, 3], [0, 1, 2, 3], [4, 5, 6, 7, 8]])


def mixed_binary_ply(path: Path, order: str, element: str = "face", count: str = "uchar",
                     index: str = "int", extra: str = "") -> Path:
    """PENTAGON_MESH as a binary PLY of byte ``order`` ``<`` or ``>``, its lists of
    ``count`` and ``index`` types, with a uchar face property ``extra`` before the list."""
    vertices, faces = PENTAGON_MESH
    codes = {"uchar": "B", "int": "i", "uint": "I", "ushort": "H", "float": "f",
             "double": "d"}
    fmt = {"<": "binary_little_endian", ">": "binary_big_endian"}[order]
    header = (f"ply\nformat {fmt} 1.0\nelement vertex {len(vertices)}\n{XYZ}\n"
              f"element {element} {len(faces)}\n"
              + (f"property uchar {extra}\n" if extra else "")
              + f"property list {count} {index} vertex_indices\nend_header\n")
    body = b"".join(struct.pack(order + "3f", *v) for v in vertices)
    for k, face in enumerate(faces):
        body += struct.pack(order + "B", 7 + k) if extra else b""
        body += struct.pack(f"{order}{codes[count]}{len(face)}{codes[index]}", len(face), *face)
    path.write_bytes(header.encode() + body)
    return path


@pytest.mark.parametrize("order", ["<", ">"])
@pytest.mark.parametrize("count, index, extra", [("uchar", "int", ""), ("int", "uint", ""),
                                                 ("ushort", "float", ""),
                                                 ("uchar", "int", "flags")])
def test_binary_ply_with_mixed_polygons_reads_as_its_ascii_twin(
        tmp_path: Path, order: str, count: str, index: str, extra: str) -> None:
    vertices, faces = PENTAGON_MESH
    ascii_ = write_ply(tmp_path / "a.ply", [" ".join(map(str, v)) for v in vertices],
                       [f"{len(f)} " + " ".join(map(str, f)) for f in faces], XYZ)
    expected = load_mesh(ascii_)
    mesh = load_mesh(mixed_binary_ply(tmp_path / "b.ply", order, count=count, index=index,
                                      extra=extra))
    np.testing.assert_array_equal(mesh.vertices, expected.vertices)
    np.testing.assert_array_equal(mesh.faces, expected.faces)
    assert mesh.faces.shape == (1 + 2 + 3, 3)
    p = mesh.vertices[mesh.faces]
    areas = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 2] / 2
    assert (areas > 0).all() and areas[3:].sum() == pytest.approx(3.5)  # ear-clipped


def test_binary_ply_tristrips_of_different_lengths(tmp_path: Path) -> None:
    header = ("ply\nformat binary_big_endian 1.0\nelement vertex 7\n" + XYZ
              + "\nelement tristrips 2\nproperty list int int vertex_indices\nend_header\n")
    points = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0), (2, 0, 0), (2, 1, 0), (3, 0, 0)]
    strips = [[0, 1, 2, 3, 5], [4, 6, 5]]
    path = tmp_path / "s.ply"
    path.write_bytes(header.encode() + b"".join(struct.pack(">3f", *v) for v in points)
                     + b"".join(struct.pack(f">i{len(s)}i", len(s), *s) for s in strips))
    np.testing.assert_array_equal(load_mesh(path).faces,
                                  [[0, 1, 2], [2, 1, 3], [2, 3, 5], [4, 6, 5]])


def test_mixed_binary_ply_lists_long_runs_and_bad_files(tmp_path: Path) -> None:
    """Runs of triangles longer than the reader's windows around two quads; fractional float
    indices, out-of-range indices and truncated data are refused."""
    vertices = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
    faces = [[0, 1, 2]] * 5000 + [[0, 1, 2, 3]] + [[0, 2, 3]] * 9000 + [[0, 1, 2, 3]] + [[1, 2, 3]]
    path = tmp_path / "long.ply"
    header = PLY_BINARY_HEADER.format(nv=4, nf=len(faces))
    body = b"".join(struct.pack("<3f", *v) for v in vertices)
    path.write_bytes(header.encode() + body + b"".join(
        struct.pack(f"<B{len(f)}i", len(f), *f) for f in faces))
    mesh = load_mesh(path)
    assert mesh.faces.shape == (5000 + 2 + 9000 + 2 + 1, 3)
    np.testing.assert_array_equal(mesh.faces[5000:5002], [[0, 1, 2], [0, 2, 3]])
    np.testing.assert_array_equal(mesh.faces[5002], [0, 2, 3])
    np.testing.assert_array_equal(mesh.faces[-1], [1, 2, 3])
    frac = mixed_binary_ply(tmp_path / "f.ply", "<", index="float")
    frac.write_bytes(frac.read_bytes()[:-4] + struct.pack("<f", 8.5))
    assert load_error(frac) == f"{frac}: 1 values of face index are not int integers (e.g. 8.5)"
    far = mixed_binary_ply(tmp_path / "r.ply", "<")
    far.write_bytes(far.read_bytes()[:-4] + struct.pack("<i", 99))
    assert "vertex indices out of range (the mesh has 9 vertices" in load_error(far)
    cut = mixed_binary_ply(tmp_path / "c.ply", "<")
    cut.write_bytes(cut.read_bytes()[:-2])
    assert load_error(cut) == f"{cut}: header declares 3 faces, file has 2"


def test_uniform_binary_ply_with_float_indices(tmp_path: Path) -> None:
    """Float indices of lists of one length: whole ones load, fractional ones not."""
    path = tmp_path / "u.ply"
    header = PLY_BINARY_HEADER.format(nv=3, nf=1).replace("uchar int", "uchar float")
    body = b"".join(struct.pack("<3f", *v) for v in [(0, 0, 0), (1, 0, 0), (0, 1, 0)])
    path.write_bytes(header.encode() + body + struct.pack("<B3f", 3, 0, 1, 2))
    np.testing.assert_array_equal(load_mesh(path).faces, [[0, 1, 2]])
    path.write_bytes(header.encode() + body + struct.pack("<B3f", 3, 0, 1, 1.25))
    assert load_error(path) == f"{path}: 1 values of face index are not int integers (e.g. 1.25)"


PLY_BINARY_HEADER = ("ply\nformat binary_little_endian 1.0\nelement vertex {nv}\n" + XYZ
                     + "\nelement face {nf}\nproperty list uchar int vertex_indices\n"
                     "end_header\n")


@pytest.mark.parametrize("flag, error", [("7", None), ("300", "300"), ("1.5", "1.5")])
def test_ascii_ply_face_scalars_around_the_list_are_checked(tmp_path: Path, flag: str,
                                                            error: str | None) -> None:
    """A face property before and one after the list (trimesh's path): their values are
    found in each row whatever its list length."""
    path = tmp_path / "s.ply"
    path.write_text(
        "ply\nformat ascii 1.0\nelement vertex 4\n" + XYZ + "\nelement face 2\n"
        "property short group\nproperty list uchar int vertex_indices\nproperty uchar flag\n"
        "end_header\n" + "\n".join(TRIANGLE_ROWS)
        + f"\n-2 4 0 1 3 2 9\n4 3 0 1 2 {flag}\n")
    if error is None:
        np.testing.assert_array_equal(load_mesh(path).faces, [[0, 1, 3], [0, 3, 2], [0, 1, 2]])
        path.write_text(path.read_text().replace("\n4 3", "\n40000 3"))
        assert load_error(path) == (f"{path}: 1 values of face group are not short integers "
                                    "(e.g. 40000)")
    else:
        assert load_error(path) == (f"{path}: 1 values of face flag are not uchar integers "
                                    f"(e.g. {error})")


def test_stl_welding_matches_numpys_unique_rows():
    """``unique_rows`` (one stable sort of the columns) gives exactly ``np.unique``'s rows
    and inverse, on random rows with many repeats, signed zeros, infinities and NaN."""
    from polyshade_cli.io.mesh import unique_rows

    rng = np.random.default_rng(7)
    for _ in range(60):
        base = rng.normal(size=(int(rng.integers(1, 300)), 3)) * 10.0 ** rng.integers(-6, 6)
        base[rng.random(base.shape) < 0.2] = 0.0
        rows = np.vstack([base[rng.integers(0, len(base), 900)],
                          [[np.inf, -np.inf, 5.0], [np.nan, 0.0, 0.0], [-0.0, 0.0, 1e-320]]])
        rows = rows + 0.0
        expected_rows, expected_inverse = np.unique(rows, axis=0, return_inverse=True)
        got_rows, got_inverse = unique_rows(rows)
        np.testing.assert_array_equal(got_rows, expected_rows)
        np.testing.assert_array_equal(got_inverse, expected_inverse.reshape(-1))


@pytest.mark.parametrize("text, message", [
    ("OFF\n3 1 0\n0 0 0 7\n1 0 0\n0 1 0\n3 0 1 2\n",
     "line 3: vertex row of 4 numbers, expected 3 (OFF: x y z)"),
    ("OFF\n3 1 0\n0 0 0\n1 0\n0 1 0\n3 0 1 2\n",
     "line 4: vertex row of 2 numbers, expected 3 (OFF: x y z)"),
    ("COFF\n3 1 0\n0 0 0 1 0 0 1\n1 0 0 1 0 0\n0 1 0\n3 0 1 2\n",
     "line 5: vertex row of 3 numbers, expected 6 or 7 (COFF: x y z, a colour of 3 or 4)"),
    ("NOFF 3 1 0\n0 0 0 0 0 1\n1 0 0 0 0 1 1\n0 1 0 0 0 1\n3 0 1 2\n",
     "line 3: vertex row of 7 numbers, expected 6 (NOFF: x y z, a normal)"),
    ("STCNOFF\n3 1 0\n" + "0 0 0 0 0 1 1 1 1 0.5 0.5\n" * 2 + "0 1 0\n3 0 1 2\n",
     "line 5: vertex row of 3 numbers, expected 11 or 12 (STCNOFF: x y z, a normal, a "
     "colour of 3 or 4, s t)"),
    ("4OFF\n3 1 0\n0 0 0 1\n1 0 0 1\n0 1 0 1\n3 0 1 2\n",
     "'4OFF': only OFF files of 3 dimensions are read (OFF, with prefixes ST, C and N)"),
])
def test_off_vertex_rows_must_hold_the_numbers_their_keyword_gives(tmp_path: Path, text: str,
                                                                   message: str) -> None:
    """trimesh reads the first three numbers of a vertex row: a row of more or fewer than
    its keyword gives (a coordinate too many, a colour or a normal missing) is refused, as
    a 4-dimensional file trimesh would cut to 3."""
    path = tmp_path / "bad.off"
    path.write_text(text)
    with pytest.raises(InputError) as caught:
        load_mesh(path)
    assert str(caught.value) == f"{path}: {message}"


def test_off_vertex_rows_of_every_kind_load(tmp_path: Path) -> None:
    """Vertex rows as their keyword gives them, after a byte-order mark: the coordinates
    are the first three numbers of each."""
    rows = ["0 0 0", "1 0 0", "0 1 0"]
    for keyword, extra in [("OFF", ""), ("COFF", " 1 0 0"), ("COFF", " 255 0 0 255"),
                           ("NOFF", " 0 0 1"), ("STOFF", " 0.5 0.5"),
                           ("CNOFF", " 0 0 1 1 1 1 1")]:
        path = tmp_path / f"{keyword}.off"
        path.write_bytes(b"\xef\xbb\xbf" + f"{keyword}\n3 1 0\n".encode()
                         + "".join(f"{row}{extra}\n" for row in rows).encode() + b"3 0 1 2\n")
        mesh = load_mesh(path)
        np.testing.assert_array_equal(mesh.vertices[mesh.faces[0]],
                                      [[float(x) for x in row.split()] for row in rows])

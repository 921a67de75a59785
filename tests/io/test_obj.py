"""Tests of the OBJ reader (polyshade_cli.io.obj) and of polygon triangulation
(polyshade_cli.io.polygons)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from conftest import examples, shared
from hypothesis import given, settings
from hypothesis import strategies as st

from polyshade_cli.errors import InputError
from polyshade_cli.io.mesh import load_mesh
from polyshade_cli.io.polygons import newell_normals, triangulate_polygons


def obj(tmp_path: Path, text: str, name: str = "m.obj") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def signed_areas(vertices: np.ndarray, tris: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Areas (T,) of triangles, signed by their facing along ``normal`` (3,)."""
    p = vertices[tris]
    return np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]) @ normal / 2


def star_polygon(rng: np.random.Generator, n: int) -> np.ndarray:
    """A random star-shaped (generally concave, always simple) polygon (n, 3) in a random
    plane, counter-clockwise about that plane's normal."""
    angles = (np.arange(n) + rng.uniform(0, 0.9, n)) * (2 * np.pi / n)  # gaps below pi
    radii = rng.uniform(0.2, 1.0, n)
    flat = np.stack([radii * np.cos(angles), radii * np.sin(angles), np.zeros(len(angles))], 1)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return flat @ q.T + rng.normal(size=3) * 10


# --- triangulation -----------------------------------------------------------------------


@settings(max_examples=examples(150), deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(4, 40))
def test_concave_polygons_are_covered_exactly_by_same_facing_triangles(seed, n):
    """Random concave (star-shaped) polygons in random planes: the triangles all face the
    polygon's way and their areas sum to its area (no overlap, no gap)."""
    points = star_polygon(np.random.default_rng(seed), n)
    tris = triangulate_polygons(points, np.arange(n), np.array([n]))
    normal = newell_normals(points[None])[0]
    area = np.linalg.norm(normal) / 2
    normal /= np.linalg.norm(normal)
    pieces = signed_areas(points, tris, normal)
    assert tris.shape == (n - 2, 3)
    assert (pieces > -1e-9 * area).all()  # none turned over
    np.testing.assert_allclose(pieces.sum(), area, rtol=1e-9)  # no overlap, no gap


def test_concave_quad_is_split_at_its_reflex_corner():
    v = np.array([[0, 0, 0], [1, 0.2, 0], [2, 0, 0], [1, 2, 0]], dtype=float)  # 1 is reflex
    tris = triangulate_polygons(v, np.arange(4), np.array([4]))
    assert (signed_areas(v, tris, np.array([0, 0, 1.0])) > 0).all()
    assert sorted(map(tuple, np.sort(tris, axis=1))) == [(0, 1, 3), (1, 2, 3)]


def test_mixed_sizes_keep_the_polygon_order():
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 1.5, 0]], dtype=float)
    corners = np.array([0, 1, 2, 0, 1, 2, 4, 3, 0, 2, 3])
    tris = triangulate_polygons(v, corners, np.array([3, 5, 3]))
    assert len(tris) == 1 + 3 + 1
    assert tuple(tris[0]) == (0, 1, 2) and tuple(tris[-1]) == (0, 2, 3)


def test_shared_concave_polygon_is_not_a_fan():
    """The 66-corner polygon that touches itself: the triangles lie in its outline."""
    path = shared("concave_polygon.obj")
    mesh = load_mesh(path)
    normal = newell_normals(mesh.vertices[None])[0]
    # the outline in file order: the vertices of the one face, as the file lists them
    face = next(line for line in path.read_text().splitlines() if line.startswith("f "))
    outline = np.array([int(c.split("/")[0]) - 1 for c in face.split()[1:]])
    raw = np.array([[float(x) for x in line.split()[1:4]]
                    for line in path.read_text().splitlines() if line.startswith("v ")])
    polygon_area = np.linalg.norm(newell_normals(raw[outline][None])[0]) / 2
    normal = newell_normals(raw[outline][None])[0] / (2 * polygon_area)
    pieces = signed_areas(mesh.vertices, mesh.faces, normal)
    assert len(mesh.faces) == len(outline) - 2
    assert (pieces > -1e-9).all()
    np.testing.assert_allclose(pieces.sum(), polygon_area, rtol=1e-6)


def test_nonplanar_pentagon_gives_three_triangles_facing_one_way():
    mesh = load_mesh(shared("pentagon_nonplanar.obj"))
    normal = newell_normals(mesh.vertices[None])[0]
    assert mesh.faces.shape == (3, 3)
    # one triangle lies in a plane along the mean normal (area 0 along it); none turns over
    assert (signed_areas(mesh.vertices, mesh.faces, normal) >= 0).all()


# --- the OBJ statements ------------------------------------------------------------------

SQUARE = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"


def test_negative_indices_equal_positive_ones(tmp_path):
    a = load_mesh(obj(tmp_path, SQUARE + "f 1 2 3 4\n", "a.obj"))
    b = load_mesh(obj(tmp_path, SQUARE + "f -4 -3 -2 -1\n", "b.obj"))
    np.testing.assert_array_equal(a.faces, b.faces)
    np.testing.assert_array_equal(a.vertices, b.vertices)


def test_relative_indices_count_from_the_face_line(tmp_path):
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nv 5 5 5\nv 6 5 5\nv 5 6 5\nf -3 -2 -1\n"
    mesh = load_mesh(obj(tmp_path, text))
    np.testing.assert_array_equal(mesh.vertices[mesh.faces[1]],
                                  [[5, 5, 5], [6, 5, 5], [5, 6, 5]])


def test_every_corner_form_and_mixed_forms_agree(tmp_path):
    normals = "vn 0 0 1\nvn 0 0 1\nvn 0 0 1\nvt 0 0\nvt 1 0\nvt 0 1\n"
    base = "v 0 0 0\nv 1 0 0\nv 0 1 0\n" + normals
    forms = ["f 1//1 2//2 3//3", "f 1/1/1 2/2/2 3/3/3", "f 1/1/1 2//2 3/3/3"]
    meshes = [load_mesh(obj(tmp_path, base + f + "\n", f"{k}.obj")) for k, f in enumerate(forms)]
    for mesh in meshes:
        np.testing.assert_array_equal(mesh.vertices, meshes[0].vertices)
        np.testing.assert_array_equal(mesh.faces, meshes[0].faces)
        np.testing.assert_array_equal(mesh.normals, [[0, 0, 1]] * 3)


def test_corners_with_and_without_normals_split_positions(tmp_path):
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\nf 2 4 3\n"
    mesh = load_mesh(obj(tmp_path, text))
    assert len(mesh.vertices) == 6  # 2 and 3 appear with and without a normal
    rows = {tuple(n) for n in mesh.normals}
    assert rows == {(0.0, 0.0, 1.0), (0.0, 0.0, 0.0)}


def test_comments_continuations_crlf_tabs_and_w(tmp_path):
    text = ("# header / with slashes\r\nv 0 0 0 1 # w\r\nv\t1 0 0\r\n  v 0 1 0\r\n"
            "f 1 2 \\\r\n 3 # 4/5/6\r\n")
    mesh = load_mesh(obj(tmp_path, text))
    np.testing.assert_array_equal(mesh.vertices, [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 2]])


def test_unused_positions_are_dropped(tmp_path):
    mesh = load_mesh(obj(tmp_path, "v 9 9 9\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 2 3 4\n"))
    np.testing.assert_array_equal(mesh.vertices, [[0, 0, 0], [1, 0, 0], [0, 1, 0]])


def test_fast_and_word_by_word_paths_read_the_same(tmp_path):
    """A triangle-only file (the C parser) and the same faces with one quad added (word by
    word) give the same triangles for the shared part."""
    rng = np.random.default_rng(3)
    v = rng.normal(size=(50, 3))
    faces = rng.integers(1, 51, size=(80, 3))
    body = "".join(f"v {x!r} {y!r} {z!r}\n" for x, y, z in v.tolist())
    tri_text = body + "".join(f"f {a} {b} {c}\n" for a, b, c in faces.tolist())
    a = load_mesh(obj(tmp_path, tri_text, "a.obj"))
    b = load_mesh(obj(tmp_path, tri_text + "f 1 2 3 4\n", "b.obj"))
    np.testing.assert_array_equal(a.vertices[a.faces], b.vertices[b.faces[:80]])


@pytest.mark.parametrize("text, message", [
    (SQUARE + "f 1 2\n", "line 5: a face needs at least 3 corners"),
    ("v 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "line 1: a vertex needs 3 coordinates"),
    ("v 0 0 x\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "line 1: not a number in '0 0 x'"),
    (SQUARE + "f 0 1 2\n", "line 5: a face index is 0 (OBJ indices start at 1)"),
    (SQUARE + "f 1 2 -5\n", "line 5: face index -5 out of range (the file has 4 vertices by "
                            "then)"),
    (SQUARE + "f 1 2 a\n", "line 5: bad face corner 'a' (expected v, v/vt, v//vn or "
                           "v/vt/vn)"),
    (SQUARE + "f 1/1/1/1 2 3\n", "line 5: bad face corner '1/1/1/1' (expected v, v/vt, "
                                 "v//vn or v/vt/vn)"),
    (SQUARE + "vn 0 0 1\nf 1//1 2//1 3//2\n", "line 6: face index 2 out of range (the file "
                                             "has 1 normals by then)"),
    ("v 0 0 0\0\n", "binary data, not a text OBJ file"),
    # texture coordinates must exist too, in every corner form and on both paths
    (SQUARE + "f 1/1 2/2 3/3\n", "line 5: face index 1 out of range (the file has 0 texture "
                                 "coordinates by then)"),
    (SQUARE + "vt 0 0\nf 1/-5 2/1 3/1\n", "line 6: face index -5 out of range (the file has "
                                          "1 texture coordinates by then)"),
    (SQUARE + "vt 0 0\nvn 0 0 1\nf 1/1/1 2/2/1 3/1/1\n", "line 7: face index 2 out of range "
                                                         "(the file has 1 texture coordinates "
                                                         "by then)"),
    (SQUARE + "vt 0 0\nf 1 2 3 4\nf 1/1 2/1/ 3/2\n", "line 7: face index 2 out of range (the "
                                                      "file has 1 texture coordinates by "
                                                      "then)"),
    # numbers are ASCII: Python and NumPy read 1_0 and other scripts' digits
    (SQUARE + "f 1 2 1_0\n", "line 5: bad face corner '1_0' (expected v, v/vt, v//vn or "
                             "v/vt/vn)"),
    (SQUARE + "f 1 2 \u0663\n", "line 5: bad face corner '\u0663' (expected v, v/vt, v//vn or "
                                "v/vt/vn)"),
    (SQUARE + "f 1 2 \uff13\n", "line 5: bad face corner '\uff13' (expected v, v/vt, v//vn or "
                                "v/vt/vn)"),
    (SQUARE + "vt 0 0\nf 1/1 2/1 3/\u0661\n", "line 6: bad face corner '3/\u0661' (expected v, "
                                              "v/vt, v//vn or v/vt/vn)"),
    (SQUARE + "f 1 2 3\nf 1 2 3 4_0\n", "line 6: bad face corner '4_0' (expected v, v/vt, "
                                       "v//vn or v/vt/vn)"),
    ("v 0 0 0\nv 1 0 0 1\nv 0 1_0 0\nf 1 2 3\n", "line 3: not a number in '0 1_0 0'"),
    ("v 0 0 0\nv 1 0 0\nv 0 \u0661 0\nf 1 2 3\n", "line 3: not a number in '0 \u0661 0'"),
])
def test_malformed_statements_name_the_line(tmp_path, text, message):
    path = obj(tmp_path, text)
    with pytest.raises(InputError) as caught:
        load_mesh(path)
    assert str(caught.value) == f"{path}: {message}"


# --- materials ---------------------------------------------------------------------------

MTL = "newmtl red\nKd 1 0 0\nnewmtl blue\nKd 0 0 1\nmap_Kd blue.png\n"


def test_usemtl_colours_the_faces_with_kd(tmp_path):
    (tmp_path / "m.mtl").write_text(MTL)
    text = ("mtllib m.mtl\n" + SQUARE + "v 2 0 0\nf 1 2 3\nusemtl red\nf 1 3 4\n"
            "usemtl blue\nf 2 5 3\n")
    mesh = load_mesh(obj(tmp_path, text))
    colors = mesh.colors[mesh.faces]  # (F, 3 corners, 3)
    np.testing.assert_array_equal(colors[0], [[1, 1, 1]] * 3)  # before any usemtl: white
    np.testing.assert_array_equal(colors[1], [[1, 0, 0]] * 3)
    np.testing.assert_array_equal(colors[2], [[0, 0, 1]] * 3)
    assert mesh.warnings == (f"{tmp_path / 'm.obj'}: texture maps are not applied (map_Kd)",)


@pytest.mark.parametrize(("statement", "name"), [
    ("map_Kd my tex.png", "my tex.png"),
    ("map_Kd -s 1 1 1 -clamp on my  tex.png  ", "my  tex.png"),
    ("map_Kd -o 0.5 -s 2 2 my tex.png", "my tex.png"),
    ("map_Ks -mm 0 1 -bm 0.5 -boost 2 -texres 512 -imfchan l 1 2.png", "1 2.png"),
    ("map_d -blendu off -blendv on -cc off -type sphere -t 1 2 3 t.png", "t.png"),
    ("map_Kd\t-s 2\tmy\ttex.png", "my\ttex.png"),
    ("map_Kd -clamp on", None),
])
def test_a_texture_file_is_the_rest_of_its_statement_after_the_options(tmp_path, statement,
                                                                       name):
    """The file a texture map names is what follows its options (each with the values the
    MTL specification gives it: ``-o``, ``-s`` and ``-t`` one to three numbers), spaces
    inside kept: it is found (and so in the depfile) while the other words of the
    statement, which exist as files too, are not."""
    for decoy in ("tex.png", "my", "2.png", "on", "1", "t.png" if name != "t.png" else "x"):
        (tmp_path / decoy).write_bytes(b"not read")
    if name is not None:
        (tmp_path / name).write_bytes(b"not read")
    (tmp_path / "m.mtl").write_text(f"newmtl red\nKd 1 0 0\n{statement}\n")
    mesh = load_mesh(obj(tmp_path, "mtllib m.mtl\nusemtl red\n" + SQUARE + "f 1 2 3\n"))
    assert mesh.sources == (tmp_path / "m.mtl", *([tmp_path / name] if name else []))


def test_missing_or_special_material_library_is_a_warning(tmp_path):
    os.mkfifo(tmp_path / "fifo.mtl")  # must not block the reader
    text = "mtllib gone.mtl fifo.mtl\n" + SQUARE + "usemtl red\nf 1 2 3\n"
    path = obj(tmp_path, text)
    mesh = load_mesh(path)
    assert mesh.colors is None
    assert mesh.warnings == (
        f"{path}: material library gone.mtl not found; using the scene's material",
        f"{path}: material library fifo.mtl is not a regular file; ignored",
    )


def test_shared_box_and_spider_materials():
    box = load_mesh(shared("box.obj"))
    assert box.faces.shape == (12, 3) and box.normals is not None and box.warnings == ()
    spider = load_mesh(shared("spider.obj"))
    used = {(0.827451, 0.792157, 0.772549), (0.8, 0.8, 0.8), (0.690196, 0.639216, 0.615686)}
    assert {tuple(np.round(c.astype(float), 6)) for c in spider.colors} == used
    assert spider.warnings == (f"{shared('spider.obj')}: texture maps are not applied (map_Kd)",)


# --- cases an independent review found ---------------------------------------------------


def test_a_corner_lying_on_a_diagonal_blocks_that_ear(tmp_path):
    corners = [(5, 0), (3, 2), (1, 1), (1, 6), (-1, 2), (-2, 3), (-2, 0), (-3, -1), (-2, -2),
               (-2, -4), (-1, -6), (1, -2), (5, -4), (3, 0)]
    text = "".join(f"v {x} {y} 0\n" for x, y in corners) + "f " + " ".join(
        str(k + 1) for k in range(len(corners))) + "\n"
    mesh = load_mesh(obj(tmp_path, text))
    p = mesh.vertices[mesh.faces]
    areas = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 2] / 2
    xy = np.array(corners, dtype=float)
    shoelace = 0.5 * abs(np.sum(xy[:, 0] * np.roll(xy[:, 1], -1) - np.roll(xy[:, 0], -1)
                                * xy[:, 1]))
    assert (areas >= 0).all() and areas.sum() == pytest.approx(shoelace)  # 37.5


def test_repeated_corners_give_zero_area_triangles_not_overlaps(tmp_path):
    text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0.5 0.2 0\nv 0 1 0\nf 1 2 2 3 4 5 5\n"
    mesh = load_mesh(obj(tmp_path, text))
    p = mesh.vertices[mesh.faces]
    areas = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 2] / 2
    assert len(areas) == 5 and (areas >= 0).all() and areas.sum() == pytest.approx(0.6)


def test_convex_ngons_are_fanned_in_one_pass(tmp_path):
    ring = np.linspace(0, 2 * np.pi, 7)[:-1]
    hexagons = []
    for k in range(200):
        hexagons += [f"v {float(np.cos(a)) + 3 * k!r} {float(np.sin(a))!r} 0" for a in ring]
    faces = [f"f {' '.join(str(6 * k + j + 1) for j in range(6))}" for k in range(200)]
    mesh = load_mesh(obj(tmp_path, "\n".join(hexagons + faces) + "\n"))
    assert mesh.faces.shape == (800, 3)
    np.testing.assert_array_equal(mesh.faces[:4], [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]])


def test_corner_forms_mixed_within_a_face_are_read_one_by_one(tmp_path):
    text = ("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 2 2\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
            "vt 0.5 0.5\nvn 0 0 1\nf 1/5 2/4 3/3\nf 1 3/2/1 4/1\n")
    mesh = load_mesh(obj(tmp_path, text))
    np.testing.assert_array_equal(mesh.vertices[mesh.faces[1]], [[0, 0, 0], [1, 1, 0],
                                                                 [0, 1, 0]])


def test_byte_order_mark_comments_after_mtllib_and_grey_kd(tmp_path):
    (tmp_path / "g.mtl").write_text("newmtl grey\nKd 0.25\n")
    text = "\ufeffmtllib g.mtl # the library\nusemtl grey\n" + SQUARE + "f 1 2 3\n"
    mesh = load_mesh(obj(tmp_path, text))
    assert mesh.warnings == ()
    np.testing.assert_array_equal(mesh.colors, [[0.25, 0.25, 0.25]] * 3)


def test_the_empty_slot_marker_is_not_a_valid_index(tmp_path):
    with pytest.raises(InputError, match="line 5: face index out of range"):
        load_mesh(obj(tmp_path, SQUARE + f"f 1 2 {-2**63}\n"))


def test_errors_after_continued_lines_give_the_physical_line(tmp_path):
    text = "v 0 0 0\nv 1 0 \\\n0\nv 0 1 0\nf 1 \\\n2 \\\n3\nf 1 2 x\n"
    with pytest.raises(InputError, match="line 8: bad face corner 'x'"):
        load_mesh(obj(tmp_path, text))
    mesh = load_mesh(obj(tmp_path, text.replace("f 1 2 x\n", ""), "ok.obj"))
    np.testing.assert_array_equal(mesh.vertices, [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 2]])

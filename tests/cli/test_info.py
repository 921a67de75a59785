"""``polyshade info``: the counts of a mesh's surface, checked on meshes whose answer is known
by construction."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import examples, write_obj
from hypothesis import given, settings
from hypothesis import strategies as st
from inprocess import run_cli

from polyshade_cli import shapes


def info(path) -> dict:
    proc = run_cli("info", str(path), "--json")
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    return json.loads(proc.stdout)


@settings(max_examples=examples(15), deadline=None)
@given(level=st.integers(0, 3), flips=st.integers(0, 3), copies=st.integers(1, 3),
       seed=st.integers(0, 2**31 - 1))
def test_spheres_are_closed_and_flipped_triangles_show_their_three_edges(
        tmp_path_factory, level, flips, copies, seed):
    """``copies`` disjoint icospheres: closed, one component each; flipping ``flips``
    triangles that share no edge makes exactly 3 edges each inconsistently wound."""
    v, f, _ = shapes.icosphere(level)
    rng = np.random.default_rng(seed)
    faces = f.copy()
    chosen: list[int] = []
    for t in rng.permutation(len(f)):  # triangles sharing no vertex with those chosen
        if len(chosen) == flips:
            break
        if not np.isin(f[t], f[chosen]).any():
            chosen.append(int(t))
    faces[chosen] = faces[chosen][:, [0, 2, 1]]
    vertices = np.concatenate([v + [3.0 * k, 0, 0] for k in range(copies)])
    all_faces = np.concatenate([faces + k * len(v) for k in range(copies)])
    path = write_obj(tmp_path_factory.mktemp("info") / "spheres.obj", vertices, all_faces)
    report = info(path)
    assert report["triangles"] == len(all_faces) and report["vertices"] == len(vertices)
    assert report["components"] == copies
    assert report["boundary_edges"] == 0 and report["non_manifold_edges"] == 0
    assert report["closed"]
    assert report["inconsistent_edges"] == 3 * len(chosen) * copies


@pytest.mark.parametrize("nx, ny", [(1, 1), (3, 2), (5, 7)])
def test_a_grid_is_open_with_its_perimeter_as_boundary(tmp_path, nx, ny):
    gx, gy = np.meshgrid(np.arange(nx + 1.0), np.arange(ny + 1.0))
    vertices = np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], axis=1)
    faces = []
    for j in range(ny):
        for i in range(nx):
            a = j * (nx + 1) + i
            faces += [[a, a + 1, a + nx + 2], [a, a + nx + 2, a + nx + 1]]
    report = info(write_obj(tmp_path / "grid.obj", vertices, faces))
    assert report["boundary_edges"] == 2 * (nx + ny)
    assert report["non_manifold_edges"] == 0 and report["inconsistent_edges"] == 0
    assert report["components"] == 1 and not report["closed"]
    assert report["bounds"] == [[0.0, 0.0, 0.0], [float(nx), float(ny), 0.0]]


def test_three_triangles_on_one_edge_make_it_non_manifold(tmp_path):
    vertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1]]
    report = info(write_obj(tmp_path / "fan.obj", vertices, [[0, 1, 2], [1, 0, 3],
                                                             [0, 1, 4]]))
    assert report["non_manifold_edges"] == 1 and report["boundary_edges"] == 6


def test_a_cube_stored_with_a_vertex_per_face_corner_is_closed(tmp_path):
    """The surface's edges weld vertices at one position, as the normals do."""
    corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    quads = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4],
             [1, 5, 7, 3]]
    vertices, faces = [], []
    for quad in quads:
        base = len(vertices)
        vertices += corners[quad].tolist()
        faces += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
    report = info(write_obj(tmp_path / "cube.obj", vertices, faces))
    assert (report["vertices"], report["positions"]) == (24, 8)
    assert report["closed"] and report["components"] == 1
    assert report["inconsistent_edges"] == 0
    assert report["polygons"] == report["triangles"] == 12


def test_polygons_are_counted_before_triangulation(tmp_path):
    """A cube of 6 quads and a pentagon: 15 triangles from 7 polygons, in both reports."""
    v, quads = shapes.cube(1.0)
    lines = [f"v {x} {y} {z}" for x, y, z in v] + ["v 3 0 0", "v 4 0 0", "v 4.5 1 0",
                                                     "v 3.5 2 0", "v 2.5 1 0"]
    lines += ["f " + " ".join(str(i + 1) for i in q) for q in quads] + ["f 9 10 11 12 13"]
    path = tmp_path / "mixed.obj"
    path.write_text("\n".join(lines) + "\n")
    report = info(path)
    assert (report["triangles"], report["polygons"]) == (15, 7)
    assert "15 triangles (from 7 polygons)" in run_cli("info", str(path)).stdout


def test_several_meshes_give_a_list_and_a_bad_one_exits_2_with_one_line(tmp_path):
    v, f, _ = shapes.icosphere(0)
    good = write_obj(tmp_path / "a.obj", v, f)
    proc = run_cli("info", str(good), str(good), "--json")
    assert [r["triangles"] for r in json.loads(proc.stdout)] == [20, 20]
    text = run_cli("info", str(good))
    assert text.returncode == 0 and "20 triangles, 12 vertices at 12 positions" in text.stdout
    (tmp_path / "empty.obj").write_text("")
    proc = run_cli("info", str(good), str(tmp_path / "empty.obj"))
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.splitlines() == [f"polyshade: error: {tmp_path / 'empty.obj'}: "
                                        "empty file"]


def test_render_warns_of_inconsistent_winding_with_infos_count(tmp_path):
    """A sphere with three triangles flipped: ``render`` warns once, with the count
    ``info`` gives (9 edges), for smooth shading; flat shading (which the winding does not
    harm) and the intact sphere get no warning."""
    v, f, _ = shapes.icosphere(2)
    flipped = f.copy()
    chosen = [0]
    for t in range(1, len(f)):  # triangles sharing no vertex with those chosen
        if len(chosen) < 3 and not np.isin(f[t], f[chosen]).any():
            chosen.append(t)
    flipped[chosen] = flipped[chosen][:, ::-1]
    bad = write_obj(tmp_path / "bad.obj", v, flipped)
    good = write_obj(tmp_path / "good.obj", v, f)
    assert info(bad)["inconsistent_edges"] == 9
    out = str(tmp_path / "x.png")
    proc = run_cli("render", str(bad), "-o", out, "--resolution", "64,48")
    assert proc.returncode == 0
    assert proc.stderr.splitlines()[0] == (
        f"polyshade: warning: {bad}: 9 edges are wound inconsistently (their two faces run "
        "them the same way): smooth shading shows dark patches there")
    report = json.loads(run_cli("render", str(bad), "-o", out, "--resolution", "64,48",
                                "--json", "-q").stdout)
    assert len(report["warnings"]) == 1
    for args in ([str(bad), "--shading", "flat"], [str(good)]):
        proc = run_cli("render", *args, "-o", out, "--resolution", "64,48")
        assert proc.returncode == 0 and "warning" not in proc.stderr


def test_info_takes_drop_invalid_as_its_error_suggests(tmp_path):
    """The error for NaN coordinates suggests --drop-invalid; info has it too and then
    reports the rest of the mesh with the warning."""
    path = tmp_path / "nan.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv nan 0 1\nf 1 2 3\nf 1 2 4\n")
    refused = run_cli("info", str(path))
    assert refused.returncode == 2 and "--drop-invalid" in refused.stderr
    report = json.loads(run_cli("info", str(path), "--drop-invalid", "--json").stdout)
    assert report["triangles"] == 1 and len(report["warnings"]) == 1
    assert "dropped 1 face using 1 vertex" in report["warnings"][0]


def test_info_describes_each_object_of_a_scene_file_as_render_loads_it(tmp_path):
    """A scene file: a report for each object (naming the scene and the object), a mesh two
    objects share loaded once and reported for both; the scene's ``drop_invalid`` applies
    as it does to render."""
    path = tmp_path / "nan.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv nan 0 1\nf 1 2 3\nf 1 2 4\n")
    v, f, _ = shapes.icosphere(0)
    write_obj(tmp_path / "ball.obj", v, f)
    scene = tmp_path / "s.toml"
    scene.write_text('[render]\ndrop_invalid = true\n[[object]]\nmesh = "ball.obj"\n'
                     '[[object]]\nmesh = "nan.obj"\n[[object]]\nmesh = "ball.obj"\n'
                     "translate = [2, 0, 0]\n")
    reports = json.loads(run_cli("info", str(scene), "--json").stdout)
    assert [(r["scene"], r["object"], r["triangles"]) for r in reports] == [
        (str(scene), 1, 20), (str(scene), 2, 1), (str(scene), 3, 20)]
    lines = run_cli("info", str(scene)).stdout.splitlines()
    assert lines[0] == f"{scene}: object[1]: {tmp_path / 'ball.obj'}"
    scene.write_text('[[object]]\nmesh = "nan.obj"\n')
    refused = run_cli("info", str(scene))
    assert refused.returncode == 2 and "--drop-invalid" in refused.stderr


@pytest.mark.parametrize("kd, vertex_colors, sources, said", [
    (True, False, ["mtl_kd"], "colors (from MTL Kd)"),
    (False, True, ["vertex"], "colors (per vertex)"),
    (True, True, ["vertex", "mtl_kd"], "colors (per vertex times MTL Kd)"),
    (False, False, [], "positions only"),
])
def test_the_report_says_where_an_objs_colours_come_from(tmp_path, kd, vertex_colors,
                                                          sources, said):
    """MTL ``Kd``, the ``v`` statements' colours, both or neither: ``colors`` as before in
    the JSON report, ``color_sources`` saying which, and the text report's stored line."""
    term = "Kd 0.8 0.1 0.1" if kd else "Ks 0.5 0.5 0.5"
    (tmp_path / "m.mtl").write_text(f"newmtl red\n{term}\n")
    rgb = " 0.2 0.6 0.2" if vertex_colors else ""
    (tmp_path / "t.obj").write_text(
        f"mtllib m.mtl\nv 0 0 0{rgb}\nv 1 0 0{rgb}\nv 0 1 0{rgb}\nusemtl red\nf 1 2 3\n")
    report = info(tmp_path / "t.obj")
    assert report["colors"] == bool(sources) and report["color_sources"] == sources
    assert f"  stored: {said}\n" in run_cli("info", str(tmp_path / "t.obj")).stdout


def test_a_plys_vertex_colours_are_per_vertex(tmp_path):
    header = ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
              "property float z\nproperty uchar red\nproperty uchar green\n"
              "property uchar blue\nelement face 1\nproperty list uchar int vertex_indices\n"
              "end_header\n")
    (tmp_path / "c.ply").write_text(header + "0 0 0 255 0 0\n1 0 0 0 255 0\n0 1 0 0 0 255\n"
                                    "3 0 1 2\n")
    report = info(tmp_path / "c.ply")
    assert report["colors"] and report["color_sources"] == ["vertex"]
    assert "  stored: colors (per vertex)\n" in run_cli("info", str(tmp_path / "c.ply")).stdout

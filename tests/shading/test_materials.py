"""Materials from the file: an OBJ's ``usemtl`` groups shaded with their MTL Ka, Kd, Ks and
Ns, unless the scene file or the command line gives the term."""

from __future__ import annotations

import json

import numpy as np
import pytest
from inprocess import run_cli

from polyshade_cli.io.mesh import load_mesh
from polyshade_cli.library.compose import render_scene
from polyshade_cli.scene import schema
from polyshade_cli.scene.model import (
    CameraSettings,
    Light,
    Material,
    RenderSettings,
    Scene,
    SceneObject,
)

LIGHT = np.array([0.3, 0.5, 0.8])
AMBIENT = 0.2
MTL = """newmtl shiny
Ka 0.3 0.1 0.2
Kd 0.9 0.5 0.1
Ks 0.6 0.3 0.0
Ns 12
# a comment line
newmtl matte
Kd 0.2 0.4 0.8
Ka 0.5
Ks 0 0 0
Ns 3
"""
OBJ = """mtllib two.mtl
v -2 -1 0
v 0 -1 0
v 0 1 0
v -2 1 0
v 0.1 -1 0
v 2 -1 0
v 2 1 0
v 0.1 1 0
usemtl shiny
f 1 2 3 4
usemtl matte
f 5 6 7 8
"""


@pytest.fixture()
def two_materials(tmp_path):
    (tmp_path / "two.mtl").write_text(MTL)
    path = tmp_path / "two.obj"
    path.write_text(OBJ)
    return path


def expected(material: Material, kd_color, to_viewer=(0.0, 0.0, 1.0)) -> np.ndarray:
    """The model for the plane's normal +Z under the white directional light: (3,)."""
    n, v = np.array([0.0, 0.0, 1.0]), np.asarray(to_viewer)
    light = LIGHT / np.linalg.norm(LIGHT)
    h = (light + v) / np.linalg.norm(light + v)
    od = np.asarray(material.color) * np.asarray(kd_color)
    i = (material.ka * AMBIENT * od + material.kd * od * max(n @ light, 0.0)
         + material.ks * np.asarray(material.specular_color) * max(n @ h, 0.0) ** material.ns)
    return np.clip(i, 0.0, 1.0)


def render(path, obj: SceneObject | None = None):
    obj = obj or SceneObject(mesh=path)
    scene = Scene(objects=(obj,),
                  render=RenderSettings(width=80, height=40, shading="flat", transparent=True),
                  camera=CameraSettings(orthographic=True), lights=(Light("directional",
                                                                          tuple(LIGHT)),),
                  ambient=(AMBIENT,) * 3)
    result = render_scene(scene)
    left, right = result.image[20, 30], result.image[20, 50]  # the quads span 22-58
    assert left[3] == 1 and right[3] == 1
    return left[:3], right[:3]


def test_each_group_has_its_own_closed_form_intensity(two_materials):
    """Each usemtl group shows the model with its own terms: ka the largest component of
    Ka, ks and the specular colour from Ks (ks Os = Ks), ns from Ns, Od the material's
    colour times Kd."""
    mesh = load_mesh(two_materials)
    assert [m.name for m in mesh.materials] == ["shiny", "matte"]
    assert mesh.face_materials.tolist() == [0, 0, 1, 1]
    base = Material()
    shiny = Material(color=base.color, ka=0.3, kd=base.kd, ks=0.6, ns=12.0,
                     specular_color=(1.0, 0.5, 0.0))
    matte = Material(color=base.color, ka=0.5, kd=base.kd, ks=0.0, ns=3.0)
    left, right = render(two_materials)
    np.testing.assert_allclose(left, expected(shiny, (0.9, 0.5, 0.1)), atol=2e-6)
    np.testing.assert_allclose(right, expected(matte, (0.2, 0.4, 0.8)), atol=2e-6)


def test_the_scene_and_the_command_line_override_the_file(two_materials, tmp_path):
    """A term the scene gives (``material_given``) replaces the file's in every group; the
    others stay the file's. The command line's ``--material ks=0`` removes both groups'
    highlights, as a scene file's ``material = { ns = 5 }`` sets both exponents."""
    given = SceneObject(mesh=two_materials, material=Material(ns=5.0),
                        material_given=frozenset({"ns"}))
    left, _ = render(two_materials, given)
    shiny = Material(ka=0.3, ks=0.6, ns=5.0, specular_color=(1.0, 0.5, 0.0))
    np.testing.assert_allclose(left, expected(shiny, (0.9, 0.5, 0.1)), atol=2e-6)
    scene = schema.apply_overrides(Scene(objects=(SceneObject(mesh=two_materials),)),
                                   {"material": {"ks": 0.0}})
    assert scene.objects[0].material_given == {"ks"}
    left, _ = render(two_materials, scene.objects[0])
    np.testing.assert_allclose(left, expected(Material(ka=0.3, ks=0.0, ns=12.0),
                                              (0.9, 0.5, 0.1)), atol=2e-6)
    scene_file = tmp_path / "s.toml"
    scene_file.write_text(f'[[object]]\nmesh = "{two_materials}"\nmaterial = {{ ns = 5 }}\n')
    from polyshade_cli.scene.sections import load_scene
    from polyshade_cli.shading import METHODS

    assert load_scene(scene_file, METHODS).objects[0].material_given == {"ns"}


def test_bad_terms_are_warnings_and_ignored(tmp_path):
    """A bad Ns or Ks is a warning naming the library and the material, and is ignored: the
    group keeps the object's own term."""
    (tmp_path / "two.mtl").write_text("newmtl shiny\nNs lots\nKs 2 0 0\nnewmtl matte\n"
                                      "Ns 3\n")
    path = tmp_path / "two.obj"
    path.write_text(OBJ)
    mesh = load_mesh(path)
    library = tmp_path / "two.mtl"
    assert f"{library}: material shiny: Ns is not one number; ignored" in mesh.warnings
    assert f"{library}: material shiny: Ks outside [0, 1]; ignored" in mesh.warnings
    assert [m.terms for m in mesh.materials] == [{}, {"ns": 3.0}]
    proc = run_cli("render", str(path), "-o", str(tmp_path / "x.png"), "--json")
    assert proc.returncode == 0 and "Ns is not one number" in proc.stderr


def test_info_lists_the_materials_and_their_terms(two_materials):
    proc = run_cli("info", str(two_materials), "--json")
    report = json.loads(proc.stdout)
    shiny = {"Kd": [0.9, 0.5, 0.1], "ka": 0.3, "ks": 0.6, "specular_color": [1.0, 0.5, 0.0],
             "ns": 12.0}
    assert report["materials"] == {"shiny": shiny,
                                   "matte": {"Kd": [0.2, 0.4, 0.8], "ka": 0.5, "ks": 0.0,
                                             "specular_color": [1.0, 1.0, 1.0], "ns": 3.0}}
    (two_materials.parent / "two.mtl").write_text("newmtl shiny\nKd 1 0 0\n")
    report = json.loads(run_cli("info", str(two_materials), "--json").stdout)
    assert report["materials"] == {"shiny": {"Kd": [1.0, 0.0, 0.0]}, "matte": {}}
    assert "materials: shiny, matte" in run_cli("info", str(two_materials)).stdout


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong", "fast-phong"])
def test_many_materials_shade_each_face_as_its_material_alone(tmp_path, shading):
    """A smooth bumpy grid of quads cycling through five materials (two of them equal, so
    four distinct): every pixel equals, bit for bit, the render of the same mesh with its
    face's material on every face; the materials are shaded part by part
    (``prepare.mesh_of_faces``), each on the faces it shows."""
    from polyshade_cli.library.compose import load_meshes, prepare_objects, rasterize_view

    n = 12
    xs, ys = np.meshgrid(np.linspace(-1, 1, n + 1), np.linspace(-1, 1, n + 1))
    zs = 0.15 * np.sin(3 * xs) * np.cos(2 * ys)
    vertices = "".join(f"v {x} {y} {z}\n" for x, y, z in zip(xs.ravel(), ys.ravel(),
                                                                zs.ravel(), strict=True))
    names = ["a", "b", "c", "a2", "d"]
    mtl = "".join(f"newmtl {m}\nKs {ks} {ks} {ks}\nNs {ns}\nKa {ka}\n" for m, ks, ns, ka in
                  zip(names, (0.5, 0.9, 0.0, 0.5, 0.3), (10, 80, 5, 10, 300),
                      (0.2, 0.4, 0.6, 0.2, 1.0), strict=True))
    (tmp_path / "m.mtl").write_text(mtl)

    def grid(material_of) -> str:
        lines = []
        for j in range(n):
            for i in range(n):
                a = j * (n + 1) + i + 1
                lines += [f"usemtl {material_of(i, j)}", f"f {a} {a + 1} {a + n + 2} {a + n + 1}"]
        return "mtllib m.mtl\n" + vertices + "\n".join(lines) + "\n"

    def scene_of(path):
        return Scene(objects=(SceneObject(mesh=path),),
                     render=RenderSettings(width=90, height=70, shading=shading),
                     camera=CameraSettings(elevation=35.0),
                     lights=(Light("point", (0.3, 0.8, 1.5)),), ambient=(0.2, 0.2, 0.2))

    cycle = (tmp_path / "cycle.obj")
    cycle.write_text(grid(lambda i, j: names[(i + 2 * j) % len(names)]))
    scene = scene_of(cycle)
    mixed = render_scene(scene).image
    objects = prepare_objects(scene, load_meshes(scene))
    frags = rasterize_view(scene, objects).fragments
    material = objects[0].face_materials[frags.face]
    assert len(np.unique(material)) == 5
    for index, name in enumerate(names):
        alone = tmp_path / f"{name}.obj"
        alone.write_text(grid(lambda i, j, name=name: name))
        image = render_scene(scene_of(alone)).image.reshape(-1, 4)
        mine = frags.pixel[material == index]
        assert len(mine) > 50
        np.testing.assert_array_equal(mixed.reshape(-1, 4)[mine], image[mine])


def test_mtl_problems_are_one_line_each_naming_the_materials(tmp_path):
    """Bad statements: 1 or 3 numbers spelled in ASCII for colours, one number for Ns, each
    problem one line per library however often it occurs (the materials named, five at
    most); materials defined twice and used materials no library defines are said; a
    Latin-1 name matches in the OBJ and the MTL alike."""
    names = [f"m{k}" for k in range(8)]
    mtl = "".join(f"newmtl {m}\nKs 2 2 2\nKs 2 2 2\n" for m in names)
    mtl += ("newmtl a\nKs 0.2 0.8\nKa 1 1 1 1\nNs\nNs 5 extra\nKd 0_1 0 0\n"
            "Ka \u0663 0 0\nnewmtl a\nKd 0.5 0.5 0.5\n")
    (tmp_path / "p.mtl").write_bytes(mtl.encode() + "newmtl caf\xe9\nKs 0.5\n".encode("latin-1"))
    obj = "mtllib p.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\n"
    obj += "".join(f"usemtl {m}\nf 1 2 3\n" for m in [*names, "a", "nosuch"])
    path = tmp_path / "p.obj"
    path.write_bytes(obj.encode() + "usemtl caf\xe9\nf 1 2 3\n".encode("latin-1"))
    mesh = load_mesh(path)
    library = tmp_path / "p.mtl"
    assert mesh.warnings == (
        f"{library}: materials m0, m1, m2, m3, m4 and 3 more: Ks outside [0, 1]; ignored",
        f"{library}: material a: Ks is not 1 or 3 numbers; ignored",
        f"{library}: material a: Ka is not 1 or 3 numbers; ignored",
        f"{library}: material a: Ns is not one number; ignored",
        f"{library}: material a: Kd is not 1 or 3 numbers; ignored",
        f"{library}: material a: defined again (the later statements replace the earlier)",
        f"{path}: no material library defines material nosuch; the scene's material is used",
        f"{path}: materials without a Kd colour: m0, m1, m2, m3, m4, m5, m6, m7, caf\xe9",
    )
    by_name = {m.name: m.terms for m in mesh.materials}
    assert by_name["caf\xe9"] == {"ks": 0.5, "specular_color": (1.0, 1.0, 1.0)}
    assert by_name["a"] == {} and by_name["m0"] == {}


@pytest.mark.parametrize("rows, warning", [
    (["0 0 0 1 0.5 0", "1 0 0 0 1 0", "0 1 0 a b c"], "that are not numbers; ignored"),
    (["0 0 0 1 0.5 0", "1 0 0 0 1 0", "0 1 0 0_1 0 0"], "that are not numbers; ignored"),
    (["0 0 0 1 0.5", "1 0 0 0 1", "0 1 0 1 1"], "v lines of 5 numbers (neither x y z [w] nor"),
    (["0 0 0 1 1 1 1", "1 0 0 1 1 1 1", "0 1 0 1 1 1 1"], "v lines of 7 numbers"),
    (["0 0 0 1 2 0", "1 0 0 0 1 0", "0 1 0 1 1 1"], "vertex colours outside [0, 1]; ignored"),
    (["0 0 0 1 1 1", "1 0 0", "0 1 0 1 1 1"], "on some vertices only; ignored"),
])
def test_bad_vertex_colours_are_one_warning(tmp_path, rows, warning):
    path = tmp_path / "c.obj"
    path.write_text("".join(f"v {r}\n" for r in rows) + "f 1 2 3\n")
    mesh = load_mesh(path)
    assert mesh.colors is None and len(mesh.warnings) == 1 and warning in mesh.warnings[0]


def test_a_w_coordinate_is_not_a_colour(tmp_path):
    path = tmp_path / "w.obj"
    path.write_text("v 0 0 0 1\nv 1 0 0 1\nv 0 1 0 1\nf 1 2 3\n")
    mesh = load_mesh(path)
    assert mesh.colors is None and mesh.warnings == ()

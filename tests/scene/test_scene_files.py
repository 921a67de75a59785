"""Tests of polyshade_cli.scene.sections, fields and tomlfile: TOML scene files into
validated scenes."""

from __future__ import annotations

import copy
import datetime
import math
import os
import re
import tomllib
from collections.abc import Iterator
from pathlib import Path

import pytest
from conftest import REPO, examples
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from polyshade_cli.errors import InputError
from polyshade_cli.scene import sections, tomlfile
from polyshade_cli.scene.model import (
    DEFAULT_AMBIENT,
    CameraSettings,
    Light,
    Material,
    RenderSettings,
    Scene,
    SceneObject,
)
from polyshade_cli.shading import METHODS


def load_scene(path: Path) -> Scene:
    """``sections.load_scene`` with the registered shading methods."""
    return sections.load_scene(path, METHODS)

# --- helpers -----------------------------------------------------------------------------------


def toml_string(text: str) -> str:
    """A TOML basic string holding ``text``."""
    escaped = []
    for char in text:
        if char in '"\\':
            escaped.append("\\" + char)
        elif ord(char) < 0x20 or ord(char) == 0x7F:
            escaped.append(f"\\u{ord(char):04X}")
        else:
            escaped.append(char)
    return '"' + "".join(escaped) + '"'


def toml_value(value: object) -> str:
    """``value`` as an inline TOML value (tables become inline tables)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return "nan" if math.isnan(value) else repr(value)
    if isinstance(value, str):
        return toml_string(value)
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(item) for item in value) + "]"
    if isinstance(value, dict):
        return (
            "{" + ", ".join(f"{toml_string(k)} = {toml_value(v)}" for k, v in value.items()) + "}"
        )
    assert isinstance(value, datetime.date | datetime.time), value
    return value.isoformat()


def to_toml(document: dict[str, object]) -> str:
    """A TOML document whose top-level keys are ``document``'s, with inline values."""
    return "".join(f"{toml_string(key)} = {toml_value(value)}\n" for key, value in document.items())


def write(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` (creating its folder) and return ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


def touch(path: Path) -> Path:
    """Create an empty placeholder mesh file at ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.touch()
    return path


def assert_one_line_error(error: InputError, path: Path, *fragments: str) -> None:
    """Check ``error``'s message is one line naming ``path`` and containing ``fragments``."""
    message = str(error)
    assert len(message.splitlines()) == 1, message
    assert message.startswith(f"{path}: "), message
    for fragment in fragments:
        assert fragment in message, message


FULL_SCENE = """\
[render]
resolution = [640, 480]
shading = "gouraud"
background = [0.1, 0.2, 0.3]
no_background = true
specular_model = "phong"
perspective_correct = true
backface_culling = true
crease_angle = 45
recompute_normals = true

[camera]
position = [0, 1, 5]
focal_point = [0.0, 0.5, 0]
view_up = [0, 1, 0]
view_angle = 45.5
orthographic = true
azimuth = -30
elevation = 400
up = "Z"

[ambient]
color = [0.2, 0.2, 2]

[[light]]
type = "directional"
direction = [-1, 2, 3]
color = [2, 1.5, 1]

[[light]]
type = "point"
position = [1, 2, 3]
attenuation = [1, 0.1, 0.01]

[[object]]
mesh = "../meshes/sphere.ply"
translate = [1, 2, 3]
rotate = [90, 0, -45]
scale = 2
shading = "flat"
crease_angle = 30
[object.material]
color = [1, 0, 0]
ka = 0.5
kd = 1
ks = 0.25
ns = 10
specular_color = [0.5, 0.5, 0.5]

[[object]]
mesh = "cube.obj"
scale = [1, -2, 3.5]
material = { ns = 0 }
"""


# --- valid scenes ------------------------------------------------------------------------------


def test_full_scene_round_trips(tmp_path: Path) -> None:
    sphere = touch(tmp_path / "meshes" / "sphere.ply")
    cube = touch(tmp_path / "scenes" / "cube.obj")
    path = write(tmp_path / "scenes" / "full.toml", FULL_SCENE)

    loaded = load_scene(path)

    assert loaded.source == path
    assert loaded.render == RenderSettings(
        width=640,
        height=480,
        shading="gouraud",
        background=(0.1, 0.2, 0.3),
        transparent=True,
        specular_model="phong",
        perspective_correct=True,
        backface_culling=True,
        crease_angle=45.0,
        recompute_normals=True,
    )
    assert loaded.camera == CameraSettings(
        position=(0.0, 1.0, 5.0),
        focal_point=(0.0, 0.5, 0.0),
        view_up=(0.0, 1.0, 0.0),
        view_angle=45.5,
        orthographic=True,
        azimuth=-30.0,
        elevation=400.0,
        up="+Z",
    )
    assert loaded.ambient == (0.2, 0.2, 2.0)
    assert loaded.lights == (
        Light(type="directional", vector=(-1.0, 2.0, 3.0), color=(2.0, 1.5, 1.0)),
        Light(type="point", vector=(1.0, 2.0, 3.0), attenuation=(1.0, 0.1, 0.01)),
    )
    first, second = loaded.objects
    assert first == SceneObject(
        mesh=first.mesh,
        translate=(1.0, 2.0, 3.0),
        rotate=(90.0, 0.0, -45.0),
        scale=(2.0, 2.0, 2.0),
        material=Material(
            color=(1.0, 0.0, 0.0), ka=0.5, kd=1.0, ks=0.25, ns=10.0, specular_color=(0.5,) * 3
        ),
        shading="flat",
        crease_angle=30.0,
        material_given=frozenset({"color", "ka", "kd", "ks", "ns", "specular_color"}),
    )
    assert first.mesh.is_absolute() and first.mesh.samefile(sphere)
    assert first.mesh.name == "sphere.ply"
    assert second == SceneObject(mesh=cube, scale=(1.0, -2.0, 3.5), material=Material(ns=0.0),
                                 material_given=frozenset({"ns"}))


def test_numbers_are_floats_and_sizes_ints(tmp_path: Path) -> None:
    touch(tmp_path / "m.ply")
    path = write(tmp_path / "a.toml", FULL_SCENE.replace("../meshes/sphere.ply", "m.ply"))
    touch(tmp_path / "cube.obj")
    loaded = load_scene(path)
    assert type(loaded.render.width) is int and type(loaded.render.height) is int
    assert type(loaded.render.crease_angle) is float
    assert all(type(c) is float for c in loaded.camera.position or ())
    assert type(loaded.objects[0].material.kd) is float


def test_defaults_when_sections_missing(tmp_path: Path) -> None:
    mesh = touch(tmp_path / "m.ply")
    path = write(tmp_path / "a.toml", '[[object]]\nmesh = "m.ply"\n')

    loaded = load_scene(path)

    assert loaded == Scene(objects=(SceneObject(mesh=mesh),), source=path)
    assert loaded.render == RenderSettings()
    assert loaded.camera == CameraSettings()
    assert loaded.lights == ()
    assert loaded.ambient is None  # the renderer uses DEFAULT_AMBIENT
    assert DEFAULT_AMBIENT == (0.1, 0.1, 0.1)


def test_empty_sections_give_defaults(tmp_path: Path) -> None:
    touch(tmp_path / "m.ply")
    text = '[render]\n[camera]\n[ambient]\n[[object]]\nmesh = "m.ply"\n[object.material]\n'
    loaded = load_scene(write(tmp_path / "a.toml", text))
    assert loaded.render == RenderSettings()
    assert loaded.camera == CameraSettings()
    assert loaded.ambient is None
    assert loaded.objects[0].material == Material()


def test_relative_mesh_is_resolved_against_scene_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    mesh = touch(tmp_path / "data" / "meshes" / "bunny.ply")
    write(tmp_path / "data" / "scenes" / "a.toml", '[[object]]\nmesh = "../meshes/bunny.ply"\n')
    monkeypatch.chdir(tmp_path)  # the scene path is relative to the working directory

    loaded = load_scene(Path("data/scenes/a.toml"))

    assert loaded.source == Path("data/scenes/a.toml")
    resolved = loaded.objects[0].mesh
    assert resolved.is_absolute()
    assert resolved.samefile(mesh)


def test_absolute_mesh_path(tmp_path: Path) -> None:
    mesh = touch(tmp_path / "elsewhere" / "m.stl")
    path = write(tmp_path / "scenes" / "a.toml", f"[[object]]\nmesh = {toml_string(str(mesh))}\n")
    assert load_scene(path).objects[0].mesh == mesh


def test_mesh_symlink_keeps_its_name(tmp_path: Path) -> None:
    target = touch(tmp_path / "blob")
    (tmp_path / "m.ply").symlink_to(target)
    path = write(tmp_path / "a.toml", '[[object]]\nmesh = "m.ply"\n')
    assert load_scene(path).objects[0].mesh == tmp_path / "m.ply"


@pytest.mark.parametrize(
    ("written", "stored"), [("+Y", "+Y"), ("Y", "+Y"), ("-Z", "-Z"), ("X", "+X"), ("-X", "-X")]
)
def test_up_axis_sign_is_optional(tmp_path: Path, written: str, stored: str) -> None:
    touch(tmp_path / "m.ply")
    text = f'[camera]\nup = "{written}"\n[[object]]\nmesh = "m.ply"\n'
    assert load_scene(write(tmp_path / "a.toml", text)).camera.up == stored


def test_shading_methods_are_looked_up_at_call_time(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    touch(tmp_path / "m.ply")
    text = '[render]\nshading = "toon"\n[[object]]\nmesh = "m.ply"\nshading = "toon"\n'
    path = write(tmp_path / "a.toml", text)
    with pytest.raises(InputError):
        load_scene(path)
    monkeypatch.setitem(METHODS, "toon", METHODS["phong"])
    loaded = load_scene(path)
    assert loaded.render.shading == "toon"
    assert loaded.objects[0].shading == "toon"


def test_samples_key_is_read(tmp_path: Path) -> None:
    touch(tmp_path / "m.ply")
    text = '[render]\nsamples = 3\n[[object]]\nmesh = "m.ply"\n'
    assert load_scene(write(tmp_path / "a.toml", text)).render.samples == 3


def test_camera_cross_checks_need_all_fields(tmp_path: Path) -> None:
    touch(tmp_path / "m.ply")
    text = '[camera]\nposition = [0, 0, 1]\nview_up = [0, 0, 1]\n[[object]]\nmesh = "m.ply"\n'
    assert load_scene(write(tmp_path / "a.toml", text)).camera.view_up == (0.0, 0.0, 1.0)


def test_extreme_but_bounded_camera_is_accepted(tmp_path: Path) -> None:
    touch(tmp_path / "m.ply")
    text = (
        "[camera]\nposition = [-1e9, 0, 0]\nfocal_point = [1e9, 0, 0]\n"
        'view_up = [0, 1e-300, 0]\n[[object]]\nmesh = "m.ply"\n'
    )
    assert load_scene(write(tmp_path / "a.toml", text)).camera.view_up == (0.0, 1e-300, 0.0)


@pytest.mark.parametrize("line, key", [
    ("[camera]\nposition = [-1e308, 0, 0]", "[camera] position[1]"),
    ("[camera]\nview_angle = 0.01", "[camera] view_angle"),
    ("[ambient]\ncolor = [1e39, 0, 0]", "[ambient] color[1]"),
])
def test_values_that_would_overflow_float32_are_refused(tmp_path: Path, line: str,
                                                        key: str) -> None:
    touch(tmp_path / "m.ply")
    path = write(tmp_path / "a.toml", line + '\n[[object]]\nmesh = "m.ply"\n')
    with pytest.raises(InputError, match=re.escape(key)):
        load_scene(path)


# --- broken scenes -----------------------------------------------------------------------------

OBJECT = '[[object]]\nmesh = "m.ply"\n'

BROKEN_SCENES = [
    ("[render]\nresolutoin = [10, 10]\n" + OBJECT, "unknown key [render] resolutoin"),
    ("[render]\nresolution = [0, 10]\n" + OBJECT, "[render] resolution[1]"),
    ("[render]\nresolution = [10, 16385]\n" + OBJECT, "[render] resolution[2]"),
    ("[render]\nresolution = [640]\n" + OBJECT, "[render] resolution"),
    ("[render]\nresolution = [640.0, 480]\n" + OBJECT, "[render] resolution[1]"),
    ("[render]\nresolution = [true, 480]\n" + OBJECT, "[render] resolution[1]"),
    ("[render]\nsamples = 0\n" + OBJECT, "[render] samples: expected an integer in [1, 16]"),
    ("[render]\nsamples = 2.0\n" + OBJECT, "[render] samples"),
    ("[render]\nsamples = true\n" + OBJECT, "[render] samples"),
    ("[render]\nsamples = 17\n" + OBJECT, "[render] samples"),
    ('[render]\nshading = "Phong"\n' + OBJECT, "[render] shading"),
    ("[render]\nbackground = [1, 1, 2]\n" + OBJECT, "[render] background[3]"),
    ("[render]\nbackground = 0.5\n" + OBJECT, "[render] background"),
    ("[render]\nno_background = 1\n" + OBJECT, "[render] no_background"),
    ('[render]\nspecular_model = "cook-torrance"\n' + OBJECT, "[render] specular_model"),
    ("[render]\ncrease_angle = 181\n" + OBJECT, "[render] crease_angle"),
    ("render = 3\n" + OBJECT, "[render]: expected a table"),
    ("[camera]\nview_angle = 200\n" + OBJECT,
     "[camera] view_angle: expected a number in [0.1, 179]"),
    ("[camera]\nview_angle = 0\n" + OBJECT, "[camera] view_angle"),
    ("[camera]\nview_angle = 180.0\n" + OBJECT, "[camera] view_angle"),
    ("[camera]\nview_angle = true\n" + OBJECT, "[camera] view_angle"),
    ('[camera]\nposition = "here"\n' + OBJECT, "[camera] position"),
    ("[camera]\nposition = { x = 1 }\n" + OBJECT, "[camera] position"),
    ('[camera]\nposition = [1, "2", 3]\n' + OBJECT, "[camera] position[2]"),
    ("[camera]\nposition = [1, 2, 3]\nfocal_point = [1, 2, 3.0]\n" + OBJECT, "[camera] position"),
    (
        "[camera]\nposition = [0, 0, 5]\nfocal_point = [0, 0, 0]\nview_up = [0, 0, -2]\n" + OBJECT,
        "[camera] view_up",
    ),
    ("[camera]\nview_up = [0, 0, 0]\n" + OBJECT, "[camera] view_up"),
    ('[camera]\nup = "W"\n' + OBJECT, "[camera] up"),
    ('[camera]\nup = "+w"\n' + OBJECT, "[camera] up"),
    ("[camera]\nazimuth = nan\n" + OBJECT, "[camera] azimuth"),
    ("[camera]\nelevation = -inf\n" + OBJECT, "[camera] elevation"),
    ("[camera]\nelevation = 1e400\n" + OBJECT, "[camera] elevation"),
    ("[camera]\northographic = 0\n" + OBJECT, "[camera] orthographic"),
    ("[ambient]\ncolor = [-1, 0, 0]\n" + OBJECT, "[ambient] color[1]"),
    ("[ambient]\ncolour = [1, 0, 0]\n" + OBJECT, "unknown key [ambient] colour"),
    ("[[light]]\ndirection = [0, 0, 1]\n" + OBJECT, "light[1].type"),
    ('[[light]]\ntype = "spot"\n' + OBJECT, "light[1].type"),
    ('[[light]]\ntype = "directional"\n' + OBJECT, "light[1].direction"),
    ('[[light]]\ntype = "directional"\ndirection = [0, 0, 0]\n' + OBJECT, "light[1].direction"),
    (
        '[[light]]\ntype = "directional"\ndirection = [0, 0, 1]\nposition = [0, 0, 1]\n' + OBJECT,
        "light[1].position",
    ),
    (
        '[[light]]\ntype = "directional"\ndirection = [0, 0, 1]\nattenuation = [1, 0, 0]\n'
        + OBJECT,
        "light[1].attenuation",
    ),
    ('[[light]]\ntype = "point"\n' + OBJECT, "light[1].position"),
    (
        '[[light]]\ntype = "point"\nposition = [1, 1, 1]\n'
        '[[light]]\ntype = "point"\nposition = [0, 0, 1]\ndirection = [0, 0, 1]\n' + OBJECT,
        "light[2].direction",
    ),
    (
        '[[light]]\ntype = "point"\nposition = [0, 0, 1]\nattenuation = [0, 0, 0]\n' + OBJECT,
        "light[1].attenuation",
    ),
    (
        '[[light]]\ntype = "point"\nposition = [0, 0, 1]\nattenuation = [1, -1, 0]\n' + OBJECT,
        "light[1].attenuation[2]",
    ),
    (
        '[[light]]\ntype = "directional"\ndirection = [0, 0, 1]\ncolor = [-1, 1, 1]\n' + OBJECT,
        "light[1].color[1]",
    ),
    ('[[light]]\ntype = "point"\nposition = [0, 0, 1]\nfalloff = 2\n' + OBJECT, "light[1].falloff"),
    ("light = 1\n" + OBJECT, "light: expected an array of tables"),
    ("light = [1]\n" + OBJECT, "light[1]: expected a table"),
    ("[rendr]\nshading = 'flat'\n" + OBJECT, "unknown key rendr (did you mean render?)"),
    ("", "[[object]]"),
    ("[render]\n", "[[object]]"),
    ("object = []\n", "[[object]]"),
    ('[[job]]\ninput = "m.ply"\noutput = "m.png"\n',
     "a batch manifest ([defaults], [[job]]), not a scene file: render it with polyshade batch"),
    ('[object]\nmesh = "m.ply"\n', "object: expected an array of tables"),
    ("[[object]]\nscale = 2\n", "object[1].mesh"),
    ('[[object]]\nmesh = "missing.ply"\n', "object[1].mesh: mesh file not found"),
    (OBJECT + '[[object]]\nmesh = "folder"\n', "object[2].mesh: mesh is not a regular file"),
    (OBJECT + '[[object]]\nmesh = "fifo"\n', "object[2].mesh: mesh is not a regular file"),
    ('[[object]]\nmesh = "m.ply/x"\n', "object[1].mesh"),
    ('[[object]]\nmesh = "a\\u0000b"\n', "object[1].mesh"),
    ("[[object]]\nmesh = 3\n", "object[1].mesh"),
    ('[[object]]\nmesh = ""\n', "object[1].mesh"),
    (OBJECT + "scale = 0\n", "object[1].scale"),
    (OBJECT + "scale = [1, 0, 1]\n", "object[1].scale[2]"),
    (OBJECT + 'scale = "big"\n', "object[1].scale"),
    (OBJECT + "translate = [1, 2]\n", "object[1].translate"),
    (OBJECT + "rotate = [false, 0, 0]\n", "object[1].rotate[1]"),
    (OBJECT + 'shading = "toon"\n', "object[1].shading"),
    (OBJECT + "crease_angle = -1\n", "object[1].crease_angle"),
    (OBJECT + "colour = [1, 0, 0]\n", "unknown key object[1].colour"),
    (OBJECT + "material = 3\n", "object[1].material: expected a table"),
    (OBJECT + "[object.material]\nns = -1\n",
     "object[1].material.ns: expected a number in [0, 1e+06]"),
    (OBJECT + "[object.material]\nns = 3.4028235677973366e+38\n", "object[1].material.ns"),
    (OBJECT + "[object.material]\ncolor = [1, 1, 1.5]\n", "object[1].material.color[3]"),
    (OBJECT + "[object.material]\nshine = 3\n", "unknown key object[1].material.shine"),
    (OBJECT + '[object.material]\nka = "1"\n', "object[1].material.ka"),
    (OBJECT + "[object.material]\nkd = " + "9" * 400 + "\n", "object[1].material.kd"),
    (OBJECT + '"bad\\nkey" = 1\n', 'unknown key object[1]."bad\\nkey"'),
    ("[render\n" + OBJECT, "invalid TOML"),
    ("a = 1\na = 2\n" + OBJECT, "invalid TOML"),
    ("a = " + "[" * 5000 + "]" * 5000 + "\n", "invalid TOML"),
    ("a = " + "9" * 5000 + "\n", "invalid TOML: an integer has too many digits"),
]


@pytest.fixture
def scene_folder(tmp_path: Path) -> Path:
    """A folder with a placeholder mesh ``m.ply``, a folder ``folder`` and a FIFO ``fifo``."""
    touch(tmp_path / "m.ply")
    (tmp_path / "folder").mkdir()
    os.mkfifo(tmp_path / "fifo")
    return tmp_path


@pytest.mark.parametrize(("text", "fragment"), BROKEN_SCENES)
def test_broken_scene_is_one_line_input_error(scene_folder: Path, text: str, fragment: str) -> None:
    path = write(scene_folder / "broken.toml", text)
    with pytest.raises(InputError) as caught:
        load_scene(path)
    assert_one_line_error(caught.value, path, fragment)


def test_error_names_the_path_as_given(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    write(tmp_path / "scenes" / "a.toml", "[camera]\nview_angle = 200\n" + OBJECT)
    monkeypatch.chdir(tmp_path)
    with pytest.raises(InputError) as caught:
        load_scene(Path("scenes/a.toml"))
    assert str(caught.value) == (
        "scenes/a.toml: [camera] view_angle: expected a number in [0.1, 179], got 200"
    )


def test_message_examples(scene_folder: Path) -> None:
    path = write(scene_folder / "a.toml", OBJECT * 2 + "[object.material]\nns = -1\n")
    with pytest.raises(
        InputError, match=r"object\[2\]\.material\.ns: expected a number in \[0, 1e\+06\], got -1$"
    ):
        load_scene(path)


def test_invalid_toml_reports_tomllib_message(tmp_path: Path) -> None:
    path = write(tmp_path / "a.toml", "x = \n")
    with pytest.raises(InputError, match=r"a\.toml: invalid TOML: .*line 1"):
        load_scene(path)


@pytest.mark.parametrize("kind", ["missing", "folder", "fifo", "not-utf8"])
def test_unreadable_scene_file(tmp_path: Path, kind: str) -> None:
    path = tmp_path / "a.toml"
    if kind == "folder":
        path.mkdir()
    elif kind == "fifo":
        os.mkfifo(path)
    elif kind == "not-utf8":
        path.write_bytes(b'[[object]]\nmesh = "\xff.ply"\n')
    with pytest.raises(InputError) as caught:
        load_scene(path)
    assert_one_line_error(caught.value, path)


# --- property: mutated scenes fail cleanly -----------------------------------------------------

VALID_DOCUMENT: dict[str, object] = {
    "render": {
        "resolution": [64, 48],
        "shading": "phong",
        "background": [0, 0.5, 1],
        "no_background": False,
        "specular_model": "blinn",
        "perspective_correct": True,
        "backface_culling": False,
        "crease_angle": 60,
        "recompute_normals": False,
    },
    "camera": {
        "position": [0, 0, 5],
        "focal_point": [0, 0, 0],
        "view_up": [0, 1, 0],
        "view_angle": 30,
        "orthographic": False,
        "azimuth": 10,
        "elevation": -5.5,
        "up": "+Y",
    },
    "ambient": {"color": [0.1, 0.1, 0.1]},
    "light": [
        {"type": "directional", "direction": [1, 1, 1], "color": [1, 1, 1]},
        {"type": "point", "position": [0, 2, 0], "color": [3, 3, 3], "attenuation": [1, 0, 1]},
    ],
    "object": [
        {
            "mesh": "m.ply",
            "translate": [0, 0, 0],
            "rotate": [0, 90, 0],
            "scale": 1.5,
            "shading": "flat",
            "crease_angle": 30,
            "material": {
                "color": [1, 0, 0],
                "ka": 1,
                "kd": 0.9,
                "ks": 0.3,
                "ns": 40,
                "specular_color": [1, 1, 1],
            },
        },
        {"mesh": "m.ply", "scale": [1, 2, 3]},
    ],
}


def _locations(node: object, here: tuple[object, ...] = ()) -> Iterator[tuple[object, ...]]:
    """Every key or index path inside ``node`` (not ``node`` itself)."""
    children = node.items() if isinstance(node, dict) else enumerate(node)  # type: ignore[arg-type]
    for key, child in children:
        yield (*here, key)
        if isinstance(child, dict | list):
            yield from _locations(child, (*here, key))


def _tables(node: object, here: tuple[object, ...] = ()) -> Iterator[tuple[object, ...]]:
    """The paths of ``node`` and every table inside it."""
    if isinstance(node, dict):
        yield here
    if isinstance(node, dict | list):
        children = node.items() if isinstance(node, dict) else enumerate(node)
        for key, child in children:
            yield from _tables(child, (*here, key))


def _get(node: object, where: tuple[object, ...]) -> object:
    for key in where:
        node = node[key]  # type: ignore[index]
    return node


LOCATIONS = list(_locations(VALID_DOCUMENT))
TABLES = list(_tables(VALID_DOCUMENT))
KNOWN_KEYS = {where[-1] for where in LOCATIONS if isinstance(where[-1], str)}

TEXT = st.text(st.characters(exclude_categories=("Cs",)), max_size=12)
SCALARS = st.one_of(
    st.booleans(),
    st.integers(),
    st.integers(min_value=-(10**400), max_value=10**400),
    st.floats(),
    TEXT,
    st.dates(),
    st.datetimes(),
    st.times(),
)
TOML_VALUES = st.recursive(
    SCALARS,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(TEXT, inner, max_size=3),
    max_leaves=8,
)


def test_toml_helper_round_trips() -> None:
    assert tomllib.loads(to_toml(VALID_DOCUMENT)) == VALID_DOCUMENT


@pytest.fixture(scope="module")
def property_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("property")
    touch(folder / "m.ply")
    return folder


def test_valid_document_loads(property_folder: Path) -> None:
    path = write(property_folder / "valid.toml", to_toml(VALID_DOCUMENT))
    assert isinstance(load_scene(path), Scene)


@settings(max_examples=examples(400), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_mutated_scene_loads_or_fails_cleanly(property_folder: Path, data: st.DataObject) -> None:
    """A valid scene document with values replaced by generated ones of every TOML type:
    it loads, or fails with a one-line InputError."""
    document = copy.deepcopy(VALID_DOCUMENT)
    add_unknown_key = data.draw(st.booleans(), label="add unknown key")
    if add_unknown_key:
        table = _get(document, data.draw(st.sampled_from(TABLES), label="table"))
        key = data.draw(TEXT.filter(lambda k: k not in KNOWN_KEYS), label="key")
        table[key] = data.draw(TOML_VALUES, label="value")  # type: ignore[index]
    else:
        where = data.draw(st.sampled_from(LOCATIONS), label="location")
        _get(document, where[:-1])[where[-1]] = data.draw(TOML_VALUES, label="value")  # type: ignore[index]
    path = write(property_folder / "mutated.toml", to_toml(document))

    try:
        loaded = load_scene(path)
    except InputError as error:
        assert_one_line_error(error, path)
        if add_unknown_key:
            assert "unknown key" in str(error)
    else:
        assert not add_unknown_key
        assert isinstance(loaded, Scene)


def test_documented_view_example_loads(tmp_path: Path) -> None:
    doc = (REPO / "docs" / "scene-format.md").read_text(encoding="utf-8")
    example = doc.split("## `[[view]]`", 1)[1].split("```toml\n", 1)[1].split("```", 1)[0]
    touch(tmp_path / "meshes" / "bunny.ply")
    loaded = load_scene(write(tmp_path / "bunny-views.toml", example))
    assert [(v.name, v.camera.azimuth, v.camera.elevation) for v in loaded.views] == [
        ("front", 0.0, 15.0), ("side", 90.0, 15.0)]


def test_documented_example_loads(tmp_path: Path) -> None:
    doc = (REPO / "docs" / "scene-format.md").read_text(encoding="utf-8")
    example = doc.split("## Example", 1)[1].split("```toml\n", 1)[1].split("```", 1)[0]
    touch(tmp_path / "meshes" / "bunny.ply")
    touch(tmp_path / "meshes" / "floor.obj")
    loaded = load_scene(write(tmp_path / "scenes" / "example.toml", example))
    assert [obj.mesh.name for obj in loaded.objects] == ["bunny.ply", "floor.obj"]
    assert [light.type for light in loaded.lights] == ["directional", "point"]


# --- size and depth limits ---------------------------------------------------------------------


def test_a_50000_level_dotted_header_is_refused_before_parsing(
        scene_folder: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = write(scene_folder / "deep.toml", "[" + ".".join(["a"] * 50_000) + "]\n" + OBJECT)

    def no_parse(text: str) -> None:
        raise AssertionError("tomllib was called")

    import tomllib

    monkeypatch.setattr(tomllib, "loads", no_parse)
    with pytest.raises(InputError) as caught:
        load_scene(path)
    assert str(caught.value) == f"{path}: invalid TOML: nested deeper than 32 levels"


@pytest.mark.parametrize("text", [
    "a" + ".b" * 32 + " = 1\n",  # a dotted key
    "a = " + "[" * 33 + "]" * 33 + "\n",  # arrays
    "a = " + "{b = " * 32 + "1" + "}" * 32 + "\n",  # inline tables
    "[" + ".".join(["x"] * 16) + "]\n" + ".".join(["y"] * 17) + " = 1\n",  # header + key
])
def test_nesting_deeper_than_32_levels_is_refused(scene_folder: Path, text: str) -> None:
    path = write(scene_folder / "deep.toml", text + OBJECT)
    with pytest.raises(InputError) as caught:
        load_scene(path)
    assert str(caught.value) == f"{path}: invalid TOML: nested deeper than 32 levels"


@pytest.mark.parametrize(("text", "depth"), [
    ("[a]\nb = 1\n", 2),
    ("[[object]]\nmesh = 'x'\n[object.material]\ncolor = [1, 0.5, 0.2]\n", 4),
    ("a.b.c = 1\n", 3),
    ("x = 0.5\ny = 1979-05-27T07:32:00.999\n", 1),  # dots in values are not levels
    ("[a.b]\nc.d = [[1.5]]\n", 6),
    ("'a.b.c' = 1\n\"d.e\" = 2\n", 1),  # nor dots in quoted keys
    ("a = \"[[[.{{{\" # [[[[.{\n", 1),  # nor in strings and comments
    ("a = '''\n[[[[.\n''''\nb = \"\"\"\n{{.\\\"\"\"\"\"\n", 1),  # multi-line strings
    ("a = [\n  1.5,\n  [2.5],\n]\n", 3),
    ("a" + ".b" * 31 + " = 1\n", 32),
])
def test_toml_depth_counts_tables_and_arrays(text: str, depth: int) -> None:
    assert tomllib.loads(text) is not None  # each is valid TOML
    assert tomlfile.toml_depth(text, 32) == depth


def test_32_levels_are_not_refused(scene_folder: Path) -> None:
    # [[object]] counts 2 levels, a.b...b 30 more
    path = write(scene_folder / "deep.toml", OBJECT + "a" + ".b" * 29 + " = 1\n")
    with pytest.raises(InputError) as caught:
        load_scene(path)
    assert "nested deeper" not in str(caught.value)
    assert "unknown key object[1].a" in str(caught.value)


def test_a_file_larger_than_1_mib_is_refused(scene_folder: Path) -> None:
    path = write(scene_folder / "big.toml", OBJECT + "# padding\n" * (1 << 17))
    with pytest.raises(InputError) as caught:
        load_scene(path)
    assert str(caught.value) == f"{path}: invalid TOML: larger than 1 MiB"
    write(path, OBJECT + "#" * ((1 << 20) - len(OBJECT)))  # exactly 1 MiB: read
    assert load_scene(path).objects


def test_the_bundled_scenes_and_the_documented_example_are_within_the_limits() -> None:
    root = REPO
    texts = [p.read_text() for p in sorted((root / "scenes").glob("*.toml"))]
    texts += re.findall(r"```toml\n(.*?)```", (root / "docs/scene-format.md").read_text(),
                        re.S)
    assert len(texts) >= 5
    for text in texts:
        assert tomlfile.toml_depth(text, tomlfile.MAX_SCENE_DEPTH) <= 5
        assert len(text.encode()) < tomlfile.MAX_SCENE_BYTES // 100


@pytest.mark.parametrize(("written", "stored"),
                         [("z", "+Z"), ("+z", "+Z"), ("-y", "-Y"), ("x", "+X"), ("Z", "+Z")])
def test_up_axis_letter_is_in_either_case_as_on_the_command_line(tmp_path: Path, written: str,
                                                                 stored: str) -> None:
    """``[camera] up = "z"`` is the axis ``--up z`` names (the command line's choices are
    case-insensitive); other strings of the scene file stay case-sensitive."""
    from polyshade_cli.cli.params import Choice
    from polyshade_cli.scene import schema

    touch(tmp_path / "m.ply")
    text = f'[camera]\nup = "{written}"\n[[object]]\nmesh = "m.ply"\n'
    assert load_scene(write(tmp_path / "a.toml", text)).camera.up == stored
    assert Choice(schema.BY_NAME["up"].kind).convert(written, None, None) == stored
    phong = '[render]\nshading = "Phong"\n[[object]]\nmesh = "m.ply"\n'
    with pytest.raises(InputError, match=r'\[render\] shading: expected one of'):
        load_scene(write(tmp_path / "b.toml", phong))


@pytest.mark.parametrize("written", ["w", "zz", "+", "-", "+-z", "ｚ"])
def test_an_up_axis_that_is_no_axis_is_refused_in_any_case(tmp_path: Path, written: str
                                                           ) -> None:
    touch(tmp_path / "m.ply")
    text = f'[camera]\nup = "{written}"\n[[object]]\nmesh = "m.ply"\n'
    with pytest.raises(InputError, match=r'\[camera\] up: expected one of "\+X"'):
        load_scene(write(tmp_path / "a.toml", text))

"""The library (issue 25) against the command line: a mesh given in memory (a trimesh, a
trimesh.Scene, arrays with colours, normals or polygons) renders to the bytes its file
renders to; an ``Image``'s arrays are the channels and levels of the files the command
line writes; a ``Renderer``'s turntable is ``--turntable``'s; every bad argument raises
``InputError`` with the command line's message, worded with the Python name, and leaves
the caller's arrays as they were; ``import polyshade_cli`` stays light."""

from __future__ import annotations

import re
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
import trimesh
from conftest import examples, write_obj
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from inprocess import run_cli

import polyshade_cli as ps
from polyshade_cli.io.color import srgb_to_linear
from polyshade_cli.library import KEYWORDS
from polyshade_cli.pipeline.transform import object_transform

SIZE = (64, 48)
RESOLUTION = "64,48"

# Two objects, each as a scene file places it: (name, translate, rotate, scale); the
# second's scale mirrors it (negative determinant: the winding is flipped)
PLACEMENTS = (("sphere", (0.5, 0.25, -1.0), (10.0, 30.0, -20.0), (1.0, 1.0, 1.0)),
              ("cone", (-1.25, 0.5, 0.75), (40.0, -15.0, 5.0), (-1.0, 0.75, 1.0)))


# --- files and renders ---------------------------------------------------------------------


def write_ply(path: Path, vertices: np.ndarray, faces: np.ndarray,
              colors: np.ndarray | None = None) -> Path:
    """Write a binary PLY of triangles: float64 positions (exactly the arrays' values), int32
    indices, and uint8 sRGB ``colors`` (V, 3) if given."""
    fields = [("xyz", "<f8", 3)]
    header = ["ply", "format binary_little_endian 1.0", f"element vertex {len(vertices)}",
              "property double x", "property double y", "property double z"]
    if colors is not None:
        fields.append(("rgb", "u1", 3))
        header += [f"property uchar {c}" for c in ("red", "green", "blue")]
    header += [f"element face {len(faces)}", "property list uchar int vertex_indices",
               "end_header"]
    rows = np.zeros(len(vertices), dtype=fields)
    rows["xyz"] = vertices
    if colors is not None:
        rows["rgb"] = colors
    face_rows = np.zeros(len(faces), dtype=[("n", "u1"), ("i", "<i4", 3)])
    face_rows["n"], face_rows["i"] = 3, faces
    path.write_bytes(("\n".join(header) + "\n").encode() + rows.tobytes() + face_rows.tobytes())
    return path


def cli_file(source: Path, out: Path, *options: str) -> Path:
    """``polyshade render SOURCE -o OUT OPTIONS`` (at ``SIZE`` unless the options say)."""
    proc = run_cli("render", str(source), "-o", str(out), "--resolution", RESOLUTION,
                   *options)
    assert proc.returncode == 0, proc.stderr
    return out


def saved(image: ps.Image, path: Path, **options) -> bytes:
    """The bytes ``image.save`` writes to ``path``."""
    assert image.save(path, **options)
    return path.read_bytes()


def read_levels(path: Path) -> np.ndarray:
    """A PNG's stored levels (H, W, C), alpha not premultiplied (as stored)."""
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)
    image = oiio.ImageInput.open(str(path), config)
    pixels = image.read_image(format=image.spec().format)
    image.close()
    return pixels


def read_exr(path: Path) -> tuple[dict[str, np.ndarray], dict]:
    """An EXR's channels by name, and its header attributes."""
    image = oiio.ImageBuf(str(path))
    spec = image.spec()
    pixels = image.get_pixels(oiio.FLOAT)
    return ({name: pixels[..., k] for k, name in enumerate(spec.channelnames)},
            {a.name: a.value for a in spec.extra_attribs})


def icosphere(subdivisions: int = 2) -> trimesh.Trimesh:
    return trimesh.creation.icosphere(subdivisions=subdivisions)


@pytest.fixture(scope="module")
def two_objects(tmp_path_factory) -> tuple[trimesh.Scene, Path]:
    """A trimesh.Scene of a sphere and a mirrored cone, each at its node's transform, and
    the scene file that places the same meshes with the same transforms."""
    folder = tmp_path_factory.mktemp("scene")
    meshes = {"sphere": icosphere(), "cone": trimesh.creation.cone(0.5, 1.0, sections=12)}
    scene = trimesh.Scene()
    text = f"[render]\nresolution = [{SIZE[0]}, {SIZE[1]}]\n"
    for name, translate, rotate, scale in PLACEMENTS:
        mesh = meshes[name]
        path = write_ply(folder / f"{name}.ply", mesh.vertices, mesh.faces)
        scene.add_geometry(mesh, node_name=name, geom_name=name,
                           transform=object_transform(translate, rotate, scale))
        text += (f'[[object]]\nmesh = "{path}"\ntranslate = {list(translate)}\n'
                 f"rotate = {list(rotate)}\nscale = {list(scale)}\n")
    scene_file = folder / "scene.toml"
    scene_file.write_text(text)
    return scene, scene_file


# --- meshes in memory render as their files ------------------------------------------------


@pytest.mark.parametrize("given_as", ["trimesh", "arrays"])
@pytest.mark.parametrize("shading", ["flat", "phong"])
def test_a_mesh_in_memory_renders_as_its_file(tmp_path, given_as, shading):
    """A trimesh icosphere, and its (vertices, faces) arrays, save the PNG bytes that its
    OBJ (positions written exactly, ``repr``) renders to on the command line."""
    mesh = icosphere()
    source = mesh if given_as == "trimesh" else (np.asarray(mesh.vertices),
                                                  np.asarray(mesh.faces))
    expected = cli_file(write_obj(tmp_path / "sphere.obj", mesh.vertices, mesh.faces),
                        tmp_path / "cli.png", "--shading", shading).read_bytes()
    image = ps.render(source, resolution=SIZE, shading=shading)
    assert saved(image, tmp_path / "lib.png") == expected


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_a_trimesh_scene_renders_as_the_scene_file_of_its_transforms(tmp_path, two_objects,
                                                                     shading):
    """A trimesh.Scene whose nodes hold the matrices ``object_transform`` makes of a scene
    file's translate, rotate and scale renders to the scene file's PNG bytes, and to its
    EXR's floats (colour, normals, positions, ids), the mirrored cone included.

    Exactly equivalent: the node's matrix is the very float64 matrix the scene file's
    object gets, both apply it as ``v @ M[:3, :3].T + M[:3, 3]`` and swap the last two
    corners of a mirrored object's faces (another rotation of the corners, such as
    reversing them, shades the same triangle with other rounding: the normals differed in
    their last bit). A matrix made otherwise (trimesh.transformations) rotates the same
    way only up to rounding, so it is not compared byte for byte."""
    scene, scene_file = two_objects
    png = cli_file(scene_file, tmp_path / "cli.png", "--shading", shading).read_bytes()
    exr, _ = read_exr(cli_file(scene_file, tmp_path / "cli.exr", "--shading", shading,
                               "--resolution", "160,120", "--aov", "all"))
    assert saved(ps.render(scene, resolution=SIZE, shading=shading), tmp_path / "l.png") == png
    image = ps.render(scene, resolution=(160, 120), shading=shading, aov="all")
    assert set(np.unique(image.object_id)) == {-1, 0, 1}
    np.testing.assert_array_equal(image.color, np.stack([exr[c] for c in "RGBA"], axis=-1))
    np.testing.assert_array_equal(image.normal, np.stack(
        [exr[f"N.{c}"] for c in "XYZ"], axis=-1))
    np.testing.assert_array_equal(image.position, np.stack(
        [exr[f"P.{c}"] for c in "XYZ"], axis=-1))
    np.testing.assert_array_equal(image.triangle_id, exr["id.triangle"])


# --- an Image's arrays are the files' channels and levels -----------------------------------


def test_depth_and_data_channels_equal_the_exrs(tmp_path, two_objects):
    """``depth`` is the EXR's Z (+inf where nothing is drawn); ``normal``, ``position``,
    ``object_id``, ``triangle_id`` and ``method`` are its channels; ``camera`` holds its
    header's matrices (fast-Phong with a tight tolerance: Phong's fallbacks beside it in
    the method channel)."""
    _, scene_file = two_objects
    channels, header = read_exr(cli_file(scene_file, tmp_path / "cli.exr", "--shading",
                                         "fast-phong", "--tolerance", "0.2", "--aov", "all"))
    image = ps.render(scene_file, shading="fast-phong", tolerance=0.2,
                      aov=["normal", "position", "id", "method"])
    assert np.isinf(image.depth).any() and np.isfinite(image.depth).any()
    np.testing.assert_array_equal(image.depth, channels["Z"])
    for name, planes in (("normal", "N"), ("position", "P")):
        np.testing.assert_array_equal(getattr(image, name), np.stack(
            [channels[f"{planes}.{c}"] for c in "XYZ"], axis=-1))
    for name, channel in (("object_id", "id.object"), ("triangle_id", "id.triangle"),
                          ("method", "method")):
        assert getattr(image, name).dtype == np.int32
        np.testing.assert_array_equal(getattr(image, name), channels[channel])
    assert len(np.unique(image.method[image.method >= 0])) >= 2
    for attribute, matrix in (("worldToCamera", image.camera.exr_world_to_camera),
                              ("worldToNDC", image.camera.exr_world_to_ndc)):
        np.testing.assert_array_equal(np.asarray(header[attribute], dtype=np.float32),
                                      matrix.T.ravel().astype(np.float32))


def test_an_image_without_aov_has_no_data_channels(two_objects):
    _, scene_file = two_objects
    image = ps.render(scene_file)
    assert image.normal is None and image.object_id is None and image.method is None


@pytest.mark.parametrize(("bit_depth", "levels"), [(8, "srgb8"), (16, "srgb16")])
def test_srgb_levels_are_the_pngs(tmp_path, two_objects, bit_depth, levels):
    """``srgb8()`` and ``srgb16()`` are the levels the 8- and 16-bit PNGs store: an opaque
    background's PNG has RGB only and the arrays alpha at full scale; a transparent one's
    PNG stores the alpha the arrays hold."""
    _, scene_file = two_objects
    for transparent in (False, True):
        options = ("--no-background",) if transparent else ()
        png = read_levels(cli_file(scene_file, tmp_path / f"{transparent}.png",
                                   "--bit-depth", str(bit_depth), *options))
        array = getattr(ps.render(scene_file, no_background=transparent), levels)()
        assert array.dtype == png.dtype == (np.uint8 if bit_depth == 8 else np.uint16)
        assert array.shape == (SIZE[1], SIZE[0], 4)
        if transparent:
            assert png.shape[2] == 4 and (array[..., 3] == 0).any()
            np.testing.assert_array_equal(array, png)
        else:
            assert png.shape[2] == 3
            np.testing.assert_array_equal(array[..., :3], png)
            assert (array[..., 3] == np.iinfo(array.dtype).max).all()


def test_repr_png_is_the_bytes_save_writes(tmp_path, two_objects):
    """Jupyter's ``_repr_png_`` shows the very PNG ``save`` writes."""
    _, scene_file = two_objects
    image = ps.render(scene_file)
    assert image._repr_png_() == saved(image, tmp_path / "image.png")
    assert image._repr_png_().startswith(b"\x89PNG\r\n\x1a\n")


# --- Renderer: the turntable ---------------------------------------------------------------


def test_renderer_turntable_is_the_clis(tmp_path):
    """A ``Renderer``'s ``turntable(8)`` in flat, Gouraud, Phong and fast-Phong saves the
    bytes of ``--turntable 8 --shading all`` (its other method, auto, is not compared)."""
    mesh = icosphere(2)  # made lopsided: no two views alike
    vertices = mesh.vertices + 0.3 * np.sin(2.0 * mesh.vertices[:, [2, 0, 1]] + 0.5)
    path = write_obj(tmp_path / "blob.obj", vertices, mesh.faces)
    template = tmp_path / "cli" / "{view}-{shading}.png"
    cli_file(path, template, "--turntable", "8", "--shading", "all",
             "--camera-elevation-angle", "20")
    renderer = ps.Renderer(path, resolution=SIZE, camera_elevation_angle=20)
    views = renderer.turntable(8)
    assert len(views) == 8
    pictures = set()
    for k, view in enumerate(views):
        for shading in ("flat", "gouraud", "phong", "fast-phong"):
            ours = saved(renderer.render(view, shading=shading), tmp_path / "lib.png")
            assert ours == (tmp_path / "cli" / f"{k}-{shading}.png").read_bytes(), (k, shading)
            pictures.add(ours)
    assert len(pictures) == 8 * 4  # the views differ: the comparison can fail


# --- colours, normals and polygons ---------------------------------------------------------


def sphere_colors(mesh: trimesh.Trimesh) -> np.ndarray:
    """(V, 3) uint8 sRGB levels varying over the sphere."""
    return np.round((np.asarray(mesh.vertices) * 0.5 + 0.5) * 255).astype(np.uint8)


def colored_sources(mesh: trimesh.Trimesh) -> dict[str, Callable[[], tuple[dict, tuple]]]:
    """By case: the ``render`` arguments of a coloured mesh, and the (vertices, faces,
    uint8 sRGB colours) of the PLY that renders the same."""
    v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    levels = sphere_colors(mesh)
    rng = np.random.default_rng(5)
    face_levels = rng.integers(0, 256, (len(f), 4), dtype=np.uint8)

    def with_visual(**visual) -> trimesh.Trimesh:
        copy = trimesh.Trimesh(v, f, process=False)
        for key, value in visual.items():
            setattr(copy.visual, key, value)
        return copy

    return {
        "uint8 sRGB": lambda: ({"source": (v, f), "colors": levels}, (v, f, levels)),
        "float linear": lambda: ({"source": (v, f), "colors": srgb_to_linear(levels)},
                                 (v, f, levels)),
        "trimesh vertex colours": lambda: (
            {"source": with_visual(vertex_colors=np.column_stack([levels, levels[:, 0]]))},
            (v, f, levels)),
        # each face's corners get their own vertices, as in the PLY of the triangle soup
        "trimesh face colours": lambda: (
            {"source": with_visual(face_colors=face_levels)},
            (v[f.ravel()], np.arange(3 * len(f)).reshape(-1, 3),
             np.repeat(face_levels[:, :3], 3, axis=0))),
    }


@pytest.mark.parametrize("case", ["uint8 sRGB", "float linear", "trimesh vertex colours",
                                  "trimesh face colours"])
def test_colours_render_as_the_ply_with_colours(tmp_path, case):
    mesh = icosphere()
    arguments, (v, f, levels) = colored_sources(mesh)[case]()
    expected = cli_file(write_ply(tmp_path / "c.ply", v, f, levels), tmp_path / "cli.png",
                        "--shading", "gouraud").read_bytes()
    plain = saved(ps.render((v, f), resolution=SIZE, shading="gouraud"), tmp_path / "p.png")
    image = ps.render(arguments.pop("source"), resolution=SIZE, shading="gouraud",
                      **arguments)
    assert saved(image, tmp_path / "lib.png") == expected != plain


def test_normals_given_are_used_and_a_trimeshs_own_are_not(tmp_path):
    """``normals=`` renders as the OBJ with those ``vn``; a trimesh's own vertex normals
    are not read unless passed (it renders as the OBJ without ``vn``)."""
    mesh = icosphere()
    v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    bent = v + 0.4 * np.sin(3.0 * v[:, [1, 2, 0]])
    bent /= np.linalg.norm(bent, axis=1, keepdims=True)
    with_vn = cli_file(write_obj(tmp_path / "n.obj", v, f, bent), tmp_path / "n.png",
                       "--shading", "phong").read_bytes()
    without = cli_file(write_obj(tmp_path / "p.obj", v, f), tmp_path / "p.png",
                       "--shading", "phong").read_bytes()
    assert with_vn != without
    own = trimesh.Trimesh(v, f, vertex_normals=bent, process=False)
    for source, normals, expected in (((v, f), bent, with_vn), (own, bent, with_vn),
                                      (own, None, without)):
        image = ps.render(source, normals=normals, resolution=SIZE, shading="phong")
        assert saved(image, tmp_path / "lib.png") == expected


def concave_prism() -> tuple[np.ndarray, list[list[int]]]:
    """A prism over a concave pentagon: its two caps (5 corners) and five quad sides, as a
    list of lists."""
    outline = np.array([(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (1.0, 0.8), (0.0, 2.0)])
    vertices = np.vstack([np.column_stack([outline, np.full(5, z)]) for z in (-0.5, 0.5)])
    faces = [[4, 3, 2, 1, 0], [5, 6, 7, 8, 9]]
    faces += [[k, (k + 1) % 5, (k + 1) % 5 + 5, k + 5] for k in range(5)]
    return vertices, faces


@pytest.mark.parametrize("shading", ["flat", "phong"])
@pytest.mark.parametrize("shape", ["concave prism (list of lists)", "cube ((F, 4) array)"])
def test_polygons_render_as_the_obj_of_the_same_polygons(tmp_path, shading, shape):
    """Polygons of 4 and 5 corners (a concave pentagon's triangulation, flat shading's one
    normal a polygon) render as the OBJ of the same ``f`` lines."""
    if shape.startswith("cube"):
        box = trimesh.creation.box()
        vertices = np.asarray(box.vertices)
        faces = np.array([[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6],
                          [0, 2, 6, 4], [1, 5, 7, 3]])
    else:
        vertices, faces = concave_prism()
    options = ("--shading", shading, "--camera-direction", "-1,-2,-3")
    expected = cli_file(write_obj(tmp_path / "p.obj", vertices, faces), tmp_path / "cli.png",
                        *options).read_bytes()
    image = ps.render((vertices, faces), resolution=SIZE, shading=shading,
                      camera_direction=(-1, -2, -3))
    assert saved(image, tmp_path / "lib.png") == expected
    assert image.triangles["input"] == sum(len(face) - 2 for face in faces)


# --- bad arguments -------------------------------------------------------------------------


def as_library_words(cli_error: str, path: Path) -> str:
    """The command line's message as the library words it: the mesh named ``mesh`` (not
    its file), options by keyword (``--drop-invalid`` is ``drop_invalid``), without click's
    ``Invalid value for`` framing and help hint."""
    message = cli_error.strip().removeprefix("polyshade: error: ")
    message = message.removesuffix(" (try 'polyshade render --help')")
    message = re.sub(r"^Invalid value for '(--[a-z-]+)': ", r"\1: ", message)
    message = message.replace(str(path), "mesh")
    return re.sub(r"--([a-z][a-z-]*)", lambda m: m[1].replace("-", "_"), message)


def changed_mesh(change: str) -> tuple[np.ndarray, np.ndarray]:
    """The icosphere's arrays with one ``change``."""
    mesh = icosphere(1)
    v, f = np.array(mesh.vertices), np.array(mesh.faces, dtype=np.int64)
    if change == "index 10**6":
        f[7, 1] = 10**6
    elif change == "negative index":
        f[3, 2] = -1
    elif change == "NaN vertex":
        v[5, 0] = np.nan
    elif change == "vertex beyond 1e9":
        v[2, 1] = 2e9
    return v, f


def copies(*arrays: np.ndarray) -> list[np.ndarray]:
    return [np.array(a, copy=True) for a in arrays]


def assert_unchanged(arrays, before) -> None:
    """The arrays hold the same bytes, dtype and shape as their copies ``before``."""
    for array, copy in zip(arrays, before, strict=True):
        assert array.dtype == copy.dtype and array.shape == copy.shape
        assert array.tobytes() == copy.tobytes()


def raised(call: Callable[[], object]) -> ps.InputError:
    """The ``InputError`` ``call`` raises (a ``ValueError`` too)."""
    with pytest.raises(ps.InputError) as info:
        call()
    assert isinstance(info.value, ValueError)
    return info.value


@pytest.mark.parametrize("change", ["index 10**6", "negative index", "NaN vertex",
                                    "vertex beyond 1e9"])
def test_a_bad_mesh_raises_the_clis_message(tmp_path, monkeypatch, change):
    """The message the command line prints for the same mesh as a PLY, with the mesh named
    ``mesh`` and ``drop_invalid`` for ``--drop-invalid``; nothing written, the arrays as
    they were."""
    v, f = changed_mesh(change)
    path = write_ply(tmp_path / "bad.ply", v, f)
    proc = run_cli("render", str(path), "-o", str(tmp_path / "x.png"))
    assert proc.returncode == 2 and not (tmp_path / "x.png").exists()
    empty = tmp_path / "cwd"
    empty.mkdir()
    monkeypatch.chdir(empty)
    before = copies(v, f)
    error = raised(lambda: ps.render((v, f), resolution=SIZE))
    assert str(error) == as_library_words(proc.stderr, path)
    assert "drop_invalid" in str(error)
    assert_unchanged((v, f), before)
    assert not list(empty.iterdir())


@pytest.mark.parametrize(("keywords", "options"), [
    ({"shading": "phongg"}, ("--shading", "phongg")),
    ({"resolution": (-5, 5)}, ("--resolution", "-5,5")),
    ({"background": (1, 0, 0), "no_background": True},
     ("--background", "1,0,0", "--no-background")),
    ({"tolerance": 2, "shading": "phong"}, ("--tolerance", "2", "--shading", "phong")),
], ids=["unknown method", "negative resolution", "background and no_background",
        "tolerance with phong"])
def test_a_bad_setting_raises_the_clis_message(tmp_path, monkeypatch, keywords, options):
    mesh = icosphere(1)
    v, f = np.array(mesh.vertices), np.array(mesh.faces)
    path = write_ply(tmp_path / "m.ply", v, f)
    proc = run_cli("render", str(path), "-o", str(tmp_path / "x.png"), *options)
    assert proc.returncode == 2 and not (tmp_path / "x.png").exists()
    monkeypatch.chdir(tmp_path)
    before = copies(v, f)
    keywords = {"resolution": SIZE, **keywords}
    error = raised(lambda: ps.render((v, f), **keywords))
    assert str(error) == as_library_words(proc.stderr, path)
    assert "--" not in str(error)
    assert_unchanged((v, f), before)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.ply"]


@pytest.mark.parametrize(("keyword", "nearest"), [("shadng", "shading"),
                                                  ("resolutoin", "resolution"),
                                                  ("camera_postion", "camera_position")])
def test_an_unknown_keyword_suggests_the_nearest(keyword, nearest):
    mesh = icosphere(1)
    error = raised(lambda: ps.render(mesh, **{keyword: 1}))
    assert str(error).startswith(f"{keyword}: no such setting (did you mean {nearest}")
    assert nearest in KEYWORDS


def test_a_bad_setting_is_refused_before_the_mesh_is_read(tmp_path):
    """Settings are checked before any work: a missing file is not even opened."""
    error = raised(lambda: ps.render(tmp_path / "absent.ply", shading="phongg"))
    assert str(error).startswith("shading: ")


SPHERE = icosphere(1)
V, F = np.asarray(SPHERE.vertices), np.asarray(SPHERE.faces)


@pytest.mark.parametrize(("arguments", "message"), [
    ({"source": (V[:, :2], F)}, "mesh vertices: expected a (N, 3) array of numbers, got "
                                f"shape ({len(V)}, 2) of float64"),
    ({"source": (V[:, :, None], F)}, f"got shape ({len(V)}, 3, 1) of float64"),
    ({"source": (V.astype(str), F)}, "mesh vertices: expected a (N, 3) array of numbers"),
    ({"source": (V.astype(complex), F)}, "of complex128"),
    ({"source": (V, F.astype(float))}, "mesh faces: expected an (F, 3) array of integer "
                                       f"vertex indices (or polygons of 3 or more), got "
                                       f"shape ({len(F)}, 3) of float64"),
    ({"source": (V, F[:, :2])}, f"got shape ({len(F)}, 2) of int64"),
    ({"source": (V, [[0, 1, 2], [0, 1]])}, "mesh faces: polygon 1 has 2 corners (at least 3)"),
    ({"source": (V, [[0, 1, 2], [0, 1.5, 2, 3]])},
     "mesh faces: polygon 1 is not a sequence of integer vertex indices (shape (4,) of "
     "float64)"),
    ({"source": (V, F), "colors": np.zeros((len(V) - 1, 3))},
     f"mesh colors: expected a ({len(V)}, 3) or ({len(V)}, 4) array of floats in [0, 1] or "
     f"of uint8, got shape ({len(V) - 1}, 3) of float64"),
    ({"source": (V, F), "colors": np.full((len(V), 3), 1.5)},
     "mesh colors: linear values must lie in [0, 1]"),
    ({"source": (V, F), "normals": np.zeros((len(V), 2))},
     f"mesh normals: expected a ({len(V)}, 3) array of numbers, got shape ({len(V)}, 2)"),
    ({"source": (V, F), "normals": np.full((len(V), 3), np.nan)},
     f"mesh normals: {len(V)} are not finite"),
    ({"source": "mesh.ply", "colors": np.zeros((len(V), 3))},
     "normals and colors apply to a mesh given as arrays or as a trimesh.Trimesh"),
    ({"source": 42}, "mesh: expected a mesh or scene file path"),
], ids=["vertices (V, 2)", "vertices 3-d", "vertices text", "vertices complex",
        "faces float", "faces (F, 2)", "a 2-corner polygon", "a polygon of floats",
        "colours (V-1, 3)", "colours above 1", "normals (V, 2)", "normals NaN",
        "colours of a file", "a number"])
def test_wrong_shapes_and_types_are_named_with_what_was_received(arguments, message):
    keywords = dict(arguments)
    source = keywords.pop("source")
    parts = source if isinstance(source, tuple) else ()
    given = [a for a in (*parts, *keywords.values()) if isinstance(a, np.ndarray)]
    before = copies(*given)
    error = raised(lambda: ps.render(source, resolution=SIZE, **keywords))
    assert message in str(error)
    assert_unchanged(given, before)


# --- the property: renders or InputError, the arrays untouched -----------------------------

DTYPES = st.sampled_from([np.float32, np.int32, np.uint8, np.int64, np.bool_, np.complex64,
                          np.float16])
INDEX_DTYPES = st.sampled_from([np.int32, np.uint16, np.uint8, np.float64, np.bool_, np.int8])
COORDINATE = st.one_of(st.floats(-3, 3), st.sampled_from([np.nan, np.inf, -np.inf, 2e9,
                                                          -1e300, 0.0]))


def flaw(draw, sound, flawed):
    """``sound``, or in a sixth of the examples something drawn from ``flawed``."""
    # not 0 nor 5: hypothesis draws the bounds of a range far more often than the rest
    return draw(flawed) if draw(st.integers(0, 5)) == 3 else sound


@st.composite
def arrays(draw) -> tuple[np.ndarray, np.ndarray | list[list[int]], np.ndarray | None]:
    """Vertices, faces (an array, or polygons as lists) and maybe colours, each with a flaw
    a sixth of the time (a shape, a dtype, NaNs and huge values, indices out of range)."""
    count = draw(st.integers(1, 8))
    shape = flaw(draw, (count, 3), st.sampled_from([(count, 2), (count,), (count, 3, 1),
                                                    (count, 4), (0, 3)]))
    dtype = flaw(draw, np.float64, DTYPES)
    if np.dtype(dtype).kind == "f":
        elements = flaw(draw, st.floats(-3, 3), st.just(COORDINATE))
        with np.errstate(over="ignore"):  # float16's overflow to inf is wanted here
            vertices = draw(hnp.arrays(np.float64, shape, elements=elements)).astype(dtype)
    else:
        vertices = draw(hnp.arrays(dtype, shape))
    corners = flaw(draw, 3, st.sampled_from([4, 5, 2]))
    low, high = flaw(draw, (0, count - 1), st.just((-3, count + 3)))
    faces = draw(hnp.arrays(np.int64, (flaw(draw, draw(st.integers(1, 6)), st.just(0)),
                                       corners), elements=st.integers(low, high)))
    faces = faces.astype(flaw(draw, np.int64, INDEX_DTYPES))
    if flaw(draw, False, st.just(True)):  # polygons of several sizes, as lists
        faces = [*faces.tolist(), draw(st.lists(st.integers(low, high), max_size=6))]
    colors = None
    if draw(st.booleans()):
        dtype = draw(st.sampled_from([np.uint8, np.float32, np.float64]))
        shape = (flaw(draw, count, st.just(count + 1)), draw(st.sampled_from([3, 4])))
        levels = None if dtype == np.uint8 else flaw(
            draw, st.floats(0, 1, width=32), st.just(st.floats(-0.25, 1.25, width=32)
                                                      | st.just(np.nan)))
        colors = draw(hnp.arrays(dtype, shape, elements=levels))
    return vertices, faces, colors


@settings(max_examples=examples(60), deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(arrays(), st.sampled_from(["flat", "phong", "gouraud"]))
def test_arrays_render_or_raise_input_error_and_stay_unchanged(mesh, shading):
    """Whatever the arrays, ``render`` gives an image or raises ``InputError``, never
    another exception, and the arrays hold the same bytes afterwards (read-only: a write
    would raise, even to a copy's view)."""
    vertices, faces, colors = mesh
    given_arrays = [a for a in (vertices, faces, colors) if isinstance(a, np.ndarray)]
    before, lists = copies(*given_arrays), repr(faces)
    for array in given_arrays:
        array.flags.writeable = False
    try:
        image = ps.render((vertices, faces), colors=colors, resolution=(8, 6),
                          shading=shading)
    except ps.InputError as error:
        assert isinstance(error, ValueError) and str(error)
    else:
        assert image.color.shape == (6, 8, 4) and np.isfinite(image.color).all()
    assert_unchanged(given_arrays, before)
    assert repr(faces) == lists


# --- import -------------------------------------------------------------------------------


def test_import_is_light_and_the_names_resolve_on_first_use():
    """``import polyshade_cli`` in a fresh interpreter imports neither NumPy nor trimesh;
    ``ps.render`` and the others are then the library's."""
    program = (
        "import sys\n"
        "import polyshade_cli as ps\n"
        "heavy = sorted(m for m in ('numpy', 'trimesh', 'OpenImageIO') if m in sys.modules)\n"
        "assert not heavy, heavy\n"
        "from polyshade_cli import library\n"
        "for name in ps.__all__:\n"
        "    assert getattr(ps, name) is getattr(library, name), name\n"
        "assert 'numpy' in sys.modules\n"
        "print(ps.render.__module__, ps.Image.__module__)\n")
    proc = subprocess.run([sys.executable, "-c", program], capture_output=True, text=True,
                          timeout=60, check=False)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["polyshade_cli.library.renderer",
                                   "polyshade_cli.library.image"]


def test_a_loop_over_shadings_rasterizes_each_view_once(monkeypatch):
    """``Renderer.render`` keeps the last view's rasterization: four shadings of one view
    rasterize it once, a new view again, and the images are those of fresh renderers."""
    import polyshade_cli.library.renderer as renderer_module

    calls = []
    real = renderer_module.rasterize_view
    monkeypatch.setattr(renderer_module, "rasterize_view",
                        lambda *args: calls.append(1) or real(*args))
    sphere = trimesh.creation.icosphere(subdivisions=2)
    r = ps.Renderer(sphere, resolution=(32, 24))
    views = r.turntable(2)
    for view in views:
        for shading in ("flat", "gouraud", "phong", "fast-phong"):
            image = r.render(view, shading=shading)
            fresh = ps.Renderer(sphere, resolution=(32, 24)).render(view, shading=shading)
            assert image.srgb8().tobytes() == fresh.srgb8().tobytes()
    assert len(calls) == 2 + 8  # one a view, and one for each fresh renderer


def test_an_image_writer_writes_what_save_writes_and_raises_a_failed_write(tmp_path):
    """``ImageWriter`` saves on its thread the bytes ``save`` writes; a write that fails
    (a folder in the output's place) raises its InputError by the end of the block."""
    image = ps.render(trimesh.creation.box(), resolution=(24, 16))
    with ps.ImageWriter() as save:
        save(image, tmp_path / "queued.png")
    assert image.save(tmp_path / "direct.png")
    assert (tmp_path / "queued.png").read_bytes() == (tmp_path / "direct.png").read_bytes()
    (tmp_path / "taken.png").mkdir()
    with pytest.raises(ps.InputError, match="taken.png"):
        with ps.ImageWriter() as save:
            save(image, tmp_path / "taken.png")

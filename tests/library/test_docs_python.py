"""The Python code of README.md's "From Python" section and docs/python.md runs, and
docs/python.md's keyword table is the library's: every keyword, its value and its default.
Also the API edges those pages rely on (``Renderer.scene_for`` and ``images``, ``Light``
objects checked, ``drop_invalid`` with arrays)."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO

import polyshade_cli as ps
from polyshade_cli.library.keywords import KEYWORDS
from polyshade_cli.scene import schema
from polyshade_cli.scene.schema import Setting
from polyshade_cli.shading import METHODS

PAGES = [REPO / "README.md", REPO / "docs" / "python.md"]
FENCE = re.compile(r"^```(\S*)\n(.*?)^```$", re.DOTALL | re.MULTILINE)


def python_blocks(path: Path) -> list[str]:
    """The page's code blocks fenced as ```python (``py`` and others are not run)."""
    return [code for language, code in FENCE.findall(path.read_text()) if language == "python"]


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_the_python_blocks_run_in_order(page, tmp_path, monkeypatch):
    blocks = python_blocks(page)
    assert blocks, f"{page.name} has no ```python block"
    shutil.copytree(REPO / "scenes", tmp_path / "scenes")
    monkeypatch.chdir(tmp_path)  # outputs land in tmp_path, meshes read from its copy
    namespace: dict = {"__name__": "__docs__"}
    for k, code in enumerate(blocks):
        exec(compile(code, f"{page.name} block {k + 1}", "exec"), namespace)
    assert any(tmp_path.glob("*.png")) or any(tmp_path.glob("**/*.png"))


def test_the_readme_python_section_is_short_and_links_the_docs():
    text = (REPO / "README.md").read_text()
    start = text.index("**From Python**")
    end = text.index("(docs/python.md)", start)
    section = text[start:text.index("\n", end)]
    assert len(section.splitlines()) <= 15
    assert text.index("\n## Quick start\n") < start  # after the quick start


# --- the keyword table --------------------------------------------------------------------


def kind_text(setting: Setting) -> str:
    """The table's value cell of a setting, from its schema kind."""
    kind = setting.kind
    match kind:
        case schema.Number(cli_inf=True):
            text = f"float >= {kind.lo:g}, or inf"
        case schema.Number():
            text = "float" + ("" if kind.text == "a finite number"
                              else " " + kind.text.removeprefix("a number "))
        case schema.Integer():
            text = "int " + kind.text.removeprefix("an integer ")
        case schema.Vector():
            names = "(r, g, b)" if kind.what == "R,G,B" else "(x, y, z)"
            lo, hi = kind.component.lo, kind.component.hi
            text = f"{names} floats in [{lo:g}, {hi:g}]" + (", not all 0" if kind.nonzero
                                                            else "")
        case schema.Resolution():
            text = f"(width, height) ints in [1, {kind.largest}]"
        case schema.Choice():
            text = "one of " + ", ".join(f"`{o}`" for o in kind.options)
        case schema.Method():
            text = "one of " + ", ".join(f"`{o}`" for o in METHODS)
        case schema.ChannelList():
            text = "channels of " + ", ".join(f"`{o}`" for o in kind.options) + ", or `all`"
        case schema.Flag():
            text = "bool"
        case schema.LightSpec():
            text = '`Light`, or `"directional:X,Y,Z[:R,G,B]"` / `"point:X,Y,Z[:R,G,B]"`'
        case schema.MaterialTerms():
            text = '`Material`, a dict of `ka` `kd` `ks` `ns`, or `"ka=..,kd=..,ks=..,ns=.."`'
        case _:
            raise AssertionError(f"{setting.name}: a kind the table does not describe")
    several = setting.multiple and not isinstance(kind, schema.Method)
    return text + ("; a list for several" if several else "")


def default_text(setting: Setting) -> str | None:
    """The table's default cell (None: no value, the cell explains in words)."""
    if setting.shown_default is not None:
        return f"`{setting.shown_default}`"
    value = schema.model_default(setting)
    return None if value is None else f"`{value!r}`"


def table_rows() -> dict[str, tuple[str, str]]:
    """docs/python.md's keyword table: keyword to (value, default) cells, in its order."""
    text = (REPO / "docs" / "python.md").read_text()
    table = text.split("| keyword | value | default |\n|---|---|---|\n", 1)[1].split("\n\n")[0]
    rows = {}
    for line in table.splitlines():
        key, value, default = (cell.strip() for cell in line.strip("|").split(" | "))
        rows[key.strip("`")] = (value, default)
    return rows


def test_the_keyword_table_lists_every_keyword_in_order():
    assert list(table_rows()) == list(KEYWORDS)


@pytest.mark.parametrize("key", list(KEYWORDS))
def test_the_keyword_table_gives_each_value_and_default(key):
    value, default = table_rows()[key]
    setting = KEYWORDS[key]
    assert value == kind_text(setting)
    expected = default_text(setting)
    if expected is None:
        assert default.startswith("none: "), default
    else:
        assert default == expected


# --- the API edges the pages rely on ------------------------------------------------------

CUBE = REPO / "scenes" / "meshes" / "cube.obj"
SPHERE = REPO / "scenes" / "meshes" / "sphere.ply"


def test_images_rasterize_once_and_match_render():
    r = ps.Renderer(SPHERE, resolution=(48, 32))
    scenes = [r.scene_for(shading=s) for s in ("flat", "phong")]
    images = list(r.images(scenes))
    assert images[0].timings_s["raster"] > 0.0 and images[1].timings_s["raster"] == 0.0
    for shading, image in zip(("flat", "phong"), images, strict=True):
        assert (image.srgb8() == r.render(shading=shading).srgb8()).all()
    assert not (images[0].srgb8() == images[1].srgb8()).all()


@pytest.mark.parametrize("change", [{"camera_azimuth_angle": 30.0}, {"resolution": (16, 16)},
                                    {"samples": 2}, {"backface_culling": True}])
def test_images_refuse_scenes_of_another_view(change):
    r = ps.Renderer(CUBE, resolution=(48, 32))
    with pytest.raises(ps.InputError, match="differ in what is rasterized"):
        list(r.images([r.scene_for(), r.scene_for(**change)]))


@pytest.mark.parametrize(("light", "message"), [
    (ps.Light("spot", (0.0, 1.0, 0.0)), "light: expected directional:X,Y,Z"),
    (ps.Light("point", (np.nan, 1.0, 0.0)), "light: expected 3 finite numbers"),
    (ps.Light("directional", (0.0, 0.0, 0.0)), "light: a light direction must not be zero"),
    (ps.Light("point", (0.0, 3.0, 0.0), (-1.0, 1.0, 1.0)), "light: values must lie in"),
    (ps.Light("point", (0.0, 3.0, 0.0), attenuation=(0.0, 0.0, 0.0)),
     "light: attenuation: expected a vector that is not all zeros"),
])
def test_a_bad_light_object_is_an_input_error(light, message):
    with pytest.raises(ps.InputError, match=re.escape(message)):
        ps.Renderer(CUBE, light=light)


def test_a_light_object_keeps_its_attenuation():
    light = ps.Light("point", (0.0, 0.0, 3.0), (1.0, 0.8, 0.6), (1.0, 0.5, 0.0))
    near = ps.render(SPHERE, light=light, resolution=(32, 32))
    plain = ps.render(SPHERE, light=ps.Light("point", (0.0, 0.0, 3.0), (1.0, 0.8, 0.6)),
                      resolution=(32, 32))
    assert near.color[..., :3].sum() < plain.color[..., :3].sum()


def test_drop_invalid_drops_the_faces_of_arrays_it_names():
    vertices = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [np.nan, 0, 0]])
    faces = np.array([[0, 1, 2], [0, 1, 3], [0, 1, 7]])
    with pytest.raises(ps.InputError, match="drop_invalid drops such faces"):
        ps.render((vertices, faces))
    kept = ps.render((vertices, faces), drop_invalid=True, resolution=(32, 32))
    assert kept.triangles["input"] == 1

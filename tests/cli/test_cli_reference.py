"""docs/cli.md is what docs/make_cli_reference.py (``make docs``) makes of the settings schema
and the commands today, and names every option of every command in that command's section."""

from __future__ import annotations

import importlib.util
import re
from types import ModuleType

import click
import pytest
from conftest import REPO

from polyshade_cli.cli.entry import cli
from polyshade_cli.scene import schema

REFERENCE = REPO / "docs" / "cli.md"


def generator() -> ModuleType:
    """docs/make_cli_reference.py, imported from its file."""
    spec = importlib.util.spec_from_file_location("make_cli_reference",
                                                  REPO / "docs" / "make_cli_reference.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def sections(text: str) -> dict[str, str]:
    """docs/cli.md's sections by command name (``## `polyshade NAME ...```)."""
    parts = re.split(r"^## `polyshade (\S+)[^\n]*\n", text, flags=re.MULTILINE)
    return {name: body.split("\n## ", 1)[0] for name, body in zip(parts[1::2], parts[2::2],
                                                                    strict=True)}


def test_the_reference_is_what_make_docs_generates():
    assert REFERENCE.read_text() == generator().reference(), \
        "docs/cli.md is stale: run make docs"


@pytest.mark.parametrize("name", list(cli.commands))
def test_every_option_of_every_command_is_in_its_section(name):
    section = sections(REFERENCE.read_text())[name]
    flags = [flag for p in cli.commands[name].params if isinstance(p, click.Option)
             for flag in (*p.opts, *p.secondary_opts)]
    assert flags
    assert [f for f in flags if f"`{f}`" not in section] == []


def test_render_shows_the_schema_defaults_and_scene_keys():
    rows = {line.split(" | ")[0]: line for line in REFERENCE.read_text().splitlines()
            if line.startswith("| `--")}
    assert "| 1024,768 | `[render] resolution` |" in rows["| `--resolution` `W,H`"]
    assert "| 1/255 | `[render] fps_tolerance` |" in rows["| `--fps-tolerance` `X`"]
    assert "| an integer in [1, 16] | 1 |" in rows["| `--samples` `N`"]


def test_the_combinations_are_the_schemas():
    text = REFERENCE.read_text().split("## Combinations", 1)[1].split("\n## ", 1)[0]
    for setting in schema.SETTINGS:
        for other in setting.conflicts:
            pair = sorted((schema.spell(setting.name), schema.spell(other)))
            assert f"| `{pair[0]}` with `{pair[1]}` | error (exit 2) |" in text
    for name in schema.OUTPUT_ONLY:
        assert f"| `{schema.spell(name)}` with an output other than" in text
    assert "| `--tolerance` while no object is shaded with `fast-phong` or `auto` | error" in text


def test_a_render_option_without_a_topic_stops_the_generator(monkeypatch):
    module = generator()
    monkeypatch.setitem(module.TOPICS, "Reports", ("as_json", "quiet"))
    with pytest.raises(SystemExit, match=r"without a topic: \['debug'\]"):
        module.reference()

"""docs/tutorial.md's Makefile, run by make: it renders a folder in parallel, does nothing the
second time, passes its check against its own references and fails on a changed mesh."""

from __future__ import annotations

import shutil
import subprocess
import sys

import pytest
import trimesh
from conftest import REPO

from polyshade_cli import shapes

TUTORIAL = REPO / "docs" / "tutorial.md"


def tutorial_makefile() -> str:
    """The tutorial's ``make`` block."""
    return TUTORIAL.read_text().split("```make\n", 1)[1].split("```", 1)[0]


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("make") is None, reason="needs make")
def test_the_tutorial_makefile_renders_checks_and_catches_a_change(tmp_path):
    (tmp_path / "Makefile").write_text(tutorial_makefile())
    meshes = tmp_path / "meshes"
    meshes.mkdir()
    v, f, _ = shapes.icosphere(2)
    trimesh.Trimesh(v, f, process=False).export(meshes / "ball.ply")
    cube_v, cube_f = shapes.cube(1.0)
    (meshes / "box.obj").write_text("".join(f"v {x} {y} {z}\n" for x, y, z in cube_v)
                                    + "".join("f " + " ".join(str(i + 1) for i in q) + "\n"
                                              for q in cube_f))
    polyshade = f"POLYSHADE={sys.executable} -m polyshade_cli"

    def make(*targets: str) -> subprocess.CompletedProcess:
        return subprocess.run(["make", "-s", "-j2", polyshade, *targets], cwd=tmp_path,
                              capture_output=True, text=True, timeout=300)

    first = make()
    assert first.returncode == 0, first.stderr
    images = sorted(p.name for p in (tmp_path / "out").glob("*.png"))
    assert images == ["ball.png", "box.png"]
    stamp = (tmp_path / "out" / "box.png").stat().st_mtime_ns
    assert make().returncode == 0
    assert (tmp_path / "out" / "box.png").stat().st_mtime_ns == stamp  # nothing to do
    assert make("references").returncode == 0
    assert make("check").returncode == 0
    (meshes / "box.obj").write_text((meshes / "box.obj").read_text().replace(
        "v 0.5", "v 0.7", 1))
    failed = make("-k", "check")
    assert failed.returncode != 0
    assert (tmp_path / "out" / "box-diff.png").is_file()
    assert not (tmp_path / "out" / "box.checked").exists()
    assert (tmp_path / "out" / "ball.checked").exists()

"""docs/tutorial.md's Makefile, run by make: it renders a folder in parallel, does nothing the
second time, passes its check against its own references and fails on a changed mesh. And
README.md: a front page of at most 150 lines whose Install and Quick start commands run as
written in a fresh copy of the repository."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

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


def tutorial_commands(heading: str) -> list[str]:
    """The commands of the ``sh`` blocks of the tutorial's section ``heading``, comments
    dropped."""
    section = TUTORIAL.read_text().split(f"\n## {heading}\n", 1)[1].split("\n## ", 1)[0]
    script = "".join(block.split("```", 1)[0] for block in section.split("```sh\n")[1:])
    return [line.split("  #", 1)[0].rstrip() for line in script.splitlines()
            if line.strip() and not line.startswith("#")]


@pytest.mark.slow
@pytest.mark.skipif(not (Path(sys.executable).parent / "polyshade").is_file(),
                    reason="needs the polyshade command beside the interpreter")
def test_the_tutorial_one_mesh_commands_run_on_the_shipped_meshes(tmp_path):
    commands = tutorial_commands("2. One mesh")
    assert len(commands) == 5 and all(c.startswith("polyshade ") for c in commands)
    for command in commands:  # only meshes the repository ships
        assert all((REPO / word).is_file() for word in command.split()
                   if word.startswith("scenes/")), command
    shutil.copytree(REPO / "scenes" / "meshes", tmp_path / "scenes" / "meshes")
    path = f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"
    proc = subprocess.run(["bash", "-euo", "pipefail", "-c", "\n".join(commands)],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300,
                          env={**os.environ, "PATH": path})
    assert proc.returncode == 0, proc.stderr
    assert "closed" in proc.stdout
    written = {p.name for p in tmp_path.glob("*.*")}
    assert {"torus.png", "cube.png", "torus.exr", "torus-phong.png", "torus-flat.png",
            "torus-gouraud.png"} <= written


# --- the README's Install and Quick start -------------------------------------------------

README = REPO / "README.md"
RUN_BY_THE_SUITE = ("make test", "make test-fast")  # the suite itself: not run inside it


def readme_commands(heading: str) -> list[str]:
    """The commands of the ``sh`` blocks of the README's section ``heading``, a command
    continued by ``\\`` on one line, comments dropped."""
    text = README.read_text()
    section = text.split(f"\n## {heading}\n", 1)[1].split("\n## ", 1)[0]
    script = "".join(block.split("```", 1)[0] for block in section.split("```sh\n")[1:])
    lines = [line.split("  #", 1)[0].rstrip() for line in
             script.replace("\\\n", " ").splitlines() if not line.startswith("#")]
    return [line for line in lines if line]


def fresh_copy(folder: Path) -> None:
    """The repository's tracked files copied into ``folder``, with a ``.venv`` that is the
    test environment's: its ``bin`` linked, and its install and compile stamps newer than
    every source, so that ``make render`` renders and creates no environment."""
    tracked = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True,
                             check=True).stdout.decode().split("\0")
    for name in filter(None, tracked):
        if (REPO / name).is_file():
            (folder / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(REPO / name, folder / name)
    venv = folder / ".venv"
    venv.mkdir()
    (venv / "bin").symlink_to(Path(sys.executable).parent, target_is_directory=True)
    later = time.time() + 60
    for stamp in (".installed", ".compiled"):
        (venv / stamp).touch()
        os.utime(venv / stamp, (later, later))


def test_the_readme_is_a_front_page_of_at_most_150_lines():
    text = README.read_text()
    assert len(text.splitlines()) <= 150
    assert text.index("\n## Install\n") < text.index("\n## Quick start\n") < text.index(
        "**From Python**")
    for page in ("cli", "python", "batch", "scene-format", "methods", "accuracy",
                 "performance", "reliability", "tutorial", "data-channels", "usage"):
        assert f"](docs/{page}.md)" in text, page


def test_the_readme_quick_start_uses_only_files_the_repository_ships():
    for command in readme_commands("Quick start"):
        for word in command.split():
            if word.startswith("scenes/"):
                assert (REPO / word).is_file(), command


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("make") is None or shutil.which("git") is None
                    or not (Path(sys.executable).parent / "polyshade").is_file(),
                    reason="needs make, git and the polyshade command beside the interpreter")
def test_every_readme_install_and_quick_start_command_runs_in_a_fresh_copy(tmp_path):
    """Install's commands (but ``make test``, the suite itself) and then the Quick start's,
    as written, one bash script stopping at the first failure; ``make render`` runs its
    renders with the test environment as ``.venv`` (creating one would install from the
    network, minutes, and test pip rather than the README)."""
    fresh_copy(tmp_path)
    commands = [c for c in readme_commands("Install") if c not in RUN_BY_THE_SUITE]
    assert commands[0] == "make render" and any(c.startswith("export PATH") for c in commands)
    commands += readme_commands("Quick start")
    assert len(commands) >= 8
    proc = subprocess.run(["bash", "-euo", "pipefail", "-c", "\n".join(commands)],
                          cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    scenes = {p.stem for p in (REPO / "scenes").glob("*.toml")} - {"batch"}
    assert {p.stem for p in (tmp_path / "out").glob("*.png")} == scenes  # make render's
    written = {p.name for p in tmp_path.glob("*.*")
               if p.suffix in (".png", ".exr")}
    assert {"torus.png", "sphere.exr", "still-life.png", "cube-auto.png",
            "torus-7.png"} <= written
    assert any((tmp_path / "scenes" / "out" / "batch").glob("*.png"))  # the batch's

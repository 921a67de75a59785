"""Make dependency files (``--depfile``), as ``cc -MD -MP`` writes them.

One rule makes every output of the run a target of every file the run read (the inputs,
the meshes of scene files, OBJ material libraries and the texture files they reference),
and an empty rule for each of the files found through the inputs, so that Make does not stop
when one is deleted or renamed (as ``-MP`` adds for every header but the main file). Paths
are written as given on the command line; files found through a scene file given as a
relative path are written relative to the working folder.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from pathlib import Path

from polyshade_cli.errors import InputError
from polyshade_cli.io.image import check_writable_file, make_folder
from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.io.temporaries import remove_dead_temporaries, temporary_path
from polyshade_cli.scene.model import Scene


def make_escaped(path: str, target: bool) -> str:
    """A path as GNU Make reads it in a rule: ``$`` doubled; spaces, tabs, ``#`` and ``:``
    behind a backslash; in a ``target``, ``%`` too (which would make it a pattern rule;
    a prerequisite's ``%`` is literal, and Make would not unescape it there)."""
    out = path.replace("$", "$$")
    for special in (" ", "\t", "#", ":", *(("%",) if target else ())):
        out = out.replace(special, "\\" + special)
    return out


def check_depfile_paths(depfile: Path, paths: Iterable[str]) -> None:
    """Refuse paths that a depfile cannot hold: line breaks, and a backslash before a
    character that Make would then read as escaped."""
    for p in paths:
        if "\n" in p or "\r" in p or "\\" in p:
            raise InputError(f"{depfile}: cannot write {p!r} in a Make dependency file")


def shown_path(path: Path, source: str) -> str:
    """How the depfile names ``path``, found through the input ``source``: relative to the
    working folder where ``source`` is relative and ``path`` was made absolute (the scene
    reader resolves mesh paths), as it is otherwise."""
    if path.is_absolute() and not Path(source).is_absolute():
        return os.path.relpath(path)
    return str(path)


def files_found(source: str, scene: Scene, meshes: dict[Path, MeshData]) -> list[str]:
    """The files the input ``source`` made the run read besides itself, as the depfile names
    them: its scene's meshes and the files their reading depended on."""
    found = []
    for obj in scene.objects:
        mesh = meshes[obj.mesh]
        if scene.source is not None:
            found.append(shown_path(obj.mesh, source))
        found.extend(shown_path(p, source) for p in mesh.sources)
    return list(dict.fromkeys(found))


def depfile_text(targets: Sequence[str], inputs: Sequence[str], found: Sequence[str]) -> str:
    """The text of a dependency file: ``targets: inputs found`` (continued over lines), then
    ``file:`` for each of the ``found`` files."""
    head = " ".join(make_escaped(t, target=True) for t in targets) + ":"
    files = list(dict.fromkeys([*inputs, *found]))
    rule = " \\\n  ".join([head, *(make_escaped(p, target=False) for p in files)])
    phony = [p for p in dict.fromkeys(found) if p not in inputs]
    return rule + "\n" + "".join(f"\n{make_escaped(p, target=True)}:\n" for p in phony)


def write_depfile(path: Path, targets: Sequence[str], inputs: Sequence[str],
                  found: Sequence[str]) -> None:
    """Write the dependency file (``depfile_text``) atomically: a temporary file renamed
    over ``path`` (the temporaries of writers now gone removed first)."""
    check_writable_file(path, "dependency file")
    make_folder(path, "dependency file")
    remove_dead_temporaries([path])
    tmp = temporary_path(path)
    try:
        tmp.write_text(depfile_text(targets, inputs, found), encoding="utf-8")
        os.replace(tmp, path)
    except OSError as error:
        raise InputError(f"{path}: cannot write dependency file: {error.strerror}") from None
    finally:
        tmp.unlink(missing_ok=True)

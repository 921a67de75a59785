"""Make dependency files (``--depfile``), as ``cc -MD -MP`` writes them.

One rule makes every output of the run a target of every file the run read (the inputs,
the meshes of scene files, OBJ material libraries and the texture files they reference),
and an empty rule for each of the files found through the inputs, so that Make does not stop
when one is deleted or renamed (as ``-MP`` adds for every header but the main file). Paths
are written as given on the command line; files found through the inputs as the last
paragraph says.

What GNU Make 4.3 reads back as the same file (measured for every ASCII punctuation
character, space, tab, control characters and non-ASCII ones, at the start, middle and end
of a name, as a target, a prerequisite and in an ``-MP`` rule: tests/cli/test_depfile.py):

- written as they are: letters, digits, non-ASCII characters (UTF-8; bytes that are not
  UTF-8 as the file system gave them), ``! " ' ( ) + , - . / < > @ ] ^ _ ` { } ~ &`` (but
  see the refusals), ``%`` in a prerequisite and ``|`` in a target;
- escaped: ``$`` doubled; a space, ``#`` and ``:`` behind a backslash, and ``%`` in a
  target (else a pattern rule), ``|`` in a prerequisite (else an order-only one).

Refused, as no escaping reads back the same file and nothing but that file
(``make_problem``): ``;`` (a recipe); ``=`` (a variable assignment, as ``:=``, ``+=``,
``?=``, ``!=``); ``\\``; the wildcards ``* ? [`` (escaped, they match the file itself, but
make's implicit rules still match other files with them: ``a*`` beside ``ab.c`` runs
``cc ab.c -o a*``, and once the file is deleted make keeps the backslash); control
characters (tab, line breaks, which separate names); a space at the end (make drops it and
joins the name to the next); ``~`` at the start (a home folder); a name ending in ``)``
with a ``(`` after its first character and something between them (an archive member:
``lib.a(m.o)``; ``(b)`` and ``a()`` are files); and in a target (an output, a file found
through the inputs) ``&`` at the end (``&:`` groups targets) and a name in the working
folder starting with ``.`` (a special target such as ``.PHONY`` or ``.SECONDEXPANSION``, or
a suffix rule).

Names that make reads as one archive group, refused together (``group_problem``): a name
with a ``(`` after its first character, not ending in ``)``, and a later name of the same
list (the targets of the rule, or its prerequisites, over continued lines) ending in ``)``:
make reads ``a(b c)`` as ``a(b) a(c)``, the names between them prefixed too, and no
escaping prevents it (``\\(`` keeps its backslash). Alone, such names are read back as
they are (``part (1).obj``), and so they are in the empty rules, one name each.

Files found through the inputs are named by their real folder (symlinks and ``..``
resolved as the kernel resolves them, not as text: ``link/../m.obj`` is not ``m.obj``
when ``link`` is a symlink) and their own name; relative to the working folder where the
input is relative, unless make would read that name specially (a hidden file in the
working folder, ``~`` at the start) and not the absolute one.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from polyshade_cli.errors import InputError
from polyshade_cli.io.image import check_writable_file, make_folder
from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.io.temporaries import remove_dead_temporaries, temporary_path
from polyshade_cli.scene.model import Scene

# behind a backslash wherever they are; ``%`` in a target, ``|`` in a prerequisite too
ESCAPED = " #:"
REFUSED = {";": "would start a recipe", "=": "would make a variable assignment",
           "\\": "would escape the character after it",
           **dict.fromkeys("*?[", "is a wildcard: make would match other files with it")}


def make_name(path: str) -> str:
    """The name Make gives ``path``: without its leading ``./`` (as Make removes them)."""
    while path.startswith("./"):
        path = path[2:].lstrip("/")
    return path


def make_problem(path: str, target: bool) -> str | None:
    """Why GNU Make cannot read ``path`` back as the same file in a rule (as a ``target``
    or as a prerequisite), naming the character; None if it can (``make_escaped``)."""
    name = make_name(path)
    for char in path:
        if char in REFUSED:
            return f"{char!r} {REFUSED[char]}"
        if char < " ":
            return f"{char!r}: a control character would separate names"
    if path.endswith(" "):
        return "' ' at the end would be dropped"
    if name.startswith("~"):
        return "'~' at the start would name a home folder"
    if archive_member(name):
        return "'(' with ')' at the end would name an archive member"
    if target and path.endswith("&"):
        return "'&' at the end would group the targets"
    if target and name.startswith(".") and "/" not in name:
        return "'.' at the start would make a special target or a suffix rule"
    return None


def archive_member(name: str) -> bool:
    """Whether make reads the make name ``name`` as ``ARCHIVE(MEMBER)``: a ``(`` after its
    first character and a ``)`` at its end, with something between them."""
    opening = name.find("(")
    return 0 < opening < len(name) - 2 and name.endswith(")")


def opens_group(name: str) -> bool:
    """Whether the make name ``name`` starts an archive group if a later name of its list
    ends in ``)``: a ``(`` after its first character, and no ``)`` at its end."""
    return name.find("(") > 0 and not name.endswith(")")


def group_problem(paths: Sequence[str]) -> tuple[str, str] | None:
    """A path of ``paths`` (one list of a rule: its targets, or its prerequisites) that
    make would read with a later one as an archive group (``a(b c)`` as ``a(b) a(c)``),
    and the problem, naming the character and the later path; None if there is none."""
    opening = None
    for path in paths:
        name = make_name(path)
        if opening is not None and name.endswith(")"):
            return opening, (f"'(' with {path!r} after it, ending in ')', would name "
                             "archive members")
        if opening is None and opens_group(name):
            opening = path
    return None


def make_escaped(path: str, target: bool) -> str:
    """A path as GNU Make reads it back in a rule (as a ``target`` or a prerequisite):
    ``$`` doubled; ``ESCAPED`` behind a backslash, ``%`` too in a target (else a pattern
    rule) and ``|`` in a prerequisite (else order-only). Raises ``InputError`` for a path
    that Make cannot read back (``make_problem``)."""
    problem = make_problem(path, target)
    if problem is not None:
        raise InputError(f"make cannot read {path!r} back from a rule: {problem}")
    out = path.replace("$", "$$")
    for special in (*ESCAPED, "%" if target else "|"):
        out = out.replace(special, "\\" + special)
    return out


def check_depfile_paths(depfile: Path, targets: Sequence[str], inputs: Sequence[str],
                        found: Sequence[str]) -> None:
    """Refuse, before anything is written, the paths of a depfile that Make would not read
    back as the same files (``make_problem``): naming the depfile, the path and the
    character."""
    try:
        depfile_text(targets, inputs, found)
    except InputError as error:
        raise InputError(f"--depfile {depfile}: {error}") from None


def shown_path(path: Path, source: str) -> str:
    """How the depfile names ``path``, a file found through the input ``source``: its
    folder with symlinks and ``..`` resolved (``os.path.realpath``, as the kernel found the
    file; ``os.path.relpath`` alone would take ``link/..`` away as text) and its own name;
    relative to the working folder (which ``os.getcwd`` gives resolved) where ``source`` is
    relative, unless make would read that name specially and not the absolute one (a
    hidden file in the working folder, a ``~`` at the start: ``make_problem``)."""
    real = os.path.join(os.path.realpath(path.parent), path.name)
    if Path(source).is_absolute():
        return real
    relative = os.path.relpath(real)
    if make_problem(relative, target=True) and not make_problem(real, target=True):
        return real
    return relative


def file_identity(path: str | Path) -> tuple[int, int] | str:
    """What tells the file ``path`` from others, however it is spelt: its device and
    inode if it exists (a symlink or a hard link to it gives the same), else its path with
    symlinks and ``..`` resolved (``os.path.realpath``)."""
    try:
        status = os.stat(path)
    except (OSError, ValueError):
        return os.path.realpath(path)
    return status.st_dev, status.st_ino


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
    ``file:`` for each of the ``found`` files. Raises ``InputError`` for a path that Make
    would not read back (``make_escaped``, ``group_problem``)."""
    head = " ".join(make_escaped(t, target=True) for t in targets) + ":"
    files = list(dict.fromkeys([*inputs, *found]))
    rule = " \\\n  ".join([head, *(make_escaped(p, target=False) for p in files)])
    phony = [p for p in dict.fromkeys(found) if p not in inputs]
    empty_rules = "".join(f"\n{make_escaped(p, target=True)}:\n" for p in phony)
    for names in (targets, files):
        grouped = group_problem(names)
        if grouped is not None:
            raise InputError(f"make cannot read {grouped[0]!r} back from a rule: "
                             f"{grouped[1]}")
    return rule + "\n" + empty_rules


def write_depfile(path: Path, targets: Sequence[str], inputs: Sequence[str],
                  found: Sequence[str]) -> None:
    """Write the dependency file (``depfile_text``) atomically: a temporary file renamed
    over ``path`` (the temporaries of writers now gone removed first)."""
    check_writable_file(path, "dependency file")
    make_folder(path, "dependency file")
    remove_dead_temporaries([path])
    tmp = temporary_path(path)
    try:
        tmp.write_text(depfile_text(targets, inputs, found), encoding="utf-8",
                       errors="surrogateescape")  # the file system's bytes
        os.replace(tmp, path)
    except OSError as error:
        raise InputError(f"{path}: cannot write dependency file: {error.strerror}") from None
    finally:
        tmp.unlink(missing_ok=True)

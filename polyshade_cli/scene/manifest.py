"""Batch manifests (``polyshade batch MANIFEST``): a TOML file of render jobs.

``[defaults]`` and each ``[[job]]`` take the scene file's ``[render]`` keys at their top
level, the ``[camera]`` keys in a ``camera`` table, ``light`` (an array of tables) and
``ambient`` (a table) as in a scene file, and the batch keys ``shading`` (a method or a
list), ``turntable`` and ``view`` (a name or a list); a job adds ``input`` (a mesh or scene
file, a list, or glob patterns) and ``output`` (a template, as ``render -o`` takes). The
values are read by the scene file's readers (``fields``, ``sections``), so names, types,
ranges and messages are the scene file's; a job's settings are then what the command line
would give (``given``).

A manifest is data that may come from someone else: its inputs and outputs resolve inside
its folder (or a root given on the command line), and an absolute path, a ``..`` or a
symlink leading out of it is refused unless outside paths are allowed.
"""

from __future__ import annotations

import glob
import os
import re
from collections.abc import Collection
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from polyshade_cli.errors import InputError
from polyshade_cli.scene import schema
from polyshade_cli.scene.fields import (
    Invalid,
    Reader,
    child_label,
    read_choice,
    read_fields,
    read_string,
    read_table,
    reader_of,
    reject_unknown,
    section_fields,
)
from polyshade_cli.scene.model import VIEW_NAME
from polyshade_cli.scene.sections import read_ambient, read_light
from polyshade_cli.scene.tomlfile import parse_toml

BATCH_KEYS = ("shading", "turntable", "view", "camera", "light", "ambient")
"""The keys of ``[defaults]`` and ``[[job]]`` besides the ``[render]`` keys."""

JOB_KEYS = ("input", "output")
"""The keys only a job has."""

CONTROL_CHARACTER = re.compile(r"[\x00-\x1f\x7f-\x9f]")
"""What no path, pattern or name of a manifest holds: C0 and C1 control characters and DEL
(a NUL cannot reach a system call; the others make file names that no message shows
plainly)."""


@dataclass(frozen=True)
class Job:
    """One ``[[job]]`` of a manifest.

    Attributes
    ----------
    label : ``job[K]``, K from 1, as messages name it.
    inputs : the input files, resolved (absolute), globs expanded in sorted order.
    output : the output template, relative to the manifest's folder made absolute.
    given : its settings by schema name, as the command line gives them (``shading``
        apart).
    shadings : its methods (empty: each scene's own).
    own : the settings of ``given`` that its own table sets (the others come from
        ``[defaults]``, which apply where they apply: a method option there is checked
        against every job's methods together).
    """

    label: str
    inputs: tuple[str, ...]
    output: str
    given: dict[str, Any]
    shadings: tuple[str, ...]
    own: frozenset[str] = frozenset()


def read_manifest(path: Path, methods: Collection[str], root: Path | None = None,
                  allow_outside: bool = False) -> list[Job]:
    """The jobs of the manifest at ``path``.

    Raises
    ------
    InputError
        One line naming the manifest, the job and the key: an unknown key, a bad value, an
        input missing, matching nothing or leading outside ``root`` (the manifest's folder
        by default) unless ``allow_outside``, no job at all.
    """
    data = parse_toml(path, "manifest")
    folder = Path(path).absolute().parent  # not abspath: link/.. is not the folder above
    try:
        reject_unknown(data, "", ("defaults", "job"))
        defaults = read_settings(data.get("defaults", {}), "[defaults]", methods, ())
        jobs = data.get("job")
        if isinstance(jobs, dict):  # [job] where [[job]] was meant
            raise Invalid("[job]: a job is an array table, written [[job]] (one for each "
                          "job), not [job]")
        if not isinstance(jobs, list) or not jobs:
            raise Invalid("no [[job]]: a manifest needs at least one [[job]] with an input "
                          "and an output")
        base = Path(os.path.realpath(root if root is not None else folder))
        return [read_job(table, f"job[{k}]", defaults, methods, folder, base, allow_outside)
                for k, table in enumerate(jobs, 1)]
    except Invalid as problem:
        raise InputError(f"{path}: {problem}") from None


def read_settings(value: object, where: str, methods: Collection[str],
                  extra: tuple[str, ...]) -> dict[str, Any]:
    """A ``[defaults]`` or ``[[job]]`` table's settings by schema name (``shading`` as a
    tuple of methods), leaving the keys ``extra`` unread."""
    table = read_table(value, where)
    render_keys = schema.in_file("render")
    reject_unknown(table, where, (*render_keys, *BATCH_KEYS, *extra))
    own = {k: v for k, v in table.items() if k in render_keys and k != "shading"}
    settings = {render_keys[key].name: v for key, v in
                read_fields(own, where, section_fields("render", methods)).items()}
    if "shading" in table:
        settings["shading"] = read_names(table["shading"], child_label(where, "shading"),
                                         tuple(methods))
    if "turntable" in table:
        kind = schema.BY_NAME["turntable"].kind
        settings["turntable"] = reader_of(kind, methods)(table["turntable"],
                                                         child_label(where, "turntable"))
    if "view" in table:
        settings["view"] = read_names(table["view"], child_label(where, "view"), read_view)
    if "camera" in table:
        camera_keys = schema.in_file("camera")
        got = read_fields(table["camera"], child_label(where, "camera"),
                          section_fields("camera", methods))
        settings["camera"] = {camera_keys[key].name: v for key, v in got.items()}
    if "light" in table:
        lights = table["light"]
        label = child_label(where, "light")
        if not isinstance(lights, list):
            raise Invalid(f"{label}: expected an array of tables")
        settings["lights"] = tuple(read_light(item, f"{label}[{i}]")
                                   for i, item in enumerate(lights, 1))
    if "ambient" in table:
        color = read_ambient(table["ambient"], child_label(where, "ambient"), methods)
        if color is not None:
            settings["ambient"] = color
    return settings


def read_names(value: object, label: str, options: tuple[str, ...] | Reader
               ) -> tuple[str, ...]:
    """One name or an array of them (each one of ``options``, or as ``options`` reads it),
    in order."""
    items = value if isinstance(value, list) else [value]
    if not items:
        raise Invalid(f"{label}: expected a name or a non-empty array of names")
    read = (options if callable(options)
            else lambda item, where: read_choice(item, where, options))
    return tuple(dict.fromkeys(read(item, f"{label}[{i}]" if isinstance(value, list)
                                    else label) for i, item in enumerate(items, 1)))


def read_path(value: object, label: str) -> str:
    """A path or a glob pattern of the manifest: a non-empty string without control
    characters (``CONTROL_CHARACTER``), the first one shown escaped."""
    text = read_string(value, label)
    found = CONTROL_CHARACTER.search(text)
    if found:
        raise Invalid(f"{label}: {text!r}: a control character (U+{ord(found.group()):04X}) "
                      "in a path")
    return text


def control_character(path: str, folder: str | Path) -> str | None:
    """The problem of a path a job expands to (a glob pattern's match, a scene file's
    mesh) that holds a control character (``CONTROL_CHARACTER``) below ``folder`` (the
    manifest's or the scene file's, whose own name was checked), the path shown escaped;
    None if it holds none. (Its outputs' ``{model}`` is then free of them too.)"""
    prefix = os.path.join(folder, "")
    found = CONTROL_CHARACTER.search(path, len(prefix) if path.startswith(prefix) else 0)
    if found is None:
        return None
    return f"{path!r}: a control character (U+{ord(found.group()):04X}) in a path"


def read_view(value: object, label: str) -> str:
    """A view's name, as ``--view`` takes it (``model.VIEW_NAME``)."""
    if not isinstance(value, str) or not re.fullmatch(VIEW_NAME, value):
        shown = repr(value) if isinstance(value, str) else f"a {type(value).__name__}"
        raise Invalid(f"{label}: expected a view name (letters, digits, '_', '.', '-'; at "
                      f"most 64, not starting with '.' or '-'), got {shown}")
    return value


def read_job(value: object, where: str, defaults: dict[str, Any],
             methods: Collection[str], folder: Path, root: Path, allow_outside: bool) -> Job:
    """One ``[[job]]``: its settings over ``defaults`` (a ``camera`` table key by key),
    its inputs resolved and checked against ``root``, its output template."""
    own = read_settings(value, where, methods, JOB_KEYS)
    table = read_table(value, where)
    for key in JOB_KEYS:
        if key not in table:
            raise Invalid(f"{child_label(where, key)}: missing, a job needs an input and an "
                          "output")
    settings = {**defaults, **own}
    camera = {**defaults.get("camera", {}), **own.get("camera", {})}
    settings.pop("camera", None)
    settings.update(camera)
    shadings = settings.pop("shading", ())
    patterns = read_names(table["input"], child_label(where, "input"), read_path)
    inputs = tuple(path for k, pattern in enumerate(patterns, 1)
                   for path in resolve_inputs(pattern, child_label(where, "input")
                                              + (f"[{k}]" if len(patterns) > 1 else ""),
                                              folder, root, allow_outside))
    output = read_path(table["output"], child_label(where, "output"))
    check_inside(output, child_label(where, "output"), folder, root, allow_outside)
    return Job(label=where, inputs=inputs, output=str(folder / output), given=settings,
               shadings=shadings, own=frozenset(own.keys() - {"camera"}
                                                | own.get("camera", {}).keys()))


def resolve_inputs(pattern: str, label: str, folder: Path, root: Path,
                   allow_outside: bool) -> list[str]:
    """The files an ``input`` names, relative to ``folder``: itself, or a glob pattern's
    matches in sorted order, folders left out (``meshes/**`` is the files below
    ``meshes``); each must exist and lie inside ``root``. A pattern that matches folders
    only is refused."""
    check_inside(pattern, label, folder, root, allow_outside)
    if glob.has_magic(pattern):
        # joined as text: a Path would drop the trailing / of a folders-only pattern
        matches = sorted(glob.glob(os.path.join(folder, pattern), recursive=True))
        found = [path for path in matches if not os.path.isdir(path)]
        if not found:
            only = (f", only {len(matches):,} folder{'s' * (len(matches) > 1)}" if matches
                    else "")
            raise Invalid(f"{label}: {pattern!r} matches no file{only}")
    else:
        found = [str(folder / pattern)]
        if not os.path.isfile(found[0]):
            raise Invalid(f"{label}: {pattern!r}: no such file")
    for path in found:
        problem = control_character(path, folder)
        if problem is not None:
            raise Invalid(f"{label}: {pattern!r} matches {problem}")
        if not allow_outside and not Path(os.path.realpath(path)).is_relative_to(root):
            raise Invalid(f"{label}: {path!r} leads outside {str(root)!r} (a symlink?; "
                          "--allow-outside allows it)")
    return found


def check_inside(text: str, label: str, folder: Path, root: Path, allow_outside: bool) -> None:
    """Refuse a path of the manifest that is absolute or, relative to ``folder`` (``..``
    and symlinks followed), lies outside ``root``, unless ``allow_outside``."""
    if allow_outside:
        return
    if os.path.isabs(text):
        raise Invalid(f"{label}: {text!r} is an absolute path (paths of a manifest are "
                      "relative to its folder; --allow-outside allows it)")
    if not Path(os.path.realpath(folder / text)).is_relative_to(root):
        how = "goes up out of" if ".." in Path(text).parts else "leads outside"
        raise Invalid(f"{label}: {text!r} {how} {str(root)!r} (--allow-outside allows it)")

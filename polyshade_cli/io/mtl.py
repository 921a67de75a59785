"""MTL material libraries of an OBJ file: the ``Kd`` colour and the ``Ka``, ``Ks`` and
``Ns`` terms of the materials the OBJ uses (``material_terms``), the texture files they name
(for the depfile; textures are not applied), and one warning per library and problem.
"""

from __future__ import annotations

import re
from pathlib import Path

from polyshade_cli.files import FileKind, file_status
from polyshade_cli.io.text import is_ascii_number
from polyshade_cli.limits import MAX_EXPONENT

TEXTURE_OPTIONS = {**dict.fromkeys(("-blendu", "-blendv", "-bm", "-boost", "-cc", "-clamp",
                                    "-imfchan", "-texres", "-type"), (1, 1)),
                   "-mm": (2, 2), **dict.fromkeys(("-o", "-s", "-t"), (1, 3))}
"""The options of an MTL texture map statement (``map_Kd -s 2 2 1 wood.png``) and the
least and most values each takes (``-o``, ``-s`` and ``-t``: one to three numbers), as the
MTL specification defines them; the file name is the rest of the statement."""

_WORD = re.compile(r"\S+")


def material_terms(path: Path, libraries: list[str], used: dict[str, int],
                    warnings: list[str], sources: list[Path]
                    ) -> tuple[dict[str, tuple[float, float, float]], dict[str, dict],
                               list[Path]]:
    """``Kd`` of the ``used`` materials in the OBJ's ``libraries`` (resolved against its
    folder), by name, the ``Material`` fields their ``Ka``, ``Ks`` and ``Ns`` give
    (``_material_fields``), by name, and the libraries read. A library that is missing or
    not a regular file, texture maps, bad values (one line per library and problem, naming
    the materials), materials defined twice and used materials no library defines become
    ``warnings`` (appended to); the libraries read and the existing texture files they reference are
    appended to ``sources``."""
    kd: dict[str, tuple[float, float, float]] = {}
    terms: dict[str, dict] = {}
    textures: set[str] = set()
    defined: set[str] = set()
    problems: dict[tuple[Path, str], dict[str, None]] = {}
    read: list[Path] = []
    for name in libraries:
        library = path.parent / name
        text = _library_text(path, name, library, warnings)
        if text is not None:
            read.append(library)
            sources.append(library)
            textures |= _read_library(library, text, used, kd, terms, defined, problems,
                                      sources)
    for (library, problem), names in problems.items():
        warnings.append(f"{library}: {_listed(list(names), 'material')}: {problem}")
    if textures:
        warnings.append(f"{path}: texture maps are not applied ({', '.join(sorted(textures))})")
    undefined = [m for m in used if m not in defined]
    if read and undefined:
        warnings.append(f"{path}: no material library defines "
                        f"{_listed(undefined, 'material')}; the scene's material is used")
    missing = [m for m in used if m in defined and m not in kd]
    if kd and missing:
        warnings.append(f"{path}: materials without a Kd colour: {', '.join(missing)}")
    return kd, terms, read


def _listed(names: list[str], noun: str, shown: int = 5) -> str:
    """``material a``, ``materials a, b, c and 12 more``."""
    head = ", ".join(names[:shown])
    more = f" and {len(names) - shown} more" if len(names) > shown else ""
    return f"{noun}{'s' if len(names) > 1 else ''} {head}{more}"


def _library_text(path: Path, name: str, library: Path, warnings: list[str]) -> str | None:
    """The text of the material library ``name`` of the OBJ ``path``, at ``library``; None,
    with a warning, if it is missing, not a regular file or unreadable."""
    status = file_status(library)
    if status.kind in (FileKind.MISSING, FileKind.INACCESSIBLE, FileKind.INVALID):
        warnings.append(f"{path}: material library {name} not found; using the scene's "
                        "material")
        return None
    if not status.regular:
        warnings.append(f"{path}: material library {name} is not a regular file; ignored")
        return None
    try:
        raw = library.read_bytes()
    except OSError as exc:
        warnings.append(f"{path}: cannot read material library {name}: {exc.strerror}")
        return None
    try:  # decoded as the OBJ is, so that names in either code page match
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


def _read_library(library: Path, text: str, used: dict[str, int],
                  kd: dict[str, tuple[float, float, float]], terms: dict[str, dict],
                  defined: set[str], problems: dict[tuple[Path, str], dict[str, None]],
                  sources: list[Path]) -> set[str]:
    """Add the ``Kd`` of the ``used`` materials of the MTL ``text`` to ``kd``, the fields
    their ``Ka``, ``Ks`` and ``Ns`` give to ``terms`` and their names to ``defined``; bad
    values and repeated definitions go to ``problems`` (by library and problem, the
    materials); the texture files of those materials that exist are appended to
    ``sources``. Returns the texture-map keywords of those materials."""
    textures = set()
    current = None
    for line in text.splitlines():
        words = line.split()
        if not words:
            continue
        if words[0] == "newmtl":
            current = " ".join(words[1:])
            if current in used:
                if current in defined:
                    problems.setdefault((library, "defined again (the later statements "
                                         "replace the earlier)"), {})[current] = None
                defined.add(current)
        elif current not in used:
            continue
        elif words[0] in ("Kd", "Ka", "Ks", "Ns"):
            value, problem = _mtl_value(words)
            if problem is not None:
                problems.setdefault((library, problem), {})[current] = None
            elif words[0] == "Kd":
                kd[current] = value
            else:
                terms.setdefault(current, {}).update(_material_fields(words[0], value))
        elif words[0].lower().startswith("map_"):
            textures.add(words[0])
            name = _texture_file(line)
            if name is not None and file_status(library.parent / name).regular:
                sources.append(library.parent / name)
    return textures


def _texture_file(line: str) -> str | None:
    """The file name of the MTL texture map statement ``line`` (``map_Kd -clamp on my
    tex.png`` names ``my tex.png``): the rest of the statement after its keyword and its
    options (``TEXTURE_OPTIONS``: an option's extra values are taken while they are
    numbers), the spaces inside it kept; None if nothing is left."""
    words = list(_WORD.finditer(line))
    k = 1
    while k < len(words) and words[k].group() in TEXTURE_OPTIONS:
        least, most = TEXTURE_OPTIONS[words[k].group()]
        taken = least
        while taken < most and k + taken + 1 < len(words) and is_ascii_number(
                words[k + taken + 1].group()):
            taken += 1
        k += 1 + taken
    return line[words[k].start():].rstrip() if k < len(words) else None


def _mtl_value(words: list[str]) -> tuple[object, str | None]:
    """The value of an MTL ``Kd``, ``Ka``, ``Ks`` (1 or 3 numbers in [0, 1]: ``Kd r``
    means ``Kd r r r``) or ``Ns`` (one number in [0, 1e6]) statement ``words``, and None;
    or None and the problem. Numbers are spelled in ASCII, as in the OBJ; ``spectral`` and
    ``xyz`` colours are not read."""
    key, values = words[0], words[1:]
    if key == "Ns":
        if len(values) != 1 or not is_ascii_number(values[0]):
            return None, "Ns is not one number; ignored"
        ns = float(values[0])
        if not 0.0 <= ns <= MAX_EXPONENT:
            return None, f"Ns outside [0, {MAX_EXPONENT:g}]; ignored"
        return ns, None
    if len(values) not in (1, 3) or not all(is_ascii_number(v) for v in values):
        return None, f"{key} is not 1 or 3 numbers; ignored"
    rgb = tuple(float(v) for v in values * (3 // len(values)))
    if not all(0.0 <= c <= 1.0 for c in rgb):
        return None, f"{key} outside [0, 1]; ignored"
    return rgb, None


def _material_fields(key: str, value: object) -> dict[str, object]:
    """The ``Material`` fields an MTL ``Ka``, ``Ks`` or ``Ns`` of ``value`` (``_mtl_value``)
    gives. The model's ambient and specular terms are a weight times a colour: ``Ka`` gives
    ``ka``, its largest component (the ambient term takes the diffuse colour); ``Ks`` gives
    ``ks``, its largest component, and ``specular_color``, Ks divided by it, so that their
    product is Ks; ``Ns`` gives ``ns``."""
    if key == "Ns":
        return {"ns": value}
    top = max(value)
    if key == "Ka":
        return {"ka": top}
    color = tuple(c / top for c in value) if top > 0 else (1.0, 1.0, 1.0)
    return {"ks": top, "specular_color": color}

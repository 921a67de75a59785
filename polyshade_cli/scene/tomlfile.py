"""Reading a TOML file of the user's (a scene file, a batch manifest) safely: a regular
file of at most ``MAX_SCENE_BYTES`` of UTF-8, nested at most ``MAX_SCENE_DEPTH`` levels
(``toml_depth``, counted on the text before ``tomllib`` sees it), parsed, with every problem
one ``InputError`` line naming the file."""

from __future__ import annotations

import re
from pathlib import Path

from polyshade_cli.errors import InputError
from polyshade_cli.files import FileKind, file_status


def read_text_file(path: Path, what: str = "scene file") -> str:
    """Read the TOML file ``what`` as UTF-8 text, refusing anything but a regular file."""
    status = file_status(path)
    problem = {FileKind.MISSING: "no such file"}.get(status.kind, status.reason)
    if not status.regular:
        raise InputError(f"{path}: cannot read {what}: {problem or 'not a regular file'}")
    try:
        with open(path, "rb") as stream:
            data = stream.read(MAX_SCENE_BYTES + 1)  # no more, even if the file grows
    except OSError as error:  # removed or made unreadable since
        reason = error.strerror or type(error).__name__
        raise InputError(f"{path}: cannot read {what}: {reason}") from None
    if len(data) > MAX_SCENE_BYTES:
        raise InputError(f"{path}: invalid TOML: larger than {MAX_SCENE_BYTES >> 20} MiB")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise InputError(
            f"{path}: invalid TOML: not UTF-8 text (bad byte at offset {error.start})"
        ) from None


MAX_SCENE_BYTES = 1 << 20
"""Scene files larger than this (1 MiB) are refused unread: scenes are a few hundred bytes."""


MAX_SCENE_DEPTH = 32
"""Scene files nested deeper than this many levels are refused before parsing (``tomllib``
takes time superlinear in the depth of a dotted key: 6 s for 50,000 levels, 35 s for
100,000). The bundled scenes and the documented example use at most 5."""


_TOML_TOKEN = re.compile(
    r'"""(?:[^\\]|\\[\s\S])*?""""{0,2}|\'\'\'[\s\S]*?\'\'\'\'{0,2}'
    r'|"(?:[^"\\\n]|\\.)*"|\'[^\'\n]*\'|#[^\n]*|[\[\]{}=,.\n]'
)
"""The tokens ``toml_depth`` follows: strings and comments (skipped whole, so that their dots
and brackets do not count), brackets, ``=``, ``,``, ``.`` and line ends."""


def toml_depth(text: str, limit: int) -> int:
    """An upper bound on the nesting depth of a TOML document, counted on its text, or
    ``limit + 1`` as soon as it exceeds ``limit``.

    Why it exists: ``tomllib`` takes time superlinear in the depth of a dotted key (6 s for
    50,000 levels, 35 s for 100,000), so a small hostile file would hang a run; this count
    is linear and runs first (``parse_toml``), refusing such a file in milliseconds.

    A level is a table or an array: a key ``a.b.c`` is 3 levels below the table of its
    header (a header ``[x.y]`` is 2 levels, ``[[x.y]]`` 3), an inline table or an array one
    level below what holds it. Dots count only where a key is expected (not in numbers,
    strings or comments). On a document that is not valid TOML the count may be anything;
    ``tomllib`` refuses such a document anyway. Linear in the text.
    """
    deepest = 0
    base = 0  # levels of the table whose keys are being read
    header_levels = 0  # levels of the current [header]'s table
    value_level = 0  # levels of the value being read
    dots = 0  # dots of the key being read
    in_key = True  # a key is expected: a line's start, after "{" or "," in an inline table
    header = 0  # 1 inside a [header] (2: [[header]]), 3 after it until the line ends
    stack: list[tuple[str, int, int]] = []  # open "[" / "{": (kind, base, value_level)
    for match in _TOML_TOKEN.finditer(text):
        token = match.group()
        level = 0
        if token == "\n":
            if not stack:
                in_key, dots, header, base = True, 0, 0, header_levels
        elif token == ".":
            if in_key or header in (1, 2):
                dots += 1
                level = base + dots + 1
        elif token == "=":
            if in_key and not header:
                in_key, value_level = False, base + dots + 1
                level = value_level
        elif header in (1, 2):
            if token == "[" and dots == 0:
                header = 2
            elif token == "]":
                header_levels = base = level = dots + header
                header = 3
        elif token == "[":
            if in_key and not stack and not header:
                header, dots = 1, 0
                base = 0
            elif not header:
                stack.append(("[", base, value_level))
                value_level += 1
                level = value_level
        elif token == "{":
            if not header:
                stack.append(("{", base, value_level))
                base, in_key, dots = value_level, True, 0
                level = base + 1
        elif token in "]}":
            if stack and not header:
                _, base, value_level = stack.pop()
                in_key = False
        elif token == ",":
            if stack and stack[-1][0] == "{":
                in_key, dots = True, 0
        if level > deepest:
            deepest = level
            if deepest > limit:
                return limit + 1
    return deepest


def parse_toml(path: Path, what: str = "scene file") -> dict[str, object]:
    """The TOML document of the file ``what`` at ``path``, or ``InputError`` naming it and
    the problem (not a regular file, too large or deep, not UTF-8, invalid TOML)."""
    import tomllib  # only here: most runs read no TOML file

    text = read_text_file(path, what)
    if toml_depth(text, MAX_SCENE_DEPTH) > MAX_SCENE_DEPTH:
        raise InputError(f"{path}: invalid TOML: nested deeper than {MAX_SCENE_DEPTH} levels")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise InputError(f"{path}: invalid TOML: {error}") from None
    except ValueError:  # int() refusing a literal over sys.get_int_max_str_digits()
        raise InputError(f"{path}: invalid TOML: an integer has too many digits") from None
    except RecursionError:
        raise InputError(f"{path}: invalid TOML: arrays or tables nested too deeply") from None
    return data

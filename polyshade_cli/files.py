"""What a path names, checked with one ``stat`` before a file is opened.

Opening a FIFO blocks and reading a directory fails with an unhelpful message, so the
readers of mesh, material and scene files ask ``file_status`` first. It only classifies
the path; each caller words its own message (or warning) from the ``FileStatus``.
"""

from __future__ import annotations

import os
import stat
from dataclasses import dataclass
from enum import Enum
from pathlib import Path

from polyshade_cli.errors import InputError


class FileKind(Enum):
    """What ``stat`` says a path is."""

    REGULAR = "regular"  # a regular file with data
    EMPTY = "empty"  # a regular file of 0 bytes
    DIRECTORY = "directory"
    SPECIAL = "special"  # a FIFO, socket or device: opening it may block
    MISSING = "missing"  # no such file (FileNotFoundError)
    INACCESSIBLE = "inaccessible"  # any other OSError: permission, a loop of links, ...
    INVALID = "invalid"  # a path the OS cannot be given (ValueError: an embedded NUL)


@dataclass(frozen=True)
class FileStatus:
    """The result of ``file_status``.

    Attributes
    ----------
    kind : FileKind
        What the path names.
    reason : str
        Why ``stat`` failed: the OSError's ``strerror`` (its type's name if it has none) for
        ``INACCESSIBLE``, the ValueError's message for ``INVALID``; empty otherwise.
    """

    kind: FileKind
    reason: str = ""

    @property
    def regular(self) -> bool:
        """Whether the path is a regular file, empty or not."""
        return self.kind in (FileKind.REGULAR, FileKind.EMPTY)


def file_status(path: Path | str) -> FileStatus:
    """Classify ``path`` by ``os.stat`` (following symbolic links), without opening it.

    Parameters
    ----------
    path : Path or str
        The path to check.

    Returns
    -------
    FileStatus
        Its kind, and for a failed ``stat`` the reason; never raises.
    """
    try:
        info = os.stat(path)
    except FileNotFoundError:
        return FileStatus(FileKind.MISSING)
    except OSError as error:
        return FileStatus(FileKind.INACCESSIBLE, error.strerror or type(error).__name__)
    except ValueError as error:
        return FileStatus(FileKind.INVALID, str(error))
    if stat.S_ISDIR(info.st_mode):
        return FileStatus(FileKind.DIRECTORY)
    if not stat.S_ISREG(info.st_mode):
        return FileStatus(FileKind.SPECIAL)
    return FileStatus(FileKind.EMPTY if info.st_size == 0 else FileKind.REGULAR)


FILE_PROBLEMS = {FileKind.MISSING: "no such file", FileKind.DIRECTORY: "is a directory",
                 FileKind.SPECIAL: "not a regular file", FileKind.EMPTY: "empty file"}


def check_regular_file(path: Path) -> None:
    """Raise ``InputError`` (one line naming ``path``) unless it is an existing, non-empty
    regular file (a FIFO would block ``open``)."""
    status = file_status(path)
    if status.kind in (FileKind.INACCESSIBLE, FileKind.INVALID):
        raise InputError(f"{path}: cannot access: {status.reason}")
    if status.kind is not FileKind.REGULAR:
        raise InputError(f"{path}: {FILE_PROBLEMS[status.kind]}")

"""files.file_status: one stat classifies a path, with the reason when it fails."""

from __future__ import annotations

import errno
import os
from pathlib import Path

import pytest

from polyshade_cli.files import FileKind, FileStatus, file_status


def test_regular_and_empty_files(tmp_path: Path) -> None:
    full, empty = tmp_path / "a.obj", tmp_path / "b.obj"
    full.write_text("v 0 0 0\n")
    empty.write_bytes(b"")
    assert file_status(full) == FileStatus(FileKind.REGULAR)
    assert file_status(str(empty)) == FileStatus(FileKind.EMPTY)
    assert file_status(full).regular and file_status(empty).regular


def test_a_link_is_followed(tmp_path: Path) -> None:
    (tmp_path / "a.obj").write_text("v 0 0 0\n")
    (tmp_path / "link.obj").symlink_to("a.obj")
    (tmp_path / "dangling.obj").symlink_to("gone.obj")
    assert file_status(tmp_path / "link.obj").kind is FileKind.REGULAR
    assert file_status(tmp_path / "dangling.obj").kind is FileKind.MISSING


def test_what_is_not_a_regular_file(tmp_path: Path) -> None:
    os.mkfifo(tmp_path / "fifo")  # stat must not block on it
    statuses = {name: file_status(tmp_path / name) for name in ("fifo", ".", "gone")}
    assert statuses == {"fifo": FileStatus(FileKind.SPECIAL),
                        ".": FileStatus(FileKind.DIRECTORY),
                        "gone": FileStatus(FileKind.MISSING)}
    assert not any(status.regular for status in statuses.values())


def test_a_failed_stat_gives_its_reason(tmp_path: Path) -> None:
    (tmp_path / "a.obj").write_text("v 0 0 0\n")
    through_a_file = file_status(tmp_path / "a.obj" / "b.obj")
    assert through_a_file == FileStatus(FileKind.INACCESSIBLE, os.strerror(errno.ENOTDIR))
    assert file_status(tmp_path / "a\0.obj") == FileStatus(FileKind.INVALID,
                                                           "embedded null byte")


@pytest.mark.skipif(os.geteuid() == 0, reason="root may search any folder")
def test_a_folder_without_search_permission(tmp_path: Path) -> None:
    folder = tmp_path / "closed"
    folder.mkdir()
    (folder / "a.obj").write_text("v 0 0 0\n")
    folder.chmod(0)
    try:
        status = file_status(folder / "a.obj")
    finally:
        folder.chmod(0o755)
    assert status == FileStatus(FileKind.INACCESSIBLE, os.strerror(errno.EACCES))

"""The hidden temporary files outputs are written into, and the removal of those whose
writer is provably gone.

An output is written into a temporary file beside it and renamed over it once complete
(``io.image.write_image``, ``cli.depfile.write_depfile``); a writer killed (SIGKILL, a Dask
worker lost) leaves its temporary behind. Several runs, on one machine or on several
sharing the folder, may write the same output at once, so a temporary may only be removed
once its writer is known to be gone. The name records who wrote it, in fixed-width fields
after the output's name (in UTF-8, its bytes that are not UTF-8 escaped as ``%XX`` and
``%`` as ``%25``; cut, when long, at a length that depends on the name alone)::

    .NAME.HOST.PID.START.RANDOM.tmpSUFFIX

HOST is 12 hex digits of a hash of the host name, the kernel's boot id and the PID
namespace: processes with the same HOST see each other's PIDs (other machines, boots and
containers get other values, and their temporaries are never removed). PID (8 hex digits)
and START (12, the process's start time from /proc/PID/stat, in clock ticks since boot;
0 where unknown) tell a writer from a later process given the same PID. A writer is gone
when no process has its PID, or the process of that PID started at another time or has
exited (a zombie of no live thread).
"""

from __future__ import annotations

import functools
import hashlib
import os
import re
import socket
from collections.abc import Iterable
from itertools import product
from pathlib import Path
from typing import NamedTuple

NAME_MAX = 255
"""The longest file name, in bytes, of the usual file systems: a temporary's name stays
within it whatever the output's."""

SUFFIX_MAX = 16
"""The longest suffix (in bytes) of the output a temporary keeps, which tells OpenImageIO
the format; a longer one (a dependency file's, say) is left out."""

_FIELDS = re.compile(r"([0-9a-f]{12})\.([0-9a-f]{8})\.([0-9a-f]{12})\.[0-9a-f]{8}")
FIELDS_LENGTH = 12 + 1 + 8 + 1 + 12 + 1 + 8
"""The length of the HOST.PID.START.RANDOM fields (``_FIELDS``) in a temporary's name."""


class Writer(NamedTuple):
    """Who wrote a temporary: ``host`` (12 hex digits, ``host_id``), the process's ``pid``
    and its ``start`` time (clock ticks since boot; 0 where unknown)."""

    host: str
    pid: int
    start: int


@functools.cache
def host_id() -> str:
    """This host's identity in temporary names: 12 hex digits of a hash of the host name,
    the boot id and the PID namespace, those parts that can be read."""
    parts = [socket.gethostname()]
    try:
        parts.append(Path("/proc/sys/kernel/random/boot_id").read_text().strip())
        parts.append(os.readlink("/proc/self/ns/pid"))
    except OSError:  # no /proc (not Linux), or one that hides them: the host name alone
        pass
    return hashlib.blake2b("\0".join(parts).encode(), digest_size=6).hexdigest()


def process_start(pid: int) -> tuple[int, bool] | None:
    """The start time (clock ticks since boot) of the process ``pid`` and whether it has
    exited (a zombie, not yet reaped, with no thread left: a leader thread that exits
    before the others is a zombie too), from /proc/PID; None if that cannot be read."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_bytes()
        fields = stat[stat.rindex(b")") + 2:].split()  # after the command, which may hold spaces
        exited = fields[0] in (b"Z", b"X") and os.listdir(f"/proc/{pid}/task") == [str(pid)]
    except OSError:
        return None
    return int(fields[19]), exited


_started: dict[int, int] = {}
"""This process's start time by PID (a forked child has another)."""


def this_writer() -> Writer:
    """The writer of this process."""
    pid = os.getpid()
    if pid not in _started:
        _started[pid] = (process_start(pid) or (0, False))[0]
    return Writer(host_id(), pid, _started[pid])


def _ends(path: Path) -> tuple[str, str]:
    """What the names of ``path``'s temporaries begin with (the dot, the output's name
    spelt in UTF-8 and cut to leave room for the rest: ``_stem``, and a dot) and end with
    (``.tmp`` and the suffix)."""
    suffix = path.suffix if len(os.fsencode(path.suffix)) <= SUFFIX_MAX else ""
    tail = f".tmp{suffix}"
    room = NAME_MAX - 2 - FIELDS_LENGTH - len(os.fsencode(tail))
    return f".{_stem(path.name, room)}.", tail


def _stem(name: str, room: int) -> str:
    """The file name ``name`` (as ``os.fsdecode`` gives it: a byte that is not UTF-8 as a
    surrogate) as its temporaries' names hold it, in at most ``room`` bytes: each byte that
    is not UTF-8 as ``%XX`` and ``%`` as ``%25``, so that the stem is UTF-8 (OpenImageIO
    takes no other file name) and names of other bytes keep other stems; cut after a whole
    character or escape (a cut character would not be UTF-8)."""
    pieces, used = [], 0
    for char in name:
        if "\udc80" <= char <= "\udcff":
            piece = f"%{ord(char) - 0xdc00:02X}"
        else:
            piece = "%25" if char == "%" else char
        used += len(piece.encode())
        if used > room:
            break
        pieces.append(piece)
    return "".join(pieces)


def temporary_path(path: Path, writer: Writer | None = None) -> Path:
    """A new hidden file name beside ``path`` to write it into, at most ``NAME_MAX`` bytes,
    recording its ``writer`` (default: this process) and a random tag."""
    host, pid, start = writer or this_writer()
    head, tail = _ends(path)
    return path.parent / f"{head}{host}.{pid:08x}.{start:012x}.{os.urandom(4).hex()}{tail}"


def temporary_writer(path: Path, name: str) -> Writer | None:
    """The writer recorded in ``name`` if it is the name of a temporary ``temporary_path``
    makes for ``path``, else None."""
    return _recorded_writer(name, *_ends(path))


def _recorded_writer(name: str, head: str, tail: str) -> Writer | None:
    """``temporary_writer`` of a name given what the temporaries' names begin and end
    with (``_ends``)."""
    if (len(name) != len(head) + FIELDS_LENGTH + len(tail) or not name.startswith(head)
            or not name.endswith(tail)):
        return None
    fields = _FIELDS.fullmatch(name, len(head), len(name) - len(tail))
    if fields is None:
        return None
    return Writer(fields[1], int(fields[2], 16), int(fields[3], 16))


def writer_gone(writer: Writer) -> bool:
    """Whether ``writer`` can no longer write: a process of this host (``host_id``) and no
    process of its PID lives, or the one that does started at another time or has exited.
    A writer of another host, or whose state cannot be read, is taken to be alive."""
    if writer.host != host_id() or not 0 < writer.pid < 1 << 31:
        return False
    try:
        os.kill(writer.pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:  # another user's process: alive; /proc may still tell its start
        pass
    now = process_start(writer.pid)
    if now is None:
        return False
    start, exited = now
    return exited or (writer.start != 0 and start != writer.start)


def dead_temporaries(paths: Iterable[Path]) -> list[Path]:
    """The temporaries beside the files ``paths`` whose writers are gone (``writer_gone``),
    sorted; each folder is listed once."""
    ends: dict[Path, dict[str, set[str]]] = {}  # folder -> tail -> heads (``_ends``)
    for path in paths:
        head, tail = _ends(path)
        ends.setdefault(path.parent, {}).setdefault(tail, set()).add(head)
    found = []
    for folder, heads in ends.items():
        try:
            names = [name for name in os.listdir(folder) if name.startswith(".")]
        except OSError:  # no folder yet, or one that cannot be listed: nothing to remove
            continue
        for name, (tail, starts) in product(names, heads.items()):
            head = name[:max(len(name) - len(tail) - FIELDS_LENGTH, 0)]
            writer = _recorded_writer(name, head, tail) if head in starts else None
            if writer is not None and writer_gone(writer):
                found.append(folder / name)
    return sorted(found)


def remove_dead_temporaries(paths: Iterable[Path]) -> None:
    """Remove the temporaries beside the files ``paths`` whose writers are gone
    (``dead_temporaries``); one that cannot be removed (another user's, in a sticky
    folder) is left."""
    for dead in dead_temporaries(paths):
        try:
            dead.unlink(missing_ok=True)
        except OSError:
            pass

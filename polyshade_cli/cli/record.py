"""What a batch records beside its manifest to decide a rerun, as ninja's log does: for each
output, what made it, so that a rerun renders exactly the images whose result would change.

The record of ``m.toml`` is ``.m.toml.polyshade-record.json`` in the manifest's folder, one
entry per output (its absolute path, as the plan names it)::

    {"polyshade": VERSION, "settings": {FACET: DIGEST}, "read": {PATH: IDENTITY},
     "output": IDENTITY}

- ``settings``: a digest of each part of the image's scene after the manifest's overrides
  (``facets``: resolution, shading, camera, light, ambient, material, objects, the other
  render settings, the output format). The render settings' values are kept once in the
  record's ``render`` table, by digest, so that a rerun names the key that changed.
- ``read``: the identity (size, mtime_ns, inode) of every file the image read: its input,
  its scene file's meshes, its OBJs' material libraries (known once it has loaded). A file
  modified less than ``RACY_S`` before the run looked at it is recorded as unknown: a
  later write within the file system's timestamp granularity would not change its mtime.
- ``output``: the output's identity after it was written: a missing, truncated or replaced
  output is rendered again.

The record is written atomically (a temporary renamed over it) at the end of a run, also an
interrupted one, merged under an ``flock`` of ``.m.toml.polyshade-record.lock`` with what
other batches of the manifest wrote meanwhile. A missing record means "new"; a corrupt one,
"record unreadable" (one warning): either renders everything, never a crash nor a wrong
skip.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import time
from collections import Counter
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path
from typing import Any

from polyshade_cli import __version__
from polyshade_cli.cli.plan import PlannedImage
from polyshade_cli.errors import signals_held
from polyshade_cli.io.image import ImageEncoding
from polyshade_cli.io.temporaries import remove_dead_temporaries, temporary_path
from polyshade_cli.library import METHODS
from polyshade_cli.scene import schema
from polyshade_cli.scene.model import RenderSettings, Scene

RECORD_FORMAT = 1
"""The record's layout: a record of another is unreadable (everything renders again)."""

RACY_S = 0.1
"""A file modified less than this before a run looked at it is recorded as unknown (the
file system's timestamps are coarser than a nanosecond: 1 to 10 ms on Linux)."""

REASONS = ("new", "record unreadable", "forced", "version changed", "settings changed",
           "input changed", "file read changed", "output missing", "output changed")
"""The kinds of reasons an image renders, as ``--json`` counts them."""

RENDER_KEYS = {s.field: s.toml or s.field for s in schema.SETTINGS if s.section == "render"}
"""How a manifest names each ``RenderSettings`` field (``fast_phong_tolerance`` is
``fps_tolerance``)."""

OWN_FACETS = ("width", "height", "shading", "threads")
"""The render settings that are not the ``render`` facet: the resolution and shading are
facets of their own, and the threads do not change an image."""

Identity = list[int] | None
"""A file's size, mtime_ns and inode; None where unknown (missing, or modified too
recently to tell: ``RACY_S``)."""


def record_path(manifest: Path) -> Path:
    """The record of ``manifest``: ``.NAME.polyshade-record.json`` beside it."""
    manifest = Path(manifest).absolute()
    return manifest.parent / f".{manifest.name}.polyshade-record.json"


def plain(value: Any) -> Any:
    """``value`` as JSON data that is the same in every process: dataclasses as mappings,
    sets sorted (their order varies with the hash seed), paths as text."""
    if is_dataclass(value) and not isinstance(value, type):
        return {f.name: plain(getattr(value, f.name)) for f in fields(value)}
    if isinstance(value, (tuple, list)):
        return [plain(item) for item in value]
    if isinstance(value, (set, frozenset)):
        return sorted(plain(item) for item in value)
    if isinstance(value, Path):
        return str(value)
    return value


def digest(value: Any) -> str:
    """A short digest of ``plain(value)`` (80 bits)."""
    text = json.dumps(plain(value), sort_keys=True, separators=(",", ":"))
    return hashlib.blake2b(text.encode(), digest_size=10).hexdigest()


def method_options() -> dict[str, set[str]]:
    """The render settings that are some method's own, with the methods that take them."""
    owners: dict[str, set[str]] = {}
    for name, method in METHODS.items():
        for option in method.options:
            owners.setdefault(option, set()).add(name)
    return owners


def render_values(scene: Scene, owners: dict[str, set[str]]) -> dict[str, Any]:
    """The render settings that change the image, by manifest key: not those of
    ``OWN_FACETS``, nor a method's option that none of the image's methods takes."""
    used = {obj.shading or scene.render.shading for obj in scene.objects}
    return {RENDER_KEYS.get(f.name, f.name): plain(getattr(scene.render, f.name))
            for f in fields(RenderSettings)
            if f.name not in OWN_FACETS and used & owners.get(f.name, used)}


class Facets:
    """The settings of images (``facets``), the parts that images share computed once:
    a plan's images share their render settings, objects and lights across views, and a
    view's camera across its shadings (the plan keeps them alive, so their ids are
    theirs)."""

    def __init__(self, encoding: ImageEncoding) -> None:
        self.owners = method_options()
        self.format = digest(encoding)
        self.shared: dict[tuple[int, ...], tuple[dict[str, str], str, dict]] = {}
        self.cameras: dict[int, str] = {}

    def of(self, scene: Scene) -> tuple[dict[str, str], str, dict]:
        """The image's facets by name, its render settings' digest and their values."""
        key = (id(scene.render), id(scene.objects), id(scene.lights), id(scene.ambient))
        if key not in self.shared:
            render = scene.render
            values = render_values(scene, self.owners)
            rendered = digest(values)
            self.shared[key] = ({
                "resolution": f"{render.width}x{render.height}",
                "shading": digest([obj.shading or render.shading for obj in scene.objects]),
                "light": digest(scene.lights),
                "ambient": digest(scene.ambient),
                "material": digest([(obj.material, obj.material_given)
                                    for obj in scene.objects]),
                "objects": digest([(obj.mesh, obj.translate, obj.rotate, obj.scale,
                                    obj.crease_angle) for obj in scene.objects]),
                "render": rendered,
                "format": self.format,
            }, rendered, values)
        facets, rendered, values = self.shared[key]
        camera = self.cameras.get(id(scene.camera))
        if camera is None:
            camera = self.cameras[id(scene.camera)] = digest(scene.camera)
        return {**facets, "camera": camera}, rendered, values


def identity(status: os.stat_result, since_ns: int) -> Identity:
    """A file's identity from its status; None if it was modified less than ``RACY_S``
    before ``since_ns`` (or after it)."""
    if status.st_mtime_ns > since_ns - int(RACY_S * 1e9):
        return None
    return [status.st_size, status.st_mtime_ns, status.st_ino]


@dataclass
class Decision:
    """What a run renders.

    Attributes
    ----------
    todo : each job's images to render, in plan order.
    reasons : each of those images' (kind, text) by output; kind one of ``REASONS``.
    skipped : how many images are up to date.
    seconds : what deciding took, the record's reading included.
    """

    todo: list[list[PlannedImage]]
    reasons: dict[str, tuple[str, str]]
    skipped: int
    seconds: float

    def counts(self) -> dict[str, int]:
        """How many images render for each kind of reason."""
        return dict(Counter(kind for kind, _ in self.reasons.values()))


@dataclass
class Record:
    """The record of one manifest: what it held when the run began, and what the run
    rendered (``wrote``), merged into it by ``save``."""

    path: Path
    entries: dict[str, Any]
    render: dict[str, Any]
    warning: str | None = None
    unreadable: bool = False
    unsaved: str | None = None
    started_ns: int = field(default_factory=time.time_ns)
    read_s: float = 0.0
    pending: dict[str, dict] = field(default_factory=dict)
    done: dict[str, dict] = field(default_factory=dict)
    statuses: dict[str, os.stat_result | None] = field(default_factory=dict)

    @classmethod
    def of(cls, manifest: Path) -> Record:
        """The record of ``manifest`` (empty where there is none; where it cannot be read,
        empty, with a ``warning`` and ``unreadable`` set)."""
        path = record_path(manifest)
        started = time.time_ns()  # before anything is looked at: see ``identity``
        start = time.perf_counter()
        try:
            entries, render = read_record(path)
        except FileNotFoundError:
            entries, render = {}, {}
        except (OSError, ValueError, RecursionError) as error:  # RecursionError: nesting
            why = error.strerror if isinstance(error, OSError) else str(error)
            return cls(path, {}, {}, warning=f"{path}: the record of the last runs is "
                       f"unreadable ({why}): every image renders again", unreadable=True,
                       started_ns=started, read_s=time.perf_counter() - start)
        return cls(path, entries, render, started_ns=started,
                   read_s=time.perf_counter() - start)

    def status(self, path: str) -> os.stat_result | None:
        """``os.stat(path)``, kept (many images read one file); None if it fails."""
        if path not in self.statuses:
            try:
                self.statuses[path] = os.stat(path)
            except (OSError, ValueError):
                self.statuses[path] = None
        return self.statuses[path]

    def decide(self, plans: Sequence[Sequence[PlannedImage]], force: bool,
               encoding: ImageEncoding) -> Decision:
        """Which images of the jobs' ``plans`` render, and why: all of them with
        ``force``, else those whose result would change (``reason``)."""
        start = time.perf_counter()
        facets = Facets(encoding)
        todo, reasons = [], {}
        for plan in plans:
            kept = []
            for image in plan:
                settings, rendered, values = facets.of(image.scene)
                why = ("forced", "--force") if force else self.reason(image, settings, values)
                if why is None:
                    continue
                kept.append(image)
                reasons[image.output] = why
                self.render[rendered] = values
                self.pending[image.output] = {
                    "polyshade": __version__, "settings": settings,
                    "read": {path: self.identity_of(path) for path in read_first(image)}}
            todo.append(kept)
        skipped = sum(len(plan) for plan in plans) - len(reasons)
        return Decision(todo, reasons, skipped, self.read_s + time.perf_counter() - start)

    def identity_of(self, path: str) -> Identity:
        """The identity of the file ``path`` now (``identity``; None if it is missing)."""
        status = self.status(path)
        return None if status is None else identity(status, self.started_ns)

    def reason(self, image: PlannedImage, settings: dict[str, str], values: dict
               ) -> tuple[str, str] | None:
        """Why ``image`` renders again, as (kind, text), or None if its output is what it
        would render."""
        if self.unreadable:
            return "record unreadable", "record unreadable"
        entry = self.entries.get(image.output)
        if entry is None:
            return "new", "new"
        try:
            return self.compare(image, entry, settings, values)
        except (KeyError, TypeError, ValueError, AttributeError):
            return "record unreadable", "record unreadable"

    def compare(self, image: PlannedImage, entry: dict, settings: dict[str, str],
                values: dict) -> tuple[str, str] | None:
        """``reason`` against the image's ``entry`` of the record."""
        if entry["polyshade"] != __version__:
            return "version changed", f"polyshade {entry['polyshade']} before"
        old = entry["settings"]
        changed = [name for name, value in settings.items() if old.get(name) != value]
        if changed or old.keys() - settings.keys():
            return "settings changed", f"{self.changed_settings(changed, old, values)} changed"
        for path, known in entry["read"].items():
            now = self.status(path)
            if known is None or now is None or known != [now.st_size, now.st_mtime_ns,
                                                         now.st_ino]:
                kind = "input changed" if path == image.source else "file read changed"
                return kind, f"{shown(path)} {'removed' if now is None else 'changed'}"
        now = self.status(image.output)
        if now is None:
            return "output missing", "output missing"
        if entry["output"] != [now.st_size, now.st_mtime_ns, now.st_ino]:
            return "output changed", "output changed"
        return None

    def changed_settings(self, changed: list[str], old: dict[str, str], values: dict) -> str:
        """The names of the ``changed`` facets, the render settings' keys in place of
        ``render`` where the record has their old values."""
        names = []
        for name in changed or ["settings"]:
            before = self.render.get(old.get("render", "")) if name == "render" else None
            if name == "render" and isinstance(before, dict):
                names += sorted(k for k in values.keys() | before.keys()
                                if values.get(k) != before.get(k)) or ["render settings"]
            else:
                names.append("render settings" if name == "render" else name)
        return " and ".join(names) if len(names) < 3 else (", ".join(names[:-1])
                                                           + " and " + names[-1])

    def wrote(self, output: str, libraries: Iterable[str]) -> None:
        """Record that the image of ``output`` (one this run decided to render) has been
        written, its meshes having read the material ``libraries``: the entry of
        ``decide`` with those files' and the output's identities. The cluster path calls it
        too, from the records its workers return."""
        entry = self.pending.pop(output, None)
        status = self.status_now(output)
        if entry is None or status is None:
            return
        read = dict(entry["read"])
        for path in libraries:
            read.setdefault(str(path), self.identity_of(str(path)))
        self.done[output] = {**entry, "read": read,
                             "output": [status.st_size, status.st_mtime_ns, status.st_ino]}

    def status_now(self, path: str) -> os.stat_result | None:
        """``os.stat(path)`` now (not kept); None if it fails."""
        try:
            return os.stat(path)
        except OSError:
            return None

    @contextmanager
    def saving(self, records: list[dict]) -> Iterator[None]:
        """On leaving, however (a signal, an error), record the images of ``records`` (the
        JSON records of the images written, local or from a cluster's workers: their
        ``output`` and ``libraries``) and ``save``; its warning is then ``unsaved``."""
        try:
            yield
        finally:
            for report in records:
                self.wrote(report["output"], report["libraries"])
            self.unsaved = self.save()

    def save(self) -> str | None:
        """Merge what this run rendered into the record on disk, under its lock, and write
        it atomically; a warning line if it cannot be written (the images then render
        again next time), else None. Nothing is written when nothing rendered."""
        if not self.done:
            return None
        lock = self.path.with_suffix(".lock")
        try:
            with signals_held(), open(lock, "a") as locked:
                fcntl.flock(locked, fcntl.LOCK_EX)
                try:
                    entries, render = read_record(self.path)
                except (OSError, ValueError, RecursionError):  # missing, corrupt: ours alone
                    entries, render = {}, {}
                entries.update(self.done)
                render.update(self.render)
                used = {entry.get("settings", {}).get("render") for entry in entries.values()
                        if isinstance(entry, dict)}
                write_record(self.path, entries, {k: v for k, v in render.items()
                                                  if k in used})
        except OSError as error:
            return (f"{self.path}: cannot write the record of this run ({error.strerror}): "
                    "its images render again next time")
        return None


def read_first(image: PlannedImage) -> list[str]:
    """The files an image reads that are known before it renders: its input and its
    scene's meshes (its OBJs' material libraries are known once they are loaded)."""
    return list(dict.fromkeys([str(image.source),
                               *(str(obj.mesh) for obj in image.scene.objects)]))


def read_record(path: Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """The entries and the render table of the record at ``path``; raises ``OSError``
    (``FileNotFoundError`` where there is none), ``ValueError`` (not a record) or
    ``RecursionError`` (JSON nested too deep)."""
    with open(path, "rb") as file:
        data = json.loads(file.read())
    if (not isinstance(data, dict) or data.get("format") != RECORD_FORMAT
            or not isinstance(data.get("outputs"), dict)
            or not isinstance(data.get("render"), dict)):
        raise ValueError("not a polyshade record of this version")
    return data["outputs"], data["render"]


def write_record(path: Path, entries: dict[str, Any], render: dict[str, Any]) -> None:
    """Write the record atomically: into a temporary beside it (those of writers now gone
    removed first), flushed to disk, then renamed over it."""
    remove_dead_temporaries([path])
    tmp = temporary_path(path)
    try:
        with open(tmp, "w", encoding="utf-8", errors="surrogateescape") as file:
            json.dump({"format": RECORD_FORMAT, "outputs": entries, "render": render}, file,
                      separators=(",", ":"))
            file.flush()
            os.fsync(file.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def shown(path: str) -> str:
    """``path`` relative to the working folder where it lies below it, else as it is."""
    relative = os.path.relpath(path)
    return path if relative.startswith(os.pardir) else relative

"""The JSON reports of renders: one record per image, and the totals of a run."""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

from polyshade_cli.cli.rendering import WrittenImage
from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.library import METHODS


def one_line(text: str) -> str:
    """``text`` on one line: line breaks (which file names may hold) written as ``\\n`` and
    ``\\r``."""
    return text.replace("\r", "\\r").replace("\n", "\\n")


SHOWN_OF_A_KIND = 3
"""Warnings of one kind printed in full on stderr; one more line counts the rest."""

WARNING_KINDS = (
    ("missing material library", re.compile(r": material library .* not found; ")),
    ("material library not a regular file", re.compile(r": material library .* is not a "
                                                       r"regular file; ")),
    ("unreadable material library", re.compile(r": cannot read material library ")),
    ("texture maps not applied", re.compile(r": texture maps are not applied ")),
    ("material no library defines", re.compile(r": no material library defines ")),
    ("materials without a Kd colour", re.compile(r": materials without a Kd colour: ")),
    ("inconsistently wound edges", re.compile(r" edges are wound inconsistently ")),
    ("ignored option", re.compile(r": ignored, it applies to ")),
    ("views not used", re.compile(r": its \[\[view\]\] tables are not used ")),
)
"""The kinds of warnings whose text varies with more than their subject and numbers (the
libraries, materials, options they name), by name: the loaders' (``io.obj``) and
``guards``'."""


def plural(count: int, noun: str) -> str:
    """``1 image``, ``2 images``: the count with its noun (an ``s`` added but for 1)."""
    return f"{count:,} {noun}{'s' * (count != 1)}"


def warning_kind(warning: str) -> str:
    """What a warning says, for counting those of one kind: a ``WARNING_KINDS`` name, else
    its text after its subject (the file, option or job it begins with), numbers left
    out."""
    for kind, pattern in WARNING_KINDS:
        if pattern.search(warning):
            return kind
    return re.sub(r"\d+", "N", warning.split(": ", 1)[-1])


def warning_lines(warnings: Sequence[str], shown: int = SHOWN_OF_A_KIND) -> list[str]:
    """The lines that print ``warnings`` on stderr: kind by kind (``warning_kind``, in the
    order they first appear), the first ``shown`` of each, then one line counting the rest
    (``polyshade: warning: ... and 1,999 more: missing material library``)."""
    by_kind: dict[str, list[str]] = {}
    for warning in warnings:
        by_kind.setdefault(warning_kind(warning), []).append(warning)
    lines = []
    for kind, some in by_kind.items():
        more = len(some) - shown if len(some) > shown + 1 else 0
        lines += [one_line(f"polyshade: warning: {w}") for w in some[:len(some) - more]]
        if more:
            lines.append(one_line(f"polyshade: warning: ... and {more:,} more: {kind}"))
    return lines


def image_report(written: WrittenImage, meshes: dict[Path, MeshData],
                 warnings: Sequence[str] = ()) -> dict:
    """The JSON record of one image, whose ``warnings`` are the run's ``warnings`` and those
    of its scene's meshes, and ``libraries`` the material libraries its meshes read (what
    a batch's record watches besides the meshes: ``record.Record.wrote``)."""
    planned, result = written.planned, written.result
    scene = planned.scene
    timings = dict(result.timings_s, write=written.write_s)
    timings["total"] = sum(timings.values())
    return {
        "output": planned.output,
        "outputs": list(planned.files),
        "width": scene.render.width,
        "height": scene.render.height,
        "shading": planned.shading,
        "shading_by_object": [obj.shading or scene.render.shading for obj in scene.objects],
        "view": planned.view,
        "input": planned.source,
        "triangles": result.triangles,
        **{METHODS[name].report_key: nested(report)
           for name, report in result.shading_reports.items()},
        "camera": result.camera.describe(),
        "threads": scene.render.threads,
        "warnings": [*warnings, *(w for path in dict.fromkeys(o.mesh for o in scene.objects)
                                  for w in meshes[path].warnings)],
        "libraries": [str(library) for path in dict.fromkeys(o.mesh for o in scene.objects)
                      for library in meshes[path].libraries],
        "timings_s": {k: round(v, 6) for k, v in timings.items()},
    }


def nested(report: dict[str, int]) -> dict:
    """A method's counts with dotted keys made mappings: ``{"pixels.flat": 3}`` gives
    ``{"pixels": {"flat": 3}}``."""
    out: dict = {}
    for key, count in report.items():
        group, _, name = key.rpartition(".")
        (out.setdefault(group, {}) if group else out)[name] = count
    return out


def run_report(records: list[dict], wall_s: float) -> dict:
    """The report of a run: a single image's record as it is; for several images the
    totals (``images``, the outputs, the triangle counts and each stage's seconds summed
    over the images, the warnings) with each record under ``renders``. ``wall_s``: the
    run's seconds from start to end."""
    if len(records) == 1:
        return {**records[0], "wall_s": round(wall_s, 6)}
    first = records[0]
    return {
        "outputs": [o for r in records for o in r["outputs"]],
        "images": len(records),
        "triangles": {k: sum(r["triangles"][k] for r in records) for k in first["triangles"]},
        "timings_s": {k: round(sum(r["timings_s"][k] for r in records), 6)
                      for k in first["timings_s"]},
        "wall_s": round(wall_s, 6),
        "warnings": list(dict.fromkeys(w for r in records for w in r["warnings"])),
        "renders": records,
    }


def wrote_line(record: dict, show_view: bool, output: str | None = None) -> str:
    """The line on stderr for one image written (naming its view if ``show_view``; its
    output as ``output`` spells it, by default as the record does)."""
    view = f", view {record['view']}" if show_view else ""
    return (f"wrote {output or record['output']} ({record['width']}x{record['height']}, "
            f"{record['shading']}{view}, {record['triangles']['input']} triangles, "
            f"{record['timings_s']['total']:.2f} s)")

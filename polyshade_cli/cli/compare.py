"""``polyshade compare A B``: how far apart two images are, in 8-bit levels; or two folders'
images paired by relative path (``compare_folders``), with an HTML report
(``compare_report``).

For a Makefile's regression check: the largest and the RMS difference of the colour channels
(those of R, G, B and A that both images hold, ``io.image.open_levels``), how many pixels
differ by more than a threshold, and a heat map of the difference. The images are read and
compared in bands of rows: only the heat map grows with their size.

Of two folders, a pair passes when its images differ by at most the threshold. It fails when
they differ by more, when the image is in REFERENCE_DIR only (missing: a CI run that stopped
producing an image must not pass) or when the two cannot be compared (sizes differ, a file
that cannot be read: the pair's status is ``error``, with the reason). An image in NEW_DIR
only (extra) is reported and does not fail: it has no reference yet."""

from __future__ import annotations

import json
import math
import os
from collections import Counter
from dataclasses import dataclass, replace
from pathlib import Path

import click
import numpy as np

from polyshade_cli.cli.compare_report import (
    FAILING,
    STATUSES,
    report_html,
    write_page,
    write_pictures,
)
from polyshade_cli.cli.guards import check_fits, memory_available
from polyshade_cli.cli.params import FloatRange
from polyshade_cli.errors import InputError
from polyshade_cli.io.image import (
    SUPPORTED_OUTPUT_SUFFIXES,
    LevelsImage,
    check_output_path,
    check_writable_file,
    open_levels,
    write_image,
)

BAND_PIXELS = 1 << 18
"""Pixels compared at a time, in bands of whole rows: the float64 temporaries of a band
(both images' levels, their difference and its square) stay near 40 MB whatever the
images' size."""

BAND_BYTES = 200 * BAND_PIXELS
"""Peak memory of a band, with a margin: measured, two 4000x4000 RGB PNGs compared take
29 MB more than two 16x12 ones (/usr/bin/time's maximum resident size)."""

BYTES_PER_HEAT_PIXEL = 3
"""The heat map (8-bit RGB), held whole until written; with the decoders' whole-image
buffers (``LevelsImage.decoder_bytes``) the only memory that grows with the images."""


@dataclass(frozen=True)
class Difference:
    """How far apart two images are.

    Attributes
    ----------
    max_levels : the largest difference of one channel of one pixel, in 8-bit levels (inf
        where one image holds a non-finite value the other does not).
    rms_levels : the root mean square of the differences of all channels and pixels.
    over : how many pixels differ by more than ``threshold`` in some channel.
    pixels : how many pixels the images have.
    threshold : the threshold, in 8-bit levels.
    channels : the channels compared.
    heat : (H, W, 3) uint8 the heat map (``heat_map``), or None when not asked for.
    """

    max_levels: float
    rms_levels: float
    over: int
    pixels: int
    threshold: float
    channels: tuple[str, ...]
    heat: np.ndarray | None

    def report(self) -> dict:
        """The JSON report (``heat`` left out; inf as the string "inf")."""
        def number(x: float) -> float | str:
            return x if np.isfinite(x) else "inf"

        return {"max_levels": number(self.max_levels), "rms_levels": number(self.rms_levels),
                "over": self.over, "pixels": self.pixels, "threshold": self.threshold,
                "channels": list(self.channels), "differ": self.max_levels > self.threshold}

    def line(self) -> str:
        """One line for people: ``max 3.00 levels, RMS 0.012, 5 of 4,096 pixels over 1``."""
        return (f"max {self.max_levels:.2f} levels, RMS {self.rms_levels:.3f}, {self.over:,} "
                f"of {self.pixels:,} pixels over {self.threshold:g}")


def compare_images(first: Path, second: Path, threshold: float, heat: bool = False,
                   available: int | None = None) -> Difference:
    """Compare two images of sRGB levels (PNG, TIFF, JPEG) or two EXRs, of one size
    (``Difference``; its heat map with ``heat``), band by band of rows.

    Raises
    ------
    InputError
        A file that cannot be read, images of different sizes, an EXR against another
        format (their levels measure different things: linear against sRGB-encoded
        values), no colour channel in common, or (read from the headers, before any pixel)
        a comparison that needs more memory than ``available`` bytes (None: unknown).
    """
    if (first.suffix.lower() == ".exr") != (second.suffix.lower() == ".exr"):
        raise InputError(f"{first}, {second}: an EXR (linear values) against sRGB levels: "
                         "compare an EXR with an EXR")
    with open_levels(first) as a, open_levels(second) as b:
        if (a.width, a.height) != (b.width, b.height):
            raise InputError(f"{first}, {second}: sizes differ ({a.width}x{a.height} and "
                             f"{b.width}x{b.height})")
        channels = tuple(c for c in a.channels if c in b.channels)
        if not channels:
            raise InputError(f"{first}, {second}: no colour channel in common")
        size = f"{a.width}x{a.height} pixels"
        check_fits(f"{first}, {second}", BAND_BYTES + a.decoder_bytes + b.decoder_bytes
                   + heat * BYTES_PER_HEAT_PIXEL * a.width * a.height,
                   f"{size} with a heat map" if heat else f"{size} in bands", available)
        return _compared(a, b, channels, threshold, heat)


def _compared(a: LevelsImage, b: LevelsImage, channels: tuple[str, ...], threshold: float,
              heat: bool) -> Difference:
    """``compare_images`` of the open images ``a`` and ``b`` of one size."""
    take_a = [a.channels.index(c) for c in channels]
    take_b = [b.channels.index(c) for c in channels]
    out = np.zeros((a.height, a.width, 3), dtype=np.uint8) if heat else None
    largest, squares, over = 0.0, 0.0, 0
    rows = max(1, BAND_PIXELS // max(a.width, 1))
    for top in range(0, a.height, rows):
        bottom = min(top + rows, a.height)
        per_pixel, band_squares = _band_difference(a.levels(top, bottom)[..., take_a],
                                                   b.levels(top, bottom)[..., take_b])
        largest = max(largest, float(per_pixel.max(initial=0.0)))
        squares += band_squares
        over += int((per_pixel > threshold).sum())
        if out is not None:
            out[top:bottom] = heat_map(per_pixel, threshold)
    values = a.width * a.height * len(channels)
    with np.errstate(over="ignore", invalid="ignore"):
        rms = float(np.sqrt(squares / values)) if values else 0.0
    return Difference(max_levels=largest, rms_levels=rms, over=over,
                      pixels=a.width * a.height, threshold=threshold, channels=channels,
                      heat=out)


def _band_difference(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, float]:
    """The largest difference of each pixel's channels (h, W) of two bands of levels
    (h, W, C), and the sum of the squares of all the differences: 0 where both hold the
    same infinity, inf where one holds a non-finite value the other does not."""
    with np.errstate(invalid="ignore"):
        diff = np.abs(a - b)
    diff[a == b] = 0.0  # the same infinity in both
    diff[np.isnan(diff)] = np.inf
    with np.errstate(over="ignore", invalid="ignore"):
        squares = float(np.sum(diff * diff))
    return diff.max(axis=2), squares


def heat_map(per_pixel: np.ndarray, threshold: float) -> np.ndarray:
    """(H, W, 3) uint8 of a difference (H, W) in levels: black where the images agree, red
    rising to full at ``threshold`` (at least one level), then yellow rising to full at
    twice it: the pixels over the threshold show yellow."""
    scale = max(threshold, 1.0)
    ratio = np.nan_to_num(per_pixel / scale, posinf=2.0)
    out = np.zeros((*per_pixel.shape, 3), dtype=np.uint8)
    out[..., 0] = np.rint(np.clip(ratio, 0.0, 1.0) * 255)
    out[..., 1] = np.rint(np.clip(ratio - 1.0, 0.0, 1.0) * 255)
    return out


def check_heat_map(heat: Path, images: tuple[Path, ...]) -> None:
    """Refuse a heat map path that is not a .png, that names one of the ``images`` compared
    (the same file through a link, or the same absolute path), or that cannot be written
    (``check_output_path``): before anything is read."""
    if heat.suffix.lower() != ".png":
        raise InputError(f"{heat}: the heat map is a .png")
    for image in images:
        if _same_file(heat, image):
            raise InputError(f"{heat}: the heat map would overwrite the image compared, "
                             f"{image}")
    check_output_path(heat)


def _same_file(path: Path, other: Path) -> bool:
    """Whether ``path`` and ``other`` name one file (or, when either is missing, one
    absolute path)."""
    try:
        return os.path.samefile(path, other)
    except (OSError, ValueError):
        return os.path.abspath(path) == os.path.abspath(other)


def finite_threshold(ctx: click.Context, param: click.Parameter, value: float) -> float:
    """``--threshold``'s value, refused unless finite (its ``FloatRange`` refuses NaN and
    negative numbers): every difference would be within ``inf``; ``-0`` is 0 (as the
    reports show it)."""
    if not math.isfinite(value):
        raise click.BadParameter(f"expected a finite number >= 0, got {value}", ctx, param)
    return abs(value)


@dataclass(frozen=True)
class PairResult:
    """The outcome of one relative path.

    Attributes
    ----------
    path : the relative path, with ``/`` between folders.
    status : one of ``STATUSES``.
    difference : the comparison, when both images were compared.
    message : why the pair could not be compared (``error``), else "".
    """

    path: str
    status: str
    difference: Difference | None = None
    message: str = ""

    @property
    def failed(self) -> bool:
        """Whether the pair fails the run (exit 1)."""
        return self.status in FAILING

    def report(self) -> dict:
        """The pair's JSON report: its path and status, the comparison's figures
        (``Difference.report``) or the error's message."""
        out: dict = {"path": self.path, "status": self.status}
        if self.difference is not None:
            out.update(self.difference.report())
        if self.message:
            out["error"] = self.message
        return out

    def line(self) -> str:
        """One line for people: ``fail     a/b.png: max 3.00 levels, ...``."""
        detail = {"missing": "in REFERENCE_DIR only", "extra": "in NEW_DIR only",
                  "error": self.message}.get(self.status)
        if detail is None:
            detail = self.difference.line() if self.difference is not None else ""
        return f"{self.status:<8} {self.path}: {detail}"


def check_folders(reference: Path, new: Path, report: Path | None) -> None:
    """Refuse anything but two folders, and a report folder that overlaps either (its
    images would land among those compared) or that cannot be made: before anything is
    read or written."""
    for path in (reference, new):
        if not path.is_dir():
            raise InputError(f"{path}: not a folder (compare two images or two folders)")
    if report is None:
        return
    if report.exists() and not report.is_dir():
        raise InputError(f"{report}: the report is a folder, and this is a file")
    target = report.resolve()
    for path in (reference, new):
        folder = path.resolve()
        if target.is_relative_to(folder) or folder.is_relative_to(target):
            raise InputError(f"{report}: the report folder overlaps the folder compared "
                             f"{path}")
    check_writable_file(report / "index.html", "report")


def images_in(folder: Path) -> set[str]:
    """The relative paths (``/`` between folders) of the images under ``folder``: the
    files with a supported suffix, in any case (``SUPPORTED_OUTPUT_SUFFIXES``)."""
    found = set()
    for top, _, names in os.walk(folder):
        for name in names:
            if os.path.splitext(name)[1].lower() in SUPPORTED_OUTPUT_SUFFIXES:
                found.add(Path(top, name).relative_to(folder).as_posix())
    return found


def compare_folders(reference: Path, new: Path, threshold: float,
                    report: Path | None = None) -> list[PairResult]:
    """Compare the images of ``reference`` and ``new`` paired by relative path, in the
    order of their paths; with ``report``, write each pair's pictures there as it goes
    (``write_pictures``) and ``index.html`` at the end.

    Raises
    ------
    InputError
        No image in ``reference`` (nothing to check against), or a report that cannot be
        written.
    """
    ours, theirs = images_in(reference), images_in(new)
    if not ours:
        raise InputError(f"{reference}: no image in the reference folder (supported: "
                         f"{', '.join(SUPPORTED_OUTPUT_SUFFIXES)})")
    results, pictures = [], {}
    for index, path in enumerate(sorted(ours | theirs), start=1):
        result = (compare_pair(reference / path, new / path, path, threshold,
                               report is not None) if path in ours and path in theirs
                  else PairResult(path, "missing" if path in ours else "extra"))
        if report is not None:
            heat = result.difference.heat if result.difference is not None else None
            pictures[path] = write_pictures(report, index,
                                            reference / path if path in ours else None,
                                            new / path if path in theirs else None, heat)
            if heat is not None:  # written: not held for the whole run
                result = replace(result, difference=replace(result.difference, heat=None))
        results.append(result)
    if report is not None:
        write_page(report / "index.html",
                   report_html(results, pictures, summary_line(results), threshold))
    return results


def compare_pair(reference: Path, new: Path, path: str, threshold: float,
                 heat: bool) -> PairResult:
    """The outcome of the relative ``path``, the images ``reference`` and ``new`` (its heat
    map with ``heat``): ``error`` with the reason when they cannot be compared."""
    try:
        difference = compare_images(reference, new, threshold, heat, memory_available())
    except InputError as exc:
        return PairResult(path, "error", message=str(exc))
    return PairResult(path, "fail" if difference.max_levels > threshold else "pass",
                      difference)


def totals(results: list[PairResult]) -> dict:
    """The run's counts: of pairs, of each status, and of the failures."""
    counts = Counter(r.status for r in results)
    return {"images": len(results), **{s: counts[s] for s in STATUSES},
            "failed": sum(r.failed for r in results)}


def summary_line(results: list[PairResult]) -> str:
    """The last line for people: ``2 of 5 failed (1 fail, 1 missing, 1 extra, 2 pass)``."""
    counts = totals(results)
    parts = ", ".join(f"{counts[s]} {s}" for s in STATUSES if counts[s])
    return f"{counts['failed']} of {counts['images']} failed ({parts})"


@click.command(short_help="Compare two images, or two folders of images, in levels.")
@click.argument("first", metavar="A", type=click.Path(path_type=Path, dir_okay=True))
@click.argument("second", metavar="B", type=click.Path(path_type=Path, dir_okay=True))
@click.option("--threshold", type=FloatRange(min=0.0), callback=finite_threshold, default=1.0,
              show_default=True, metavar="LEVELS",
              help="Exit 1 when some channel of some pixel differs by more than this many "
                   "8-bit levels (a finite number >= 0).")
@click.option("-o", "--output", "heat", type=click.Path(path_type=Path, dir_okay=True),
              help="Write a heat map of the difference (.png, not A or B): red up to the "
                   "threshold, yellow beyond. Two images only.")
@click.option("--report", type=click.Path(path_type=Path, file_okay=True), metavar="DIR",
              help="Two folders only: write an HTML report into DIR (index.html, and the "
                   "images and heat maps as PNGs), the failures first. DIR must not "
                   "overlap A or B.")
@click.option("--json", "as_json", is_flag=True, help="Print a JSON report on stdout.")
def compare(first: Path, second: Path, threshold: float, heat: Path | None,
            report: Path | None, as_json: bool) -> int:
    """Compare images A and B of one size (PNG, TIFF or JPEG, or two EXRs): the largest and
    the RMS difference of their colour channels in 8-bit levels (stored sRGB levels, an
    EXR's linear values times 255) and how many pixels differ by more than the threshold.
    Exit 0 when none does, 1 when some do, 2 on an error.

    With A and B two folders (REFERENCE_DIR, NEW_DIR): their images (by suffix, in subfolders
    too) paired by relative path, one line each and a total (--json: a list of reports
    and the totals). A pair fails when its images differ by more than the threshold,
    when the image is in REFERENCE_DIR only (missing) or when the two cannot be compared
    (error: sizes differ, unreadable); one in NEW_DIR only (extra) is reported and does
    not fail. Exit 0 when none fails, 1 when some do, 2 on an error."""
    if first.is_dir() or second.is_dir():
        return _compare_folders(first, second, threshold, heat, report, as_json)
    if report is not None:
        raise InputError(f"{report}: --report is for two folders (-o writes the heat map "
                         "of two images)")
    if heat is not None:
        check_heat_map(heat, (first, second))
    difference = compare_images(first, second, threshold, heat is not None,
                                memory_available())
    if heat is not None:
        write_image(heat, difference.heat, None, None)
    if as_json:
        click.echo(json.dumps(difference.report()))
    else:
        click.echo(difference.line())
    return 1 if difference.max_levels > threshold else 0


def _compare_folders(reference: Path, new: Path, threshold: float, heat: Path | None,
                     report: Path | None, as_json: bool) -> int:
    """The folder mode of ``compare``: its refusals, its lines or JSON, its exit status."""
    if heat is not None:
        raise InputError(f"{heat}: -o is for two images (--report DIR writes the heat maps "
                         "of two folders)")
    check_folders(reference, new, report)
    results = compare_folders(reference, new, threshold, report)
    if as_json:
        click.echo(json.dumps({"images": [r.report() for r in results],
                               "totals": totals(results)}))
    else:
        for result in results:
            click.echo(result.line())
        click.echo(summary_line(results))
    return 1 if any(r.failed for r in results) else 0

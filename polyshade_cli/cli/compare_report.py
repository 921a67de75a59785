"""The HTML report of ``polyshade compare REFERENCE_DIR NEW_DIR --report DIR``, as Blender's
render tests write theirs: ``index.html``, a self-contained page with a section per pair,
the failures first, each with its figures and its reference, new image and heat map side by
side, written as PNGs into ``DIR/images`` and linked relatively. The page reads the same
without JavaScript; its one inline script (``PAGE_SCRIPT``) only records, once loaded, what
the browser shows, for a headless browser's test to read from the DOM."""

from __future__ import annotations

import html
from pathlib import Path
from typing import Protocol
from urllib.parse import quote

import numpy as np

from polyshade_cli.cli.guards import check_fits, memory_available
from polyshade_cli.errors import InputError
from polyshade_cli.io.color import srgb8
from polyshade_cli.io.image import make_folder, open_levels, write_image

STATUSES = ("fail", "missing", "error", "extra", "pass")
"""A pair's statuses, in the report's order: the failures first."""

FAILING = frozenset({"fail", "missing", "error"})
"""The statuses that fail a run."""

BAND_PIXELS = 1 << 18
"""Pixels converted for the report at a time, in bands of whole rows."""

BAND_BYTES = 64 * BAND_PIXELS
"""Peak memory of a band (its float64 levels and their RGB, with a margin)."""


class ReportedPair(Protocol):
    """What the report shows of a pair (``compare.PairResult`` has it)."""

    path: str
    status: str

    def line(self) -> str:
        """``status path: figures``."""
        ...


def display_pixels(path: Path) -> np.ndarray:
    """The image at ``path`` as a browser shows it: (H, W, 3 or 4) uint8 sRGB levels (an
    EXR's linear values encoded, its colour unpremultiplied; a missing R, G or B black),
    read in bands of rows.

    Raises
    ------
    InputError
        A file that cannot be read, or one too large for the memory available.
    """
    with open_levels(path) as image:
        alpha = "A" in image.channels
        size = image.width * image.height
        check_fits(str(path), BAND_BYTES + image.decoder_bytes + (3 + alpha) * size,
                   f"{image.width}x{image.height} pixels for the report", memory_available())
        out = np.zeros((image.height, image.width, 3 + alpha), dtype=np.uint8)
        rows = max(1, BAND_PIXELS // max(image.width, 1))
        for top in range(0, image.height, rows):
            bottom = min(top + rows, image.height)
            out[top:bottom] = _displayed(image.levels(top, bottom), image.channels,
                                         path.suffix.lower() == ".exr")
        return out


def _displayed(levels: np.ndarray, channels: tuple[str, ...], linear: bool) -> np.ndarray:
    """A band of levels (h, W, C) of ``channels`` as uint8 RGB, or RGBA with A."""
    alpha = levels[..., channels.index("A")] if "A" in channels else None
    rgb = np.zeros((*levels.shape[:2], 3))
    for k, name in enumerate("RGB"):
        if name in channels:
            rgb[..., k] = levels[..., channels.index(name)]
    if linear:
        if alpha is not None:
            with np.errstate(divide="ignore", invalid="ignore"):
                rgb = np.where(alpha[..., None] > 0, rgb / (alpha[..., None] / 255.0), 0.0)
        rgb = srgb8(np.nan_to_num(rgb / 255.0).astype(np.float32)).astype(np.float64)
    parts = [rgb] if alpha is None else [rgb, alpha[..., None]]
    return np.rint(np.clip(np.nan_to_num(np.concatenate(parts, axis=2)), 0, 255)
                   ).astype(np.uint8)


def write_pictures(report: Path, index: int, reference: Path | None, new: Path | None,
                   heat: np.ndarray | None) -> dict[str, str]:
    """Write the pair's reference, new image and heat map (those it has, None where it has
    not, and that can be read) as PNGs into ``report/images``; their links relative to
    ``report``, by role."""
    pictures = {"reference": reference and _readable(reference),
                "new": new and _readable(new), "heat": heat}
    links = {}
    for role, pixels in pictures.items():
        if pixels is not None:
            links[role] = f"images/{index:04d}-{role}.png"
            write_image(report / links[role], pixels, None, None)
    return links


def _readable(path: Path) -> np.ndarray | None:
    """``display_pixels`` of ``path``, or None where it cannot be read (its pair says
    why)."""
    try:
        return display_pixels(path)
    except InputError:
        return None


PAGE_STYLE = """
body { font-family: sans-serif; margin: 1em; background: #fafafa; color: #222; }
section { border-top: 1px solid #ccc; padding: 0.5em 0; }
h2 { font-size: 1.1em; margin: 0.3em 0; font-family: monospace; }
.status { display: inline-block; min-width: 5em; padding: 0 0.3em; color: #fff; }
.fail .status, .missing .status, .error .status { background: #c0392b; }
.extra .status { background: #b9770e; }
.pass .status { background: #1e8449; }
.row { display: flex; gap: 0.5em; flex-wrap: wrap; }
figure { margin: 0; }
img { width: 30vw; max-width: 640px; height: auto; image-rendering: pixelated;
      border: 1px solid #999; }
"""


PAGE_SCRIPT = """
addEventListener("load", function () {
  var images = Array.prototype.slice.call(document.images);
  var sections = Array.prototype.slice.call(document.querySelectorAll("section.pair"));
  sections.sort(function (a, b) {
    return a.getBoundingClientRect().top - b.getBoundingClientRect().top;
  });
  var body = document.body.dataset;
  body.imagesTotal = images.length;
  body.imagesLoaded = images.filter(function (img) {
    return img.complete && img.naturalWidth > 0;
  }).length;
  body.shownOrder = sections.map(function (s) { return s.dataset.status; }).join(" ");
});
"""
"""Sets, once the page has loaded, ``data-images-total``, ``data-images-loaded`` (those
complete and of a width) and ``data-shown-order`` (the pairs' statuses from the top of the
page down, as laid out) on ``<body>``."""


def report_html(results: list[ReportedPair], pictures: dict[str, dict[str, str]],
                summary: str, threshold: float) -> str:
    """The report's page: the ``summary``, then a section per pair, the failures first (in
    the order of ``STATUSES``, then of the paths), each with its figures and its
    ``pictures`` (links by role, by path)."""
    ordered = sorted(results, key=lambda r: (STATUSES.index(r.status), r.path))
    sections = "\n".join(_section(r, pictures.get(r.path, {})) for r in ordered)
    title = html.escape(f"polyshade compare: {summary}")
    return (f"<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f"<title>{title}</title>\n<style>{PAGE_STYLE}</style>\n"
            f"<script>{PAGE_SCRIPT}</script>\n</head>\n<body>\n"
            f"<h1>{title}</h1>\n<p>Threshold {threshold:g} levels; the failures first.</p>\n"
            f"{sections}\n</body>\n</html>\n")


def _section(result: ReportedPair, links: dict[str, str]) -> str:
    """One pair's section: its status and path, its figures, its pictures side by side."""
    name = html.escape(result.path)
    figures = html.escape(result.line().split(": ", 1)[1])
    images = "".join(
        f'<figure><a href="{src}"><img src="{src}" alt="{role} of {name}"></a>'
        f"<figcaption>{role}</figcaption></figure>"
        for role, src in ((role, html.escape(quote(link))) for role, link in links.items()))
    return (f'<section class="pair {result.status}" data-status="{result.status}">\n'
            f'<h2><span class="status">{result.status}</span> {name}</h2>\n'
            f'<p class="figures">{figures}</p>\n<div class="row">{images}</div>\n</section>')


def write_page(path: Path, page: str) -> None:
    """Write the report's page (and its folder, where no picture made it)."""
    make_folder(path, "report")
    try:
        path.write_text(page, encoding="utf-8")
    except OSError as error:
        raise InputError(f"{path}: cannot write report: {error.strerror}") from None

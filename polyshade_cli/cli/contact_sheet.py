"""``--contact-sheet FILE.png`` (``render``, ``batch``): one grid of a run's images, each as
a thumbnail of at most ``THUMBNAIL`` pixels on its longer side with its caption (model,
shading, view) under it, written after the images.

The images are named while the run goes and read back one at a time when the sheet is
composed, in bands of rows (``io.image.open_levels``) averaged into their thumbnails: the
memory is the sheet's, not the run's images'.

Captions are drawn with the tiny bitmap font below (capitals, digits, ``- _ . ,`` and
space; lower case shown as capitals, anything else as ``?``) rather than OpenImageIO's
``render_text``: that one draws with whatever TrueType font the machine has, through its
FreeType, so that one run would make different bytes on different machines (or none
where no font is installed), and the sheet is byte-reproducible.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np

from polyshade_cli.cli.depfile import file_identity
from polyshade_cli.cli.guards import file_above_a_file
from polyshade_cli.cli.plan import PlannedImage
from polyshade_cli.errors import InputError
from polyshade_cli.io.color import srgb_decode, srgb_encode
from polyshade_cli.io.image import check_writable_file, open_levels, write_image

THUMBNAIL = 256
"""The longest side of a thumbnail, in pixels (a smaller image keeps its size)."""

SCALE = 2
"""Sheet pixels per font pixel."""

GAP = 8
"""Pixels around and between the cells."""

BACKGROUND = 40
"""The sheet's grey level (sRGB), under transparent pixels too."""

INK = 235
"""The captions' grey level (sRGB)."""

LINE = 6 * SCALE
"""The height of a caption line: 5 rows of glyph and one of space."""

ADVANCE = 4 * SCALE
"""The width of a character: 3 columns of glyph and one of space."""

FONT = {
    "A": ".#. #.# ### #.# #.#", "B": "##. #.# ##. #.# ##.", "C": ".## #.. #.. #.. .##",
    "D": "##. #.# #.# #.# ##.", "E": "### #.. ##. #.. ###", "F": "### #.. ##. #.. #..",
    "G": ".## #.. #.# #.# .##", "H": "#.# #.# ### #.# #.#", "I": "### .#. .#. .#. ###",
    "J": "..# ..# ..# #.# .#.", "K": "#.# #.# ##. #.# #.#", "L": "#.. #.. #.. #.. ###",
    "M": "#.# ### ### #.# #.#", "N": "##. #.# #.# #.# #.#", "O": ".#. #.# #.# #.# .#.",
    "P": "##. #.# ##. #.. #..", "Q": ".#. #.# #.# ##. .##", "R": "##. #.# ##. #.# #.#",
    "S": ".## #.. .#. ..# ##.", "T": "### .#. .#. .#. .#.", "U": "#.# #.# #.# #.# ###",
    "V": "#.# #.# #.# #.# .#.", "W": "#.# #.# ### ### #.#", "X": "#.# #.# .#. #.# #.#",
    "Y": "#.# #.# .#. .#. .#.", "Z": "### ..# .#. #.. ###", "0": "### #.# #.# #.# ###",
    "1": ".#. ##. .#. .#. ###", "2": "##. ..# .#. #.. ###", "3": "##. ..# .#. ..# ##.",
    "4": "#.# #.# ### ..# ..#", "5": "### #.. ##. ..# ##.", "6": ".## #.. ### #.# ###",
    "7": "### ..# .#. .#. .#.", "8": "### #.# ### #.# ###", "9": "### #.# ### ..# ##.",
    "-": "... ... ### ... ...", "_": "... ... ... ... ###", ".": "... ... ... ... .#.",
    ",": "... ... ... .#. #..", " ": "... ... ... ... ...", "?": "##. ..# .#. ... .#.",
}
"""Each glyph's 5 rows of 3 columns, top to bottom, separated by spaces (``#`` ink)."""


class Cell(NamedTuple):
    """One image of the sheet: its file and its caption's lines."""

    path: str
    lines: tuple[str, ...]


def cell_of(image: PlannedImage) -> Cell:
    """The cell of a planned image: its output, captioned with its model (the input's
    file name without extension) and its shading and view."""
    return Cell(image.output, (Path(image.source).stem, f"{image.shading} view {image.view}"))


def check_contact_sheet(sheet: Path, written: Sequence[str], read: Sequence[str]) -> None:
    """Refuse, before anything renders, a ``--contact-sheet`` that is not a ``.png``, that
    cannot be written, that is one of the files the run writes (``written``) or reads
    (``read``), compared by identity (``file_identity``), or that would be a file where
    one of them needs a folder, or under one of them."""
    name = f"--contact-sheet {sheet}"
    if sheet.suffix.lower() != ".png":
        raise InputError(f"{name}: a contact sheet is a .png file")
    try:
        check_writable_file(sheet, "contact sheet")
    except InputError as error:
        raise InputError(f"--contact-sheet {error}") from None
    same = file_identity(sheet)
    for files, what in ((written, "a file the run writes"), (read, "a file the run reads")):
        if any(file_identity(path) == same for path in files):
            raise InputError(f"{name}: is also {what}")
    files = {os.path.abspath(p): p for p in written}
    ours = os.path.abspath(sheet)
    clash = file_above_a_file({*files, ours})
    if clash is not None and ours in clash:
        other = files[clash[1] if clash[0] == ours else clash[0]]
        raise InputError(f"{name}: would be both a file and a folder of {other}"
                         if clash[0] == ours else f"{name}: would lie under the file {other}")


def write_contact_sheet(sheet: Path, cells: Sequence[Cell], compression: int) -> None:
    """Compose the sheet of ``cells`` (a grid of about as many columns as rows, in their
    order) and write it atomically as a PNG at zlib level ``compression``."""
    sizes = [thumbnail_size(*image_size(Path(cell.path))) for cell in cells]
    cell_w = max([w for w, _ in sizes] + [1])
    cell_h = max([h for _, h in sizes] + [1])
    lines = max([len(cell.lines) for cell in cells] + [0])
    columns = max(1, int(np.ceil(np.sqrt(len(cells)))))
    rows = max(1, -(-len(cells) // columns))
    step_x, step_y = cell_w + GAP, cell_h + lines * LINE + 2 * GAP
    pixels = np.full((GAP + rows * step_y, GAP + columns * step_x, 3), BACKGROUND, np.uint8)
    for k, (cell, (w, h)) in enumerate(zip(cells, sizes, strict=True)):
        left, top = GAP + k % columns * step_x, GAP + k // columns * step_y
        x, y = left + (cell_w - w) // 2, top + (cell_h - h) // 2
        pixels[y:y + h, x:x + w] = thumbnail(Path(cell.path), w, h)
        for n, line in enumerate(cell.lines):
            draw_text(pixels, fitted(line, cell_w), left, top + cell_h + GAP + n * LINE)
    write_image(sheet, pixels, None, None, compression=compression)


def image_size(path: Path) -> tuple[int, int]:
    """The width and height of the image at ``path`` (its header only)."""
    with open_levels(path) as image:
        return image.width, image.height


def thumbnail_size(width: int, height: int) -> tuple[int, int]:
    """The thumbnail's size of an image: at most ``THUMBNAIL`` on its longer side, its
    aspect kept, never larger than the image, at least one pixel."""
    scale = min(1.0, THUMBNAIL / max(width, height))
    return max(1, round(width * scale)), max(1, round(height * scale))


def thumbnail(path: Path, width: int, height: int) -> np.ndarray:
    """The image at ``path`` as ``width`` x ``height`` sRGB levels (uint8 RGB), over the
    sheet's background: each thumbnail pixel the mean of the image's pixels whose top-left
    corners fall in it, read in bands of rows."""
    with open_levels(path) as image:
        src_w, src_h = image.width, image.height
        col_bins = np.arange(src_w) * width // src_w
        starts = np.searchsorted(col_bins, np.arange(width))
        sums = np.zeros((height, width, 3))
        band = max(1, (1 << 20) // src_w)
        for top in range(0, src_h, band):
            bottom = min(top + band, src_h)
            shown = displayed(image.levels(top, bottom), image.channels,
                              path.suffix.lower() == ".exr")
            np.add.at(sums, np.arange(top, bottom) * height // src_h,
                      np.add.reduceat(shown, starts, axis=1))
    counts = (np.bincount(np.arange(src_h) * height // src_h, minlength=height)[:, None]
              * np.bincount(col_bins, minlength=width)[None, :])
    return np.rint(sums / counts[..., None]).astype(np.uint8)


def displayed(levels: np.ndarray, channels: tuple[str, ...], linear: bool) -> np.ndarray:
    """Rows of an image (``LevelsImage.levels``: 0-255, an EXR's linear and premultiplied)
    as the sRGB levels (h, W, 3) seen over the sheet's background: a grey image's one
    channel repeated, a missing channel 0, alpha composited."""
    rgb = np.stack([levels[..., channels.index(c)] if c in channels else
                    (levels[..., 0] if len(channels) <= 2 else np.zeros(levels.shape[:2]))
                    for c in "RGB"], axis=-1)
    alpha = levels[..., channels.index("A"), None] / 255.0 if "A" in channels else 1.0
    if linear:
        background = float(srgb_decode(np.float64(BACKGROUND / 255.0)))
        return srgb_encode(rgb / 255.0 + background * (1.0 - alpha)) * 255.0
    return rgb * alpha + BACKGROUND * (1.0 - alpha)


def fitted(text: str, width: int) -> str:
    """``text`` cut to the characters that fit in ``width`` pixels, ``..`` ending a cut
    one."""
    room = max(1, (width + SCALE) // ADVANCE)
    return text if len(text) <= room else text[:max(0, room - 2)] + ".."


def draw_text(pixels: np.ndarray, text: str, left: int, top: int) -> None:
    """Draw ``text`` in ``FONT`` (``SCALE`` times its size) into ``pixels`` from its
    top-left corner ``left``, ``top``; what falls outside is not drawn."""
    for k, char in enumerate(text.upper()):
        glyph = np.array([[c == "#" for c in row]
                          for row in FONT.get(char, FONT["?"]).split()])
        block = np.kron(glyph, np.ones((SCALE, SCALE), bool))
        x = left + k * ADVANCE
        region = pixels[top:top + block.shape[0], x:x + block.shape[1]]
        region[block[:region.shape[0], :region.shape[1]]] = INK

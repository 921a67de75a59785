"""``--contact-sheet FILE.png`` on ``render`` and ``batch`` (issue 28): one labelled grid
of a run's images, its cells the outputs' thumbnails, its captions drawn, refused before
anything renders when it cannot be written apart from the run's files, and the same bytes
for the same run."""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import write_obj
from inprocess import run_cli

from polyshade_cli import shapes
from polyshade_cli.cli.contact_sheet import BACKGROUND, GAP, LINE, draw_text
from polyshade_cli.io.color import srgb_encode
from polyshade_cli.io.image import read_levels

OUTPUTS = ["ball-flat-0.png", "ball-phong-0.png", "ball-flat-1.png", "ball-phong-1.png"]
"""The images of ``render_four``, in the plan's order (each view's shadings together)."""


@pytest.fixture
def ball(tmp_path) -> Path:
    v, f, n = shapes.icosphere(2)
    return write_obj(tmp_path / "ball.obj", v, f, n)


def render_four(folder: Path, *args: str):
    """2 shadings x 2 views of ``ball.obj`` at 512x384 (thumbnails of half that size)."""
    return run_cli("render", "ball.obj", "-o", "out/{model}-{shading}-{view}.png",
                   "--shading", "flat,phong", "--turntable", "2", "--resolution", "512,384",
                   "-q", *args, cwd=folder)


def cell_origin(k: int, columns: int, cell: tuple[int, int], lines: int) -> tuple[int, int]:
    """The top-left corner of cell ``k`` of a sheet of ``columns`` cells of ``cell`` (w, h)
    thumbnails with ``lines`` caption lines."""
    width, height = cell
    return (GAP + k % columns * (width + GAP),
            GAP + k // columns * (height + lines * LINE + 2 * GAP))


def test_four_images_make_a_two_by_two_sheet_of_their_thumbnails(ball):
    folder = ball.parent
    run = render_four(folder, "--contact-sheet", "sheet.png")
    assert run.returncode == 0, run.stderr
    sheet, channels = read_levels(folder / "sheet.png")
    assert channels == ("R", "G", "B")
    assert sheet.shape == (2 * (192 + 2 * LINE + 2 * GAP) + GAP, 2 * (256 + GAP) + GAP, 3)
    captions = []
    for k, name in enumerate(OUTPUTS):
        image, _ = read_levels(folder / "out" / name)
        half = image[:, :, :3].reshape(192, 2, 256, 2, 3).mean(axis=(1, 3))
        x, y = cell_origin(k, 2, (256, 192), 2)
        cell = sheet[y:y + 192, x:x + 256]
        centre = (slice(48, 144), slice(64, 192))
        assert np.abs(cell[centre] - half[centre]).max() <= 1.0, name
        assert half[centre].std() > 5  # the ball, not the background alone
        captions.append(sheet[y + 192:y + 192 + 2 * LINE + GAP, x:x + 256])
        assert (captions[-1] != BACKGROUND).any(axis=-1).sum() > 100, name
    assert not np.array_equal(captions[0], captions[1])  # flat, phong
    assert not np.array_equal(captions[0], captions[2])  # view 0, view 1


def test_a_caption_is_drawn_in_the_bitmap_font_and_cut_to_its_cell():
    pixels = np.full((12, 40, 3), BACKGROUND, np.uint8)
    draw_text(pixels, "a-1_.?", 0, 0)
    ink = (pixels != BACKGROUND).any(axis=-1)
    assert ink[:10, :6].any() and ink[:10, 8:14].any()  # "A" and "-"
    assert not ink[10:].any()  # 5 rows of 2 pixels
    draw_text(pixels, "toolongforthisbox", 30, 0)  # clipped, no error


def test_the_same_run_makes_the_same_bytes(ball):
    folder = ball.parent
    for name in ("one.png", "two.png"):
        assert render_four(folder, "--contact-sheet", name).returncode == 0
    assert (folder / "one.png").read_bytes() == (folder / "two.png").read_bytes()


@pytest.mark.parametrize("sheet, message", [
    ("sheet.jpg", "--contact-sheet sheet.jpg: a contact sheet is a .png file"),
    ("out/ball-flat-1.png", "--contact-sheet out/ball-flat-1.png: is also a file the run "
                            "writes"),
    ("out/ball-flat-0.png/s.png", "--contact-sheet out/ball-flat-0.png/s.png: would lie "
                                  "under the file out/ball-flat-0.png"),
    ("ball.png", "--contact-sheet ball.png: is also a file the run writes"),
])
def test_a_sheet_colliding_with_the_run_is_refused_before_anything_renders(ball, sheet,
                                                                            message):
    folder = ball.parent
    args = ("--depfile", "ball.png") if sheet == "ball.png" else ()
    run = render_four(folder, "--contact-sheet", sheet, *args)
    assert run.returncode == 2
    assert run.stderr == f"polyshade: error: {message}\n"
    assert not (folder / "out").exists()


def test_a_sheet_that_is_the_input_or_above_an_output_is_refused(ball):
    folder = ball.parent
    (folder / "ball.png").symlink_to("ball.obj")
    run = render_four(folder, "--contact-sheet", "ball.png")
    assert (run.returncode, run.stderr) == (2, "polyshade: error: --contact-sheet ball.png: "
                                               "is also a file the run reads\n")
    run = run_cli("render", "ball.obj", "-o", "out/a.png/b.png", "--contact-sheet",
                  "out/a.png", cwd=folder)
    assert (run.returncode, run.stderr) == (2, "polyshade: error: --contact-sheet out/a.png: "
                                               "would be both a file and a folder of "
                                               "out/a.png/b.png\n")
    assert not (folder / "out").exists()


MANIFEST = """\
[defaults]
resolution = [64, 48]

[[job]]
input = "ball.obj"
output = "out/{model}-{shading}.png"
shading = ["flat", "phong"]

[[job]]
input = "ball.obj"
output = "out/ball.exr"
"""


@pytest.fixture
def manifest(ball) -> Path:
    path = ball.parent / "m.toml"
    path.write_text(MANIFEST)
    past = time.time_ns() - 10**10  # not "modified during the run" (record.RACY_S)
    for file in (ball, path):
        os.utime(file, ns=(past, past))
    return path


def test_a_batch_sheet_holds_the_images_skipped_as_up_to_date_too(manifest):
    folder = manifest.parent
    first = run_cli("batch", str(manifest), "--contact-sheet", str(folder / "a.png"), "-q")
    assert first.returncode == 0, first.stderr
    again = run_cli("batch", str(manifest), "--contact-sheet", str(folder / "b.png"),
                    "--json")
    assert again.returncode == 0, again.stderr
    assert '"images": 0' in again.stdout and '"skipped": 3' in again.stdout
    assert (folder / "a.png").read_bytes() == (folder / "b.png").read_bytes()
    sheet, _ = read_levels(folder / "a.png")
    assert sheet.shape == (2 * (48 + 2 * LINE + 2 * GAP) + GAP, 2 * (64 + GAP) + GAP, 3)
    exr, _ = read_levels(folder / "out" / "ball.exr")  # linear: shown as sRGB levels
    x, y = cell_origin(2, 2, (64, 48), 2)  # the third cell, at the image's own size
    centre = (slice(18, 30), slice(26, 38))
    assert (exr[centre][..., 3] == 255).all()
    shown = np.rint(srgb_encode(exr[centre][..., :3] / 255) * 255)
    assert np.abs(sheet[y:y + 48, x:x + 64][centre] - shown).max() <= 1


@pytest.mark.parametrize("sheet, message", [
    ("m.png", "is also a file the run reads"),
    ("out/ball-phong.png", "is also a file the run writes"),
    ("sheet.exr", "a contact sheet is a .png file"),
])
def test_a_batch_sheet_colliding_with_the_manifest_is_refused(manifest, sheet, message):
    folder = manifest.parent
    (folder / "m.png").symlink_to("m.toml")
    run = run_cli("batch", str(manifest), "--contact-sheet", str(folder / sheet))
    assert run.returncode == 2
    assert run.stderr == f"polyshade: error: --contact-sheet {folder / sheet}: {message}\n"
    assert not (folder / "out").exists()

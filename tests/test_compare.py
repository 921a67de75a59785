"""``polyshade compare``: the difference of two images in 8-bit levels, its exit status, the
heat map and the refusals."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st
from inprocess import run_cli

from polyshade_cli import shapes
from polyshade_cli.io.image import write_image


def write_png(path, pixels: np.ndarray):
    """Write encoded PNG pixels (H, W, C) uint8 or uint16."""
    write_image(path, pixels, None, None)
    return path


def write_exr(path, rgba: np.ndarray):
    """Write a float32 RGBA EXR (no depth, no camera: OpenImageIO directly)."""
    spec = oiio.ImageSpec(rgba.shape[1], rgba.shape[0], 4, oiio.FLOAT)
    out = oiio.ImageOutput.create(str(path))
    out.open(str(path), spec)
    out.write_image(rgba.astype(np.float32))
    out.close()
    return path


def gradient(height=12, width=16, channels=3) -> np.ndarray:
    y, x = np.mgrid[0:height, 0:width]
    return np.stack([(x * 13 + y * 7 + 31 * c) % 256 for c in range(channels)],
                    axis=-1).astype(np.uint8)


def test_identical_images_exit_0_with_no_difference(tmp_path):
    a = write_png(tmp_path / "a.png", gradient())
    proc = run_cli("compare", str(a), str(a), "--json")
    assert proc.returncode == 0 and proc.stderr == ""
    assert json.loads(proc.stdout) == {"max_levels": 0.0, "rms_levels": 0.0, "over": 0,
                                       "pixels": 192, "threshold": 1.0,
                                       "channels": ["R", "G", "B"], "differ": False}


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), changed=st.integers(1, 20),
       threshold=st.sampled_from([0.0, 1.0, 2.5, 7.0]), bits=st.sampled_from([8, 16]))
def test_the_report_counts_exactly_the_changed_pixels(tmp_path_factory, seed, changed,
                                                      threshold, bits):
    """Pixels changed by known amounts: the maximum, the RMS over every channel of every
    pixel, the pixels over the threshold and the exit status are those amounts' (16-bit PNGs
    count 257 stored steps as one level)."""
    tmp = tmp_path_factory.mktemp("cmp")
    rng = np.random.default_rng(seed)
    base = gradient().astype(np.int64)
    flat = rng.choice(base.shape[0] * base.shape[1], changed, replace=False)
    delta = np.zeros_like(base)
    steps = rng.integers(-9, 10, (changed, 3))
    delta.reshape(-1, 3)[flat] = steps
    other = np.clip(base + delta, 0, 255)
    real = np.abs(other - base)  # what the clip left of each change, in levels
    scale, dtype = (1, np.uint8) if bits == 8 else (257, np.uint16)
    a = write_png(tmp / "a.png", (base * scale).astype(dtype))
    b = write_png(tmp / "b.png", (other * scale).astype(dtype))
    proc = run_cli("compare", str(a), str(b), "--threshold", str(threshold), "--json")
    report = json.loads(proc.stdout)
    assert report["max_levels"] == pytest.approx(real.max())
    assert report["rms_levels"] == pytest.approx(np.sqrt((real.astype(float) ** 2).mean()))
    assert report["over"] == int((real.max(axis=2) > threshold).sum())
    assert proc.returncode == (1 if real.max() > threshold else 0)


def test_the_heat_map_is_black_where_equal_red_to_the_threshold_yellow_beyond(tmp_path):
    base = gradient()
    other = base.copy()
    other[2, 3] = np.clip(other[2, 3].astype(int) + 1, 0, 255)  # 1 level: at the threshold
    other[5, 7, 0] = (int(other[5, 7, 0]) + 128) % 256  # far beyond
    a, b = write_png(tmp_path / "a.png", base), write_png(tmp_path / "b.png", other)
    heat = tmp_path / "out" / "heat.png"
    proc = run_cli("compare", str(a), str(b), "-o", str(heat))
    assert proc.returncode == 1
    rms = np.sqrt((3 * 1**2 + 128**2) / (192 * 3))  # three channels by 1, one by 128
    assert proc.stdout.strip() == f"max 128.00 levels, RMS {rms:.3f}, 1 of 192 pixels over 1"
    pixels = oiio.ImageBuf(str(heat)).get_pixels(oiio.UINT8)
    assert pixels[2, 3].tolist() == [255, 0, 0]
    assert pixels[5, 7].tolist() == [255, 255, 0]
    untouched = np.ones(base.shape[:2], dtype=bool)
    untouched[2, 3] = untouched[5, 7] = False
    assert (pixels[untouched] == 0).all()


def test_exr_levels_are_linear_values_times_255(tmp_path):
    rgba = np.zeros((4, 5, 4), dtype=np.float32)
    rgba[..., 3] = 1.0
    other = rgba.copy()
    other[1, 2, 1] = 3.0 / 255.0
    other[3, 4, 3] = 0.5  # alpha is compared too
    a, b = write_exr(tmp_path / "a.exr", rgba), write_exr(tmp_path / "b.exr", other)
    proc = run_cli("compare", str(a), str(b), "--json", "--threshold", "100")
    report = json.loads(proc.stdout)
    assert report["channels"] == ["R", "G", "B", "A"]
    assert report["max_levels"] == pytest.approx(127.5)
    assert report["over"] == 1 and report["differ"] and proc.returncode == 1
    assert run_cli("compare", str(a), str(b), "--threshold", "128").returncode == 0


@pytest.mark.parametrize("case, needle", [
    ("sizes", "sizes differ (16x12 and 17x12)"),
    ("formats", "an EXR (linear values) against sRGB levels: compare an EXR with an EXR"),
    ("missing", "no such file"),
    ("garbage", "cannot read image: Not a PNG file"),
    ("heat suffix", "the heat map is a .png"),
])
def test_bad_inputs_exit_2_with_one_line_and_no_heat_map(tmp_path, case, needle):
    a = write_png(tmp_path / "a.png", gradient())
    b = {"sizes": lambda: write_png(tmp_path / "b.png", gradient(width=17)),
         "formats": lambda: write_exr(tmp_path / "b.exr", np.zeros((12, 16, 4))),
         "missing": lambda: tmp_path / "none.png",
         "garbage": lambda: (tmp_path / "g.png").write_bytes(b"garbage") and tmp_path / "g.png",
         "heat suffix": lambda: a}[case]()
    heat = tmp_path / ("heat.exr" if case == "heat suffix" else "heat.png")
    proc = run_cli("compare", str(a), str(b), "-o", str(heat))
    assert proc.returncode == 2
    assert len(proc.stderr.splitlines()) == 1 and needle in proc.stderr
    assert not heat.exists()


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("make") is None, reason="needs make")
def test_the_readme_regression_check_passes_on_the_same_image_and_fails_on_another(tmp_path):
    """The README's Makefile of section 'Comparing images', run by make: it passes against a
    reference rendered the same way and fails, leaving the heat map, against one rendered
    with another method."""
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    makefile = readme.split("## Comparing images", 1)[1].split("```make\n", 1)[1]
    makefile = makefile.split("```", 1)[0].replace("polyshade ",
                                                    f"{sys.executable} -m polyshade_cli ")
    (tmp_path / "Makefile").write_text(makefile)
    v, f, _ = shapes.icosphere(3)
    (tmp_path / "meshes").mkdir()
    trimesh.Trimesh(v, f, process=False).export(tmp_path / "meshes" / "bunny.ply")
    (tmp_path / "reference").mkdir()

    def reference(*options: str) -> None:
        subprocess.run([sys.executable, "-m", "polyshade_cli", "render", "meshes/bunny.ply",
                        "-o", "reference/bunny.png", "--resolution", "320,240", "--quiet",
                        *options], cwd=tmp_path, check=True)

    def check() -> int:
        return subprocess.run(["make", "-s", "check"], cwd=tmp_path, capture_output=True,
                              timeout=120).returncode

    reference()
    assert check() == 0
    reference("--shading", "flat")
    assert check() != 0
    assert (tmp_path / "out" / "bunny-diff.png").is_file()

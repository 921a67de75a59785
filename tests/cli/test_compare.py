"""``polyshade compare``: the difference of two images in 8-bit levels, its exit status, the
heat map and the refusals."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from html.parser import HTMLParser

import numpy as np
import OpenImageIO as oiio
import pytest
import trimesh
from conftest import REPO, examples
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


@pytest.mark.parametrize("zero", ["-0", "-0.0", "-0e5"])
def test_a_threshold_of_minus_zero_is_zero(tmp_path, zero):
    """``--threshold -0`` is 0 in the line (``over 0``, not ``over -0``) and the report."""
    a = write_png(tmp_path / "a.png", gradient())
    line = run_cli("compare", str(a), str(a), "--threshold", zero)
    assert line.returncode == 0 and line.stdout.rstrip("\n").endswith(" pixels over 0")
    report = json.loads(run_cli("compare", str(a), str(a), "--threshold", zero,
                                "--json").stdout)
    assert report["threshold"] == 0 and str(report["threshold"]) == "0.0"


@settings(max_examples=examples(30), deadline=None)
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
def test_the_usage_regression_check_passes_on_the_same_image_and_fails_on_another(tmp_path):
    """docs/usage.md's Makefile of section 'Comparing images', run by make: it passes against a
    reference rendered the same way and fails, leaving the heat map, against one rendered
    with another method."""
    usage = (REPO / "docs" / "usage.md").read_text()
    makefile = usage.split("## Comparing images", 1)[1].split("```make\n", 1)[1]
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


def reference_difference(a_path, b_path, threshold):
    """What compare reported before it read in bands: the old whole-image computation in
    float64, on the pixels OpenImageIO's ImageBuf gives (max, RMS, over, per-pixel)."""
    def levels(path):
        buf = oiio.ImageBuf(str(path))
        spec = buf.spec()
        stored = spec.format.basetype in (oiio.UINT8, oiio.UINT16)
        pixels = buf.get_pixels(spec.format if stored else oiio.FLOAT)
        out = pixels.astype(np.float64)
        return out / 257.0 if pixels.dtype == np.uint16 else out if stored else out * 255.0

    a, b = levels(a_path), levels(b_path)
    with np.errstate(invalid="ignore"):
        diff = np.abs(a - b)
    diff[a == b] = 0.0
    diff[np.isnan(diff)] = np.inf
    per_pixel = diff.max(axis=2)
    with np.errstate(over="ignore", invalid="ignore"):
        rms = float(np.sqrt(np.mean(diff * diff)))
    return float(per_pixel.max()), rms, int((per_pixel > threshold).sum()), per_pixel


def write_tiled(path, pixels: np.ndarray, tile: int):
    """Write ``pixels`` (H, W, C) as a tiled image of ``tile`` x ``tile`` tiles."""
    fmt = {np.uint8: oiio.UINT8, np.uint16: oiio.UINT16}.get(pixels.dtype.type, oiio.FLOAT)
    spec = oiio.ImageSpec(pixels.shape[1], pixels.shape[0], pixels.shape[2], fmt)
    spec.tile_width = spec.tile_height = tile
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), spec), oiio.geterror()
    out.write_image(pixels)
    out.close()
    return path


@pytest.mark.parametrize("kind", ["png8", "png16 against png8", "tiled tiff", "exr",
                                  "tiled exr"])
def test_banded_comparison_reports_what_the_whole_image_one_did(tmp_path, monkeypatch, kind):
    """Bands of 5 rows (so that bands straddle the tiles of 16 rows, and the last is short):
    the maximum, the count over the threshold and the heat map are those of the whole-image
    computation exactly, the RMS to rounding; non-finite EXR values included."""
    import polyshade_cli.cli.compare as compare

    monkeypatch.setattr(compare, "BAND_PIXELS", 5 * 19)
    rng = np.random.default_rng(7)
    base = rng.integers(0, 256, (27, 19, 3)).astype(np.uint8)
    other = np.clip(base + rng.integers(-4, 5, base.shape), 0, 255).astype(np.uint8)
    if kind == "png8":
        a, b = write_png(tmp_path / "a.png", base), write_png(tmp_path / "b.png", other)
    elif kind == "png16 against png8":
        a = write_png(tmp_path / "a.png", base.astype(np.uint16) * 257 + 100)
        b = write_png(tmp_path / "b.png", other)
    elif kind == "tiled tiff":
        a, b = write_tiled(tmp_path / "a.tif", base, 16), write_png(tmp_path / "b.png", other)
    else:
        linear = np.concatenate([base / 255.0, np.ones((27, 19, 1))], axis=2)
        changed = np.concatenate([other / 255.0, np.ones((27, 19, 1))], axis=2)
        linear[3, 4, 0] = changed[3, 4, 0] = np.inf  # the same infinity: no difference
        changed[20, 1, 2] = np.nan
        linear = linear.astype(np.float32)
        a = (write_tiled(tmp_path / "a.exr", linear, 16) if kind == "tiled exr"
             else write_exr(tmp_path / "a.exr", linear))
        b = write_exr(tmp_path / "b.exr", changed)
    heat = tmp_path / "heat.png"
    proc = run_cli("compare", str(a), str(b), "--threshold", "2", "--json", "-o", str(heat))
    assert proc.stderr == ""
    report = json.loads(proc.stdout)
    largest, rms, over, per_pixel = reference_difference(a, b, 2.0)
    assert report["max_levels"] == (largest if np.isfinite(largest) else "inf")
    assert report["over"] == over > 0
    if np.isfinite(rms):
        assert report["rms_levels"] == pytest.approx(rms, rel=1e-12)
    else:
        assert report["rms_levels"] == "inf"
    from polyshade_cli.cli.compare import heat_map

    np.testing.assert_array_equal(oiio.ImageBuf(str(heat)).get_pixels(oiio.UINT8),
                                  heat_map(per_pixel, 2.0))


@pytest.mark.parametrize("value, needle", [
    ("nan", "nan is not in the range x>=0.0"),
    ("inf", "expected a finite number >= 0, got inf"),
    ("1e999", "expected a finite number >= 0, got inf"),
    ("-0.5", "-0.5 is not in the range x>=0.0"),
])
def test_a_threshold_that_is_not_a_finite_number_at_least_0_is_refused(tmp_path, value,
                                                                        needle):
    a = write_png(tmp_path / "a.png", gradient())
    b = write_png(tmp_path / "b.png", 255 - gradient())
    heat = tmp_path / "heat.png"
    proc = run_cli("compare", str(a), str(b), "--threshold", value, "-o", str(heat))
    assert proc.returncode == 2 and proc.stdout == ""
    assert len(proc.stderr.splitlines()) == 1 and "--threshold" in proc.stderr
    assert needle in proc.stderr
    assert not heat.exists()


@pytest.mark.parametrize("spelling", ["same", "other spelling", "symlink", "hard link"])
def test_a_heat_map_over_an_image_compared_is_refused_before_reading(tmp_path, spelling):
    a = write_png(tmp_path / "a.png", gradient())
    b = write_png(tmp_path / "b.png", 255 - gradient())
    before = b.read_bytes()
    heat = {"same": lambda: b, "other spelling": lambda: tmp_path / "sub" / ".." / "b.png",
            "symlink": lambda: (tmp_path / "l.png").symlink_to(b) or tmp_path / "l.png",
            "hard link": lambda: (tmp_path / "h.png").hardlink_to(b) or tmp_path / "h.png",
            }[spelling]()
    (tmp_path / "sub").mkdir()
    proc = run_cli("compare", str(a), str(b), "-o", str(heat))
    assert proc.returncode == 2 and proc.stdout == ""
    assert len(proc.stderr.splitlines()) == 1
    assert "the heat map would overwrite the image compared" in proc.stderr
    assert b.read_bytes() == before


@pytest.mark.parametrize("cut", [20, 60, 200])
def test_a_truncated_png_is_one_line_with_nothing_from_libpng(tmp_path, capfd, cut):
    """libpng prints its errors on file descriptor 2 besides reporting them to OpenImageIO
    (in the header at 20 and 60 bytes, in the pixels at 200): the file descriptor's output
    holds nothing, polyshade's line says what libpng said."""
    a = write_png(tmp_path / "a.png", np.random.default_rng(1).integers(
        0, 256, (12, 16, 3)).astype(np.uint8))
    cut_file = tmp_path / "cut.png"
    cut_file.write_bytes(a.read_bytes()[:cut])
    proc = run_cli("compare", str(a), str(cut_file))
    assert capfd.readouterr().err == ""
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == [proc.stderr.strip()]
    assert f"{cut_file}: cannot read image: " in proc.stderr
    assert "Read error: hit end of file" in proc.stderr


def png_header(path, width, height, interlaced=False):
    """A PNG of 8-bit RGB declaring ``width`` x ``height`` whose pixels stop short: its
    header opens, a read of its rows fails."""
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data)))

    path.write_bytes(b"\x89PNG\r\n\x1a\n"
                     + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0,
                                                  int(interlaced)))
                     + chunk(b"IDAT", zlib.compress(bytes(width * 3 + 1) * 4))
                     + chunk(b"IEND", b""))
    return path


@pytest.mark.parametrize("interlaced, heat, refused", [
    (False, False, False), (False, True, True), (True, False, True)])
def test_compare_is_refused_before_reading_when_it_would_not_fit(tmp_path, monkeypatch,
                                                                 interlaced, heat, refused):
    """With 10 MB left beyond a band's needs, two 2000x2000 images compare in bands (their
    rows fail to read: the header only is whole), while a heat map (12 MB) and two
    interlaced PNGs' whole-image buffers (12 MB each) are refused from the headers."""
    import polyshade_cli.cli.compare as compare
    from polyshade_cli.cli.compare import BAND_BYTES

    monkeypatch.setattr(compare, "memory_available", lambda: BAND_BYTES + 10**7)
    a = png_header(tmp_path / "a.png", 2000, 2000, interlaced)
    b = png_header(tmp_path / "b.png", 2000, 2000, interlaced)
    out = tmp_path / "heat.png"
    proc = run_cli("compare", str(a), str(b), *(["-o", str(out)] if heat else []))
    assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1
    if refused:
        assert "2000x2000 pixels" in proc.stderr and "GiB of memory" in proc.stderr
    else:
        assert "cannot read image" in proc.stderr
    assert not out.exists()


def folders_to_compare(tmp_path):
    """REFERENCE and NEW folders of one identical, one changed (one pixel by 128 levels, in a
    subfolder, its name needing escapes in HTML), one missing and one extra image."""
    reference, new = tmp_path / "reference", tmp_path / "new"
    base = gradient()
    changed = base.copy()
    changed[5, 7, 0] = (int(changed[5, 7, 0]) + 128) % 256
    for folder, pixels in ((reference, base), (new, changed)):
        (folder / "sub").mkdir(parents=True)
        write_png(folder / "same.png", base)
        write_png(folder / "sub" / "changed <&>.png", pixels)
    write_png(reference / "gone.png", base)
    write_png(new / "extra.png", base)
    return reference, new


def test_folders_pair_images_by_relative_path_and_fail_on_changed_and_missing(tmp_path):
    reference, new = folders_to_compare(tmp_path)
    proc = run_cli("compare", str(reference), str(new))
    assert proc.returncode == 1 and proc.stderr == ""
    assert proc.stdout.splitlines() == [
        "extra    extra.png: in NEW_DIR only",
        "missing  gone.png: in REFERENCE_DIR only",
        "pass     same.png: max 0.00 levels, RMS 0.000, 0 of 192 pixels over 1",
        f"fail     sub/changed <&>.png: max 128.00 levels, RMS {128 / np.sqrt(576):.3f}, "
        "1 of 192 pixels over 1",
        "2 of 4 failed (1 fail, 1 missing, 1 extra, 1 pass)"]
    report = json.loads(run_cli("compare", str(reference), str(new), "--json").stdout)
    assert [(r["path"], r["status"]) for r in report["images"]] == [
        ("extra.png", "extra"), ("gone.png", "missing"), ("same.png", "pass"),
        ("sub/changed <&>.png", "fail")]
    assert report["images"][3]["max_levels"] == 128.0 and report["images"][3]["over"] == 1
    assert report["totals"] == {"images": 4, "fail": 1, "missing": 1, "error": 0,
                                "extra": 1, "pass": 1, "failed": 2}


@pytest.mark.parametrize("case, status", [
    ("identical", 0), ("extra only", 0), ("changed", 1), ("missing", 1), ("sizes", 1)])
def test_the_folder_exit_status(tmp_path, case, status):
    """Identical folders and an extra image pass; a changed image, a missing one and a
    pair that cannot be compared (sizes differ: status error) fail."""
    reference, new = tmp_path / "reference", tmp_path / "new"
    reference.mkdir(), new.mkdir()
    write_png(reference / "a.png", gradient())
    other = {"identical": gradient(), "extra only": gradient(), "changed": 255 - gradient(),
             "sizes": gradient(width=17), "missing": None}[case]
    if other is not None:
        write_png(new / "a.png", other)
    if case == "extra only":
        write_png(new / "b.png", gradient())
    proc = run_cli("compare", str(reference), str(new), "--json")
    assert proc.returncode == status and proc.stderr == ""
    if case == "sizes":
        assert "sizes differ (16x12 and 17x12)" in json.loads(proc.stdout)["images"][0]["error"]


@pytest.mark.parametrize("case, needle", [
    ("file and folder", "not a folder (compare two images or two folders)"),
    ("report inside reference", "the report folder overlaps the folder compared"),
    ("report inside new", "the report folder overlaps the folder compared"),
    ("report is a file", "the report is a folder, and this is a file"),
    ("heat map", "-o is for two images"),
    ("empty reference", "no image in the reference folder"),
])
def test_bad_folder_inputs_exit_2_with_one_line_and_nothing_written(tmp_path, case, needle):
    reference, new = folders_to_compare(tmp_path)
    first, second, extra = reference, new, []
    report = {"report inside reference": reference / "report",
              "report inside new": new / "sub" / "report",
              "report is a file": reference / "same.png"}.get(case, tmp_path / "report")
    if case == "file and folder":
        second = new / "same.png"
    elif case == "heat map":
        extra = ["-o", str(tmp_path / "heat.png")]
    elif case == "empty reference":
        first = tmp_path / "empty"
        first.mkdir()
    before = sorted(tmp_path.rglob("*"))
    proc = run_cli("compare", str(first), str(second), "--report", str(report), *extra)
    assert proc.returncode == 2 and proc.stdout == ""
    assert len(proc.stderr.splitlines()) == 1 and needle in proc.stderr
    assert sorted(tmp_path.rglob("*")) == before


def test_report_refused_for_two_images(tmp_path):
    a = write_png(tmp_path / "a.png", gradient())
    proc = run_cli("compare", str(a), str(a), "--report", str(tmp_path / "report"))
    assert proc.returncode == 2 and "--report is for two folders" in proc.stderr
    assert not (tmp_path / "report").exists()


class ReportPage(HTMLParser):
    """The sections of a report's page: each one's status (its class), its heading and
    its images' sources."""

    def __init__(self):
        super().__init__()
        self.sections: list[dict] = []
        self._in_heading = False

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "section":
            self.sections.append({"status": attrs["class"].split()[1], "heading": "",
                                  "images": []})
        elif tag == "h2":
            self._in_heading = True
        elif tag == "img":
            self.sections[-1]["images"].append(attrs["src"])

    def handle_endtag(self, tag):
        if tag == "h2":
            self._in_heading = False

    def handle_data(self, data):
        if self._in_heading:
            self.sections[-1]["heading"] += data


def write_report(tmp_path):
    """Compare ``folders_to_compare`` with a report; the report's folder and parsed page."""
    reference, new = folders_to_compare(tmp_path)
    report = tmp_path / "out" / "report"
    proc = run_cli("compare", str(reference), str(new), "--report", str(report))
    assert proc.returncode == 1 and proc.stderr == ""
    page = ReportPage()
    page.feed((report / "index.html").read_text(encoding="utf-8"))
    return report, page


def test_the_report_lists_the_failures_first_with_images_that_exist(tmp_path):
    """The failures (changed, missing) first, then the extra and the passing image; each
    section shows the images it has (a heat map where two were compared), as PNGs in the
    report's folder that match the images compared."""
    report, page = write_report(tmp_path)
    assert [(s["status"], s["heading"]) for s in page.sections] == [
        ("fail", "fail sub/changed <&>.png"), ("missing", "missing gone.png"),
        ("extra", "extra extra.png"), ("pass", "pass same.png")]
    roles = [[src.rsplit("-", 1)[1] for src in s["images"]] for s in page.sections]
    assert roles == [["reference.png", "new.png", "heat.png"], ["reference.png"],
                     ["new.png"], ["reference.png", "new.png", "heat.png"]]
    for section in page.sections:
        for src in section["images"]:
            assert not src.startswith("/") and (report / src).is_file()
    fail = page.sections[0]["images"]
    reference_png, heat_png = (oiio.ImageBuf(str(report / src)).get_pixels(oiio.UINT8)
                               for src in (fail[0], fail[2]))
    np.testing.assert_array_equal(reference_png, gradient())
    assert heat_png[5, 7].tolist() == [255, 255, 0] and heat_png.sum() == 2 * 255


CHROMIUM_NAMES = ("chromium-headless-shell", "/usr/lib/chromium/chromium-headless-shell",
                  "chromium")
"""Debian's headless shell (on PATH, or where its package puts it), then Chromium."""


def headless_chromium() -> str | None:
    """The first of ``CHROMIUM_NAMES`` there is, or None."""
    return next(filter(None, map(shutil.which, CHROMIUM_NAMES)), None)


def chromium(tmp_path, page, *options: str) -> str:
    """Run the headless Chromium on ``page`` with ``options`` (its profile in
    ``tmp_path``); its standard output."""
    return subprocess.run([headless_chromium(), "--headless", "--no-sandbox", "--disable-gpu",
                           "--disable-background-networking", "--no-first-run",
                           f"--user-data-dir={tmp_path / 'profile'}",
                           "--window-size=1200,1600", *options, page.as_uri()],
                          check=True, capture_output=True, text=True, timeout=120).stdout


class BodyAttributes(HTMLParser):
    """The attributes of a page's ``<body>``."""

    def __init__(self):
        super().__init__()
        self.attributes: dict[str, str | None] = {}

    def handle_starttag(self, tag, attrs):
        if tag == "body":
            self.attributes = dict(attrs)


@pytest.mark.skipif(headless_chromium() is None, reason="needs chromium-headless-shell "
                    "(Debian's package; .ci/run installs it) or chromium")
def test_headless_chromium_loads_every_image_of_the_report_failures_first(tmp_path):
    """Chromium loads the report: its DOM, once the page has loaded, says every image
    loaded and the pairs are laid out failures first; its screenshot (kept under the
    test's folder) draws the red badge of the failures above the green one of the passing
    image."""
    report, page = write_report(tmp_path)
    body = BodyAttributes()
    body.feed(chromium(tmp_path, report / "index.html", "--dump-dom",
                       "--virtual-time-budget=10000"))
    total = sum(len(s["images"]) for s in page.sections)
    assert (body.attributes["data-images-loaded"], body.attributes["data-images-total"]) == (
        str(total), str(total)) == ("8", "8")
    assert body.attributes["data-shown-order"] == "fail missing extra pass"
    shot = tmp_path / "screenshot.png"
    chromium(tmp_path, report / "index.html", f"--screenshot={shot}")
    pixels = oiio.ImageBuf(str(shot)).get_pixels(oiio.UINT8)[..., :3].astype(int)

    def rows_of(colour):
        return np.flatnonzero((np.abs(pixels - colour).sum(axis=2) < 12).any(axis=1))

    red, green = rows_of((0xc0, 0x39, 0x2b)), rows_of((0x1e, 0x84, 0x49))
    assert len(red) and len(green) and red.min() < green.min()
    (report / page.sections[0]["images"][2]).unlink()  # the count is the browser's
    body.feed(chromium(tmp_path, report / "index.html", "--dump-dom",
                       "--virtual-time-budget=10000"))
    assert body.attributes["data-images-loaded"] == "7"


def test_the_report_shows_an_exr_encoded_to_srgb_and_unpremultiplied(tmp_path):
    """Linear 0.5 at alpha 1 shows as sRGB level 188; premultiplied 0.25 at alpha 0.5 as
    the same colour, half transparent."""
    rgba = np.zeros((2, 3, 4), dtype=np.float32)
    rgba[0] = (0.5, 0.5, 0.5, 1.0)
    rgba[1] = (0.25, 0.25, 0.25, 0.5)
    for name in ("reference", "new"):
        (tmp_path / name).mkdir()
        write_exr(tmp_path / name / "x.exr", rgba)
    proc = run_cli("compare", str(tmp_path / "reference"), str(tmp_path / "new"), "--report",
                   str(tmp_path / "report"))
    assert proc.returncode == 0
    from polyshade_cli.io.image import read_levels

    shown, _ = read_levels(tmp_path / "report" / "images" / "0001-new.png")  # as stored
    assert shown[0, 0].tolist() == [188, 188, 188, 255]
    assert shown[1, 0].tolist() == [188, 188, 188, 128]

"""``polyshade study --quick``, the CI run of the speed/accuracy sweep: its outputs exist and
agree with what the methods are known to do."""

from __future__ import annotations

import csv
import subprocess
import sys

import numpy as np
import OpenImageIO as oiio
import pytest

from polyshade_cli.study.sweep import COLUMNS, StudySettings, read_csv, study_methods


@pytest.mark.slow
def test_quick_study_writes_consistent_results(tmp_path):
    out = tmp_path / "study"
    proc = subprocess.run([sys.executable, "-m", "polyshade_cli", "study", "-o", str(out),
                           "--quick", "--quiet"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    for name in ("speed-vs-accuracy.png", "speed-vs-accuracy.svg", "failures.png",
                 "contact-sheet.png", "failures.csv"):
        assert (out / name).stat().st_size > 1000
    for name in ("failures.png", "contact-sheet.png"):
        image = oiio.ImageInput.open(str(out / name))
        assert image is not None and image.spec().width > 500
        image.close()
    failures = {(r["panel"], r["series"], float(r["x"])): float(r["y"])
                for r in csv.DictReader((out / "failures.csv").open())}
    assert failures["fast-phong-spread", "ns=50 raw", 50.0] > 5  # measured 9.5
    assert failures["fast-phong-spread", "ns=50 fallback", 50.0] <= 1.0
    assert (failures["interpolation-depth-ratio", "perspective-correct", 4.0] < 0.1
            < 10 < failures["interpolation-depth-ratio", "screen space", 4.0])
    assert (failures["forward-difference-drift", "float64", 4096.0]
            < failures["forward-difference-drift", "float32", 4096.0] < 1.0)
    assert failures["flat-light-distance", "icosahedron", float("inf")] < 1e-3
    rows = read_csv(out / "results.csv")
    assert list(rows[0]) == list(COLUMNS)
    settings = StudySettings.quick()
    methods = study_methods()
    assert len(rows) == len(settings.scenes) * len(settings.runs()) * len(methods)
    # auto at L is within L levels of Phong's image of the same tessellation, everywhere
    for row in rows:
        method = methods[row["method"]]
        if method.method == "auto":
            assert row["max_diff_phong_levels"] <= method.tolerance, row
        elif method.method == "phong":
            assert row["max_diff_phong_levels"] == 0.0
    sizes = {(r["width"], r["height"]) for r in rows}
    assert sizes == {settings.size, *settings.other_sizes}
    for scene in {r["scene"] for r in rows}:
        get = {(r["method"], r["triangles"]): r for r in rows if r["scene"] == scene
               and (r["width"], r["height"]) == settings.size}
        counts = sorted({t for _, t in get})
        phong = [get["phong", t]["rms_error_levels"] for t in counts]
        assert phong == sorted(phong, reverse=True)  # finer is better
        finest = counts[-1]
        assert phong[-1] < 0.2
        assert get["flat", finest]["rms_error_levels"] > 5 * phong[-1]
        assert get["gouraud", finest]["mach_band"] > get["phong", finest]["mach_band"]
        # fast-phong stays within its tolerance (one level) of Phong
        assert abs(get["fast-phong", finest]["rms_error_levels"] - phong[-1]) < 1.0
        assert all(np.isfinite(v) for r in get.values() for k, v in r.items()
                   if k not in ("scene", "method"))


def test_study_without_matplotlib_says_so_in_one_line(tmp_path):
    blocker = tmp_path / "block" / "matplotlib"
    blocker.mkdir(parents=True)
    (blocker / "__init__.py").write_text(
        "raise ImportError(\"No module named 'matplotlib'\", name='matplotlib')\n")
    env = {"PYTHONPATH": str(tmp_path / "block"), "PATH": "/usr/bin:/bin"}
    proc = subprocess.run([sys.executable, "-m", "polyshade_cli", "study", "-o",
                           str(tmp_path / "out"), "--quick"], capture_output=True, text=True,
                          env=env, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "polyshade[study]" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "out").exists()

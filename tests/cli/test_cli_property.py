"""Property tests of the command line: generated broken options and scene files always end
in exit 2 with one line on stderr and nothing written; the same command gives the same bytes
whatever the threads and chunk sizes."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from conftest import examples, write_obj
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from inprocess import run_cli

from polyshade_cli import shapes
from polyshade_cli.pipeline.raster import coverage as raster


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("cli")
    v, f, _ = shapes.icosphere(2)
    write_obj(path / "sphere.obj", v, f)
    return path


def run_main(argv: list[str]) -> tuple[int, str]:
    """Exit status and stderr of the CLI run in this process (with the warnings a fresh
    interpreter would print)."""
    proc = run_cli(*argv)
    return proc.returncode, proc.stderr


NUMBER = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                   st.sampled_from(["1e400", "-0", "nan", "", "x", "1,2", "0x10"]),
                   st.integers(-10**12, 10**12).map(str))
TRIPLE = st.lists(NUMBER, min_size=0, max_size=4).map(",".join)
WORDS = st.text(st.characters(codec="utf-8", exclude_categories=["Cs"]), max_size=12)

# options with values that are broken (or, by chance, valid: then the render must succeed)
BROKEN_OPTIONS = st.one_of(
    st.tuples(st.just("--resolution"), st.one_of(
        TRIPLE, st.tuples(st.integers(-5, 0), st.integers(-5, 20000)).map(
            lambda wh: f"{wh[0]},{wh[1]}"), WORDS)),
    st.tuples(st.sampled_from(["--camera-position", "--camera-focal-point",
                               "--camera-view-up", "--background", "--ambient", "--color",
                               "--specular-color"]), st.one_of(TRIPLE, WORDS)),
    st.tuples(st.sampled_from(["--camera-view-angle", "--camera-azimuth-angle",
                               "--camera-elevation-angle", "--crease-angle", "--fps-tolerance",
                               "--threads", "--max-pixels"]), st.one_of(NUMBER, WORDS)),
    st.tuples(st.just("--light"), st.one_of(
        st.tuples(st.sampled_from(["directional", "point", "spot", ""]), TRIPLE, TRIPLE).map(
            ":".join), WORDS)),
    st.tuples(st.just("--material"), st.one_of(
        st.tuples(st.sampled_from(["ka", "kd", "ks", "ns", "shine"]), NUMBER).map("=".join),
        WORDS)),
    st.tuples(st.sampled_from(["--shading", "--specular-model", "--fps-eval", "--up",
                               "--bit-depth"]), WORDS),
)


def check_outcome(code: int, err: str, out: Path) -> None:
    """Exit 0 with a complete image, or exit 2 with one line and nothing written."""
    assert "Traceback" not in err
    if code == 0:
        assert out.read_bytes() != b"previous"
        return
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("polyshade: error: "), err
    assert out.read_bytes() == b"previous"
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]


@settings(max_examples=examples(120), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(options=st.lists(BROKEN_OPTIONS, min_size=1, max_size=3))
def test_broken_options_exit_2_with_one_line_and_write_nothing(folder, options):
    """Up to three generated option values (numbers, NaN, 1e400, wrong counts, random
    text): exit 2 with one line and the old output untouched, or a complete render."""
    out = folder / "out.png"
    out.write_bytes(b"previous")
    argv = ["render", str(folder / "sphere.obj"), "-o", str(out), "--quiet",
            "--resolution", "24,16"]
    for name, value in options:
        if name == "--resolution" and _big(value):
            value = "0,0"  # a valid huge size would only be slow, not a broken input
        argv += [name, value]
    check_outcome(*run_main(argv), out)


def _big(value: str) -> bool:
    """Whether ``value`` is a valid W,H of more than 10,000 pixels."""
    try:
        w, h = (int(v) for v in value.split(","))
    except ValueError:
        return False
    return w > 0 and h > 0 and w * h > 10_000


VALID_SCENE = {
    "render": {"resolution": "[24, 16]", "shading": '"phong"', "background": "[0, 0, 0]"},
    "camera": {"position": "[0, 0, 5]", "focal_point": "[0, 0, 0]", "view_up": "[0, 1, 0]",
               "view_angle": "30"},
    "object": {"mesh": '"sphere.obj"', "scale": "1", "translate": "[0, 0, 0]"},
    "object.material": {"ka": "0.1", "kd": "0.7", "ks": "0.3", "ns": "20"},
}
TOML_VALUES = st.one_of(
    st.sampled_from(["-1", "0", "1e400", "nan", "inf", "-inf", "true", '"x"', "[]", "[0, 0]",
                     "[0, 0, 0]", "[1, 2, 3, 4]", "{}", '"sphere.obj"', '"/dev/null"', '"."',
                     '"missing.ply"', "[[1]]", "1979-05-27", "[-5, -5]", "[24, 0]"]),
    st.floats(allow_nan=False, allow_infinity=False).map(repr),
    st.integers(-10**20, 10**20).map(str),
)


@settings(max_examples=examples(80), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(section=st.sampled_from(sorted(VALID_SCENE)), data=st.data())
def test_broken_scene_files_exit_2_with_one_line_and_write_nothing(folder, section, data):
    """A valid scene with one key of any section set to a wrong type, range or path (or an
    unknown key added): exit 2 with one line and nothing written, or a complete render."""
    keys = sorted(VALID_SCENE[section]) + ["unknown_key"]
    key = data.draw(st.sampled_from(keys))
    value = data.draw(TOML_VALUES)
    if (section, key) == ("render", "resolution") and value not in ("[-5, -5]", "[24, 0]"):
        value = "[0, 0]"
    tables = {name: dict(fields) for name, fields in VALID_SCENE.items()}
    tables[section][key] = value
    text = []
    for name, fields in tables.items():
        text.append(f"[[{name}]]" if name == "object" else f"[{name}]")
        text += [f"{k} = {v}" for k, v in fields.items()]
    scene = folder / "scene.toml"
    scene.write_text("\n".join(text) + "\n")
    out = folder / "out.png"
    out.write_bytes(b"previous")
    check_outcome(*run_main(["render", str(scene), "-o", str(out), "--quiet"]), out)


# --- determinism -------------------------------------------------------------------------


@pytest.mark.parametrize("suffix", [".png", ".exr"])
def test_outputs_do_not_depend_on_threads_or_chunk_sizes(folder, monkeypatch, suffix):
    v, f, _ = shapes.icosphere(4)
    rng = np.random.default_rng(0)
    write_obj(folder / "bumpy.obj", v * rng.uniform(0.9, 1.1, (len(v), 1)), f)
    outputs = []
    for threads, chunk in ((1, raster.CHUNK_ELEMENTS), (3, raster.CHUNK_ELEMENTS), (1, 4096),
                           (2, 300)):
        monkeypatch.setattr(raster, "CHUNK_ELEMENTS", chunk)
        out = folder / f"d{threads}-{chunk}{suffix}"
        code, err = run_main(["render", str(folder / "bumpy.obj"), "-o", str(out), "--quiet",
                              "--resolution", "200,150", "--threads", str(threads),
                              "--shading", "fast-phong", "--camera-azimuth-angle", "20"])
        assert code == 0, err
        outputs.append(out.read_bytes())
    assert all(o == outputs[0] for o in outputs[1:])
    assert math.prod(len(o) > 1000 for o in outputs)

"""Golden images: a dozen small renders kept under ``tests/golden/`` and rendered again by
every run, so that a change of the default framing, key light, crease angle or ambient term
that stays self-consistent still fails a test.

Each case of ``golden.make_golden.CASES`` (a bundled mesh in its default framing and light
by every method, the bundled scene files, an orthographic, a perspective-correct and an
anti-aliased view; 128 x 96) is rendered into ``tmp_path`` and compared with its golden
image by ``polyshade compare GOLDEN NEW --threshold 1``. A failure shows compare's line and
leaves the new image and a heat map of the difference in ``tmp_path``.

When a change of the images is meant, ``make golden`` makes them again (``cd tests &&
python -m golden.make_golden``): look at them, and commit them with the change.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from golden.make_golden import CASES, FOLDER, render
from inprocess import run_cli


@pytest.mark.parametrize("name", CASES)
def test_render_matches_golden_image(name: str, tmp_path: Path) -> None:
    new, heat = tmp_path / f"{name}.png", tmp_path / f"{name}.heat.png"
    rendered = render(name, new)
    assert rendered.returncode == 0, rendered.stderr
    compared = run_cli("compare", str(FOLDER / f"{name}.png"), str(new), "--threshold", "1",
                       "-o", str(heat))
    assert compared.returncode == 0, (
        f"{name}: {compared.stdout.strip()}{compared.stderr.strip()} against "
        f"tests/golden/{name}.png; the new image is {new}, the heat map {heat} "
        "(make golden makes the golden images again when the change is meant)")

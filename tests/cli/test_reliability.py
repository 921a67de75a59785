"""Every input class of the reliability catalogue (tests/reliability.py) ends as expected,
and docs/reliability.md lists them all."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from conftest import SHARED_ABSENT
from reliability import CASES, REPO, SHARED_MESHES, run_case

RECORD = re.compile(r"\.[^.].*\.polyshade-record\.(json|lock)")
"""A batch's record of the last runs beside its manifest, and its lock (not a temporary)."""


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_case_outcome(tmp_path: Path, case) -> None:
    if case.shared and not SHARED_MESHES.is_dir():
        pytest.skip(SHARED_ABSENT)
    out = tmp_path / "out.png"
    outcome = run_case(case, tmp_path)
    assert outcome.status == case.status, outcome.lines
    assert not any("Traceback" in line for line in outcome.lines)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")  # no temporaries
                and not RECORD.fullmatch(p.name)]
    if case.status == 2:
        assert len(outcome.lines) == 1 and outcome.lines[0].startswith("polyshade: error: ")
        assert case.needle in outcome.lines[0]
        assert not outcome.wrote and not out.exists()
    else:
        assert outcome.wrote or case.command != "render"
        assert case.needle in "\n".join(outcome.lines)


def test_the_document_lists_every_case() -> None:
    """docs/reliability.md is regenerated (make reliability) when the catalogue changes."""
    text = (REPO / "docs" / "reliability.md").read_text()
    shown = [c.name if c.command == "render" else f"{c.command}: {c.name}" for c in CASES]
    missing = [name for name in shown if f"| {name} |" not in text]
    assert not missing, f"rerun make reliability: {missing}"

"""Shared helpers: small mesh files written into a test's temporary folder, the real ones of
../shared/meshes; the hypothesis profiles; the one-line summary of the skipped tests."""

from __future__ import annotations

import os
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

REPO = Path(__file__).resolve().parents[1]
"""The repository: the tests mirror its package (``tests/io/`` tests ``polyshade_cli/io/``)."""

# ../shared/meshes: real and deliberately broken meshes, in a folder beside the repository
# that CI and the developers have; the tests that read them are skipped without it
SHARED_MESHES = REPO.parent / "shared" / "meshes"
SHARED_ABSENT = "../shared/meshes not found (a user's clone has no ../shared; CI has it)"

# `make test` is the gate every change passes: the same examples every run ("gate"). To look
# for new failures, run with random examples: HYPOTHESIS_PROFILE=explore make test. `make
# test-fast`, the edit loop, runs the property tests with a tenth of their examples ("fast").
FAST_EXAMPLES = 0.1
settings.register_profile("gate", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.register_profile("fast", derandomize=True)
PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "gate")
settings.load_profile(PROFILE)


def examples(gate: int) -> int:
    """A property test's ``max_examples``: ``gate`` in the gate's profile, a tenth of it (at
    least one) in the "fast" one (a test's own ``@settings`` overrides any profile's, so the
    count is scaled where it is given)."""
    return max(1, round(gate * FAST_EXAMPLES)) if PROFILE == "fast" else gate


def write_obj(path: Path, vertices, faces, normals=None) -> Path:
    """Write an OBJ with 0-based ``faces`` (F, k); with ``normals`` (V, 3) as ``vn``."""
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in np.asarray(vertices, dtype=float).tolist()]
    if normals is not None:
        lines += [f"vn {x!r} {y!r} {z!r}" for x, y, z in np.asarray(normals, dtype=float).tolist()]
    for face in faces:
        refs = [f"{i + 1}//{i + 1}" if normals is not None else str(i + 1) for i in face]
        lines.append("f " + " ".join(refs))
    path.write_text("\n".join(lines) + "\n")
    return path


def shared(name: str) -> Path:
    """A file of ../shared/meshes; skips the test when the folder is absent (a user's clone
    of the repository does not have it)."""
    if not SHARED_MESHES.is_dir():
        pytest.skip(SHARED_ABSENT)
    return SHARED_MESHES / name


@pytest.hookimpl(trylast=True)  # after --durations: just above pytest's last line
def pytest_terminal_summary(terminalreporter) -> None:
    """One line: how many tests were skipped, and why (``-rs`` lists them one by one)."""
    reasons = Counter()
    for report in terminalreporter.stats.get("skipped", []):
        reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else "skipped"
        reasons[reason.removeprefix("Skipped: ")] += 1
    total = sum(reasons.values())
    why = "; ".join(reason if n == total else f"{n} {reason}" for reason, n in
                    reasons.most_common())
    terminalreporter.write_line(f"skipped {total} test{'' if total == 1 else 's'}"
                                + (f": {why}" if why else ""))

"""Shared helpers: small mesh files written into a test's temporary folder; the hypothesis
profiles."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

SHARED_MESHES = Path(__file__).resolve().parents[2] / "shared" / "meshes"

# `make test` is the gate every change passes: the same examples every run ("gate"). To look
# for new failures, run with random examples: HYPOTHESIS_PROFILE=explore make test.
settings.register_profile("gate", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "gate"))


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
        pytest.skip(f"test meshes not found at {SHARED_MESHES}")
    return SHARED_MESHES / name

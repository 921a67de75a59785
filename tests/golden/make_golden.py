"""The golden images of ``tests/cli/test_golden.py``: a dozen 128 x 96 renders of the bundled
meshes and scenes, and the command that makes them again.

``make golden`` (``cd tests && python -m golden.make_golden``) renders every case of
``CASES`` into ``tests/golden/NAME.png``. Run it when a change of the images is meant (a
new default framing, key light, crease angle or ambient term), look at the new images
(``git diff --stat tests/golden``, and ``polyshade compare OLD NEW -o heat.png``), and
commit them with the change that made them.
"""

from __future__ import annotations

import sys
from pathlib import Path

from inprocess import CliRun, run_cli

FOLDER = Path(__file__).resolve().parent
ROOT = FOLDER.parents[1]
TORUS = "scenes/meshes/torus.ply"
SIZE = ("--resolution", "128,96", "--png-compression", "9")

CASES: dict[str, tuple[str, ...]] = {
    # the default framing and light of a bundled mesh, by every method
    "torus-phong": (TORUS,),
    "torus-flat": (TORUS, "--shading", "flat"),
    "torus-gouraud": (TORUS, "--shading", "gouraud"),
    "torus-fast-phong": (TORUS, "--shading", "fast-phong"),
    "torus-auto": (TORUS, "--shading", "auto"),
    # the bundled scene files, with their own cameras, lights, materials and samples
    "still-life": ("scenes/still-life.toml",),
    "sphere-highlight": ("scenes/sphere-highlight.toml",),
    "cylinder-mach-bands": ("scenes/cylinder-mach-bands.toml",),
    "icosahedron-flat": ("scenes/icosahedron-flat.toml",),
    # the views: parallel projection, perspective-correct interpolation, anti-aliasing
    "torus-orthographic": (TORUS, "--camera-orthographic", "--camera-elevation-angle", "40"),
    "cube-perspective-correct": ("scenes/meshes/cube.obj", "--shading", "gouraud",
                                 "--camera-direction", "-1,-0.7,-1.3",
                                 "--camera-view-angle", "100", "--light", "point:1.2,1.6,0.4",
                                 "--perspective-correct"),
    "torus-samples-4": (TORUS, "--samples", "4", "--camera-elevation-angle", "40"),
}
"""Each golden image's name and its ``polyshade render`` arguments (paths from the
repository's root), without ``-o`` and the size."""


def render(name: str, output: Path) -> CliRun:
    """Render the case ``name`` of ``CASES`` into ``output``, in this process."""
    return run_cli("render", *CASES[name], *SIZE, "-o", str(output), "--quiet", cwd=ROOT)


def main() -> int:
    """Render every case into ``FOLDER``; exit status 1 if one fails."""
    for name in CASES:
        run = render(name, FOLDER / f"{name}.png")
        if run.returncode:
            print(f"{name}: {run.stderr.strip()}", file=sys.stderr)
            return 1
        print(f"wrote tests/golden/{name}.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())

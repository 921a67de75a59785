"""Write docs/methods.png, the README's opening picture: the four shading methods side by
side on one coarse mesh under one point light (run by ``make docs``).

Each panel is ``polyshade render`` of the bundled torus (2,304 triangles) with one method,
the same camera, light and material; the panels are labelled (above the render) and joined
here and written
with polyshade's own PNG writer."""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import OpenImageIO as oiio

from polyshade_cli.io.image import write_image

ROOT = Path(__file__).resolve().parents[1]
METHODS = ("flat", "gouraud", "phong", "fast-phong")
LABELS = ("flat", "Gouraud", "Phong", "Fast Phong")
OPTIONS = ["--resolution", "360,270", "--samples", "3", "--camera-elevation-angle", "50",
           "--camera-zoom-factor", "1.3", "--light", "point:0.8,1.6,1.6",
           "--light", "directional:-1,0.3,0.4:0.15,0.15,0.2", "--ambient", "0.04,0.04,0.05",
           "--color", "0.85,0.55,0.2", "--material", "ka=1,kd=0.8,ks=0.8,ns=300",
           "--background", "0.02,0.02,0.025", "--quiet"]
BAND = 40
"""Rows above each render for its label."""
COMMAND = ["polyshade", "render", "scenes/meshes/torus.ply", "-o", "{shading}.exr",
           "--shading", ",".join(METHODS), *OPTIONS]


def main() -> None:
    exe = str(Path(sys.executable).with_name("polyshade"))
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "{shading}.exr")
        subprocess.run([exe, *COMMAND[1:4], out, *COMMAND[5:]], check=True, cwd=ROOT)
        panels = [labelled(Path(tmp) / f"{m}.exr", label)
                  for m, label in zip(METHODS, LABELS, strict=True)]
    write_image(ROOT / "docs" / "methods.png", np.concatenate(panels, axis=1), None, None)


def labelled(path: Path, label: str) -> np.ndarray:
    """The RGBA render at ``path`` below a band of its background colour (its top-left
    pixel) of ``BAND`` rows holding ``label``, clear of the mesh."""
    render = oiio.ImageBuf(str(path)).get_pixels(oiio.FLOAT)[..., :4]
    band = np.broadcast_to(render[0, 0], (BAND, *render.shape[1:]))
    panel = oiio.ImageBuf(np.ascontiguousarray(np.concatenate([band, render])))
    oiio.ImageBufAlgo.render_text(panel, 14, BAND - 10, label, 26, "", (0.9, 0.9, 0.9, 1.0))
    return panel.get_pixels(oiio.FLOAT)


if __name__ == "__main__":
    main()

"""Write docs/data-channels.md: ``oiiotool --info -v`` of an EXR with every data channel,
rendered from a bundled scene (run by ``make docs``)."""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        exr = Path(tmp) / "still-life.exr"
        command = ["polyshade", "render", "scenes/still-life.toml", "-o", "still-life.exr",
                   "--aov", "all", "--resolution", "320,240"]
        subprocess.run([str(BIN / command[0]), *command[1:-5], str(exr), *command[-4:], "-q"],
                       check=True, cwd=ROOT)
        info = subprocess.run([str(BIN / "oiiotool"), "--info", "-v", str(exr)], check=True,
                              capture_output=True, text=True).stdout
    info = info.replace(str(exr), "still-life.exr")
    text = ("# EXR data channels\n\n"
            "An EXR with every data channel (`--aov all`), as OpenImageIO's `oiiotool` reads "
            "it; made by `make docs` (`docs/make_data_channels.py`):\n\n"
            f"```sh\n{' '.join(command)}\noiiotool --info -v still-life.exr\n```\n\n"
            f"```\n{info.rstrip()}\n```\n\n"
            "OpenEXR stores the channels sorted by name; readers find them by name. The "
            "meaning of each group is in `polyshade:channels`, the method of each code of "
            "`method` in `polyshade:methods`: every registered method has a code, but the "
            "channel holds those of formulas only (flat, Gouraud, Phong, fast-phong), never "
            "`auto`'s, which shades each triangle by one of the others and names it.\n")
    (ROOT / "docs" / "data-channels.md").write_text(text)


if __name__ == "__main__":
    main()

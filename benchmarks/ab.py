"""Side-by-side timing of one polyshade command at two commits, interleaved run by run.

    python benchmarks/ab.py --base REV [--repeats N] -- render bunny.ply -o out.png ...

runs ``python -m polyshade_cli ARGS`` alternately with the package of commit REV (checked out
into a temporary git worktree, put first on ``PYTHONPATH``) and with the working tree's, each
in a fresh process, and prints the median wall time and peak RSS of each side and their
ratio. Interleaving makes the machine's drift (+-20% from run to run here) fall on both sides
alike. Both sides run in this interpreter's environment (its NumPy, trimesh, OpenImageIO),
with their bytecode compiled first.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import statistics
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TIMED = ("import resource, subprocess, sys, time; t = time.perf_counter(); "
         "subprocess.run(sys.argv[1:], check=True, capture_output=True); "
         "print(time.perf_counter() - t, resource.getrusage(resource.RUSAGE_CHILDREN)"
         ".ru_maxrss)")
"""Runs a command; prints its wall seconds and peak RSS (kB)."""


def run_once(package_root: Path, args: list[str]) -> tuple[float, float]:
    """Wall seconds and peak RSS (MB) of ``python -m polyshade_cli ARGS`` importing the
    package from ``package_root``."""
    env = dict(os.environ, PYTHONPATH=str(package_root))
    # -P: without it ``-m`` puts the working directory first on sys.path, and run from the
    # repository's root both sides would import the working tree's package
    out = subprocess.run([sys.executable, "-c", TIMED, sys.executable, "-P", "-m",
                          "polyshade_cli", *args], env=env, cwd=Path.cwd(),
                         capture_output=True, text=True, check=True).stdout.split()
    return float(out[0]), int(out[1]) / 1024


@contextlib.contextmanager
def checkout(rev: str) -> Iterator[Path]:
    """The package at commit ``rev``, checked out into a temporary git worktree and
    compiled (as is the working tree's, which make compiles too); yields the worktree's
    root, which put first on ``PYTHONPATH`` imports that commit's ``polyshade_cli``."""
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "base"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "--quiet",
                        str(base), rev], check=True)
        try:
            for side in (base, ROOT):
                subprocess.run([sys.executable, "-m", "compileall", "-q",
                                str(side / "polyshade_cli")], check=True)
            yield base
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                            str(base)], check=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--base", required=True, help="the commit to compare with")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("args", nargs=argparse.REMAINDER, help="-- and polyshade's arguments")
    options = parser.parse_args()
    args = options.args[1:] if options.args[:1] == ["--"] else options.args
    with checkout(options.base) as base:
        sides = {"base": [], "new": []}
        for _ in range(options.repeats):
            sides["base"].append(run_once(base, args))
            sides["new"].append(run_once(ROOT, args))
    wall = {k: statistics.median(w for w, _ in v) for k, v in sides.items()}
    peak = {k: statistics.median(m for _, m in v) for k, v in sides.items()}
    print(f"polyshade {' '.join(args)}")
    print(f"{options.repeats} interleaved runs each; medians")
    print("| side | wall (s) | peak RSS (MB) |\n|---|---|---|")
    for side in ("base", "new"):
        label = options.base if side == "base" else "working tree"
        print(f"| {label} | {wall[side]:.3f} | {peak[side]:.0f} |")
    print(f"new / base: wall {wall['new'] / wall['base']:.2f}, "
          f"peak RSS {peak['new'] / peak['base']:.2f}")


if __name__ == "__main__":
    main()

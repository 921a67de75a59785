"""Compare two ``polyshade study`` folders, timings aside: the values of results.csv (every
column but ``time_s`` and ``kernel_s``), failures.csv, and the bytes of the pictures.

    python benchmarks/compare_study.py OLD_DIR NEW_DIR

For restructurings that must not change what the study measures.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

TIMINGS = {"time_s", "kernel_s"}
PICTURES = ("failures.png", "contact-sheet.png", "speed-vs-accuracy.png")


def rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as file:
        return list(csv.DictReader(file))


def main(old: Path, new: Path) -> int:
    a, b = rows(old / "results.csv"), rows(new / "results.csv")
    if len(a) != len(b):
        print(f"results.csv: {len(a)} rows against {len(b)}")
        return 1
    differing = [(x["scene"], x["triangles"], x["method"], key, x[key], y[key])
                 for x, y in zip(a, b, strict=True) for key in x
                 if key not in TIMINGS and x[key] != y.get(key)]
    columns = len(a[0]) - len(TIMINGS & set(a[0])) if a else 0
    print(f"results.csv: {len(a)} rows, {columns} columns besides the timings, "
          f"{len(differing)} values differ")
    for item in differing[:10]:
        print("  ", *item)
    same_failures = (old / "failures.csv").read_bytes() == (new / "failures.csv").read_bytes()
    print(f"failures.csv: {'identical' if same_failures else 'differs'}")
    for name in PICTURES:
        same = (old / name).read_bytes() == (new / name).read_bytes()
        print(f"{name}: {'identical' if same else 'differs'}"
              + (" (its axis is time)" if name.startswith("speed") and not same else ""))
    return 1 if differing or not same_failures else 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1]), Path(sys.argv[2])))

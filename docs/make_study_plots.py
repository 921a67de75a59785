"""Redraw docs/study/speed-vs-accuracy.png and .svg from docs/study/results.csv, without
rerunning the study (``make docs/study/speed-vs-accuracy.png``; ``make study`` measures
again and draws every picture)."""

from __future__ import annotations

from pathlib import Path

from polyshade_cli.study import plots
from polyshade_cli.study.sweep import read_csv

STUDY = Path(__file__).resolve().parent / "study"


def main() -> None:
    plots.speed_vs_accuracy(read_csv(STUDY / "results.csv"), STUDY)


if __name__ == "__main__":
    main()

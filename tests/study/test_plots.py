"""The speed-vs-accuracy chart: its Pareto front and that the front's labels do not overlap."""

from __future__ import annotations

from pathlib import Path

from matplotlib.text import Text

from polyshade_cli.study import plots
from polyshade_cli.study.sweep import read_csv

RESULTS = Path(__file__).resolve().parents[2] / "docs" / "study" / "results.csv"


def row(method: str, time_s: float, error: float) -> dict:
    return {"method": method, "time_s": time_s, "rms_error_levels": error, "triangles": 80.0}


def test_pareto_front_keeps_only_the_unbeaten_runs_fastest_first():
    runs = [row("a", 0.3, 1.0), row("b", 0.1, 5.0), row("c", 0.2, 6.0), row("d", 0.2, 1.0),
            row("e", 0.1, 5.0)]
    assert [r["method"] for r in plots.pareto_front(runs)] == ["b", "d"]


def test_triangle_counts_read_in_three_figures():
    assert [plots.triangles_text(n) for n in (80, 1280, 20480, 327680, 1310720)] == [
        "80", "1.3k", "20k", "328k", "1.3M"]


def test_front_labels_of_the_shipped_results_do_not_overlap():
    fig = plots.speed_vs_accuracy_figure(read_csv(RESULTS))
    fig.canvas.draw()
    fronts = [ax for ax in fig.axes if ax.get_title().startswith("Pareto front")]
    assert len(fronts) == 3
    for ax in fronts:
        boxes = [Text.get_window_extent(t) for t in ax.texts]  # the text, no leader line
        assert len(boxes) >= 4
        overlapping = [(a.get_text(), b.get_text()) for i, a in enumerate(ax.texts)
                       for b, box in zip(ax.texts[i + 1:], boxes[i + 1:], strict=True)
                       if boxes[i].overlaps(box)]
        assert overlapping == [], ax.get_title()
    plots.pyplot().close(fig)

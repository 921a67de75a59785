"""The study's pictures (matplotlib, imported only here: ``pip install 'polyshade[study]'``).

``speed-vs-accuracy``: time against RMS error, one curve per method over tessellations.
``failures``: where each method breaks, from the study's rows and ``sweep.failure_map``.
``contact-sheet``: one scene by every method, with error maps.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from polyshade_cli.io.color import srgb_encode
from polyshade_cli.shading import METHODS
from polyshade_cli.study.sweep import (
    AUTO_TOLERANCES,
    SCENES,
    StudySettings,
    measure,
    study_methods,
)


def pyplot():
    """matplotlib's pyplot on the file-only backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def by_method(rows: list[dict], scene: str, size: tuple[float, float] | None = None
              ) -> dict[str, list[dict]]:
    """The rows of ``scene`` (at the first size present, or ``size``) per method, sorted by
    triangle count."""
    rows = [r for r in rows if r["scene"] == scene]
    size = size or (rows[0]["width"], rows[0]["height"])
    rows = [r for r in rows if (r["width"], r["height"]) == size]
    return {label: sorted((r for r in rows if r["method"] == label),
                          key=lambda r: r["triangles"]) for label in study_methods()}


def style(label: str) -> str:
    """A method's line style: ``auto`` at its smaller tolerance dashed."""
    return "o--" if label == f"auto@{min(AUTO_TOLERANCES):g}" else "o-"


def speed_vs_accuracy(rows: list[dict], out: Path) -> None:
    """``speed-vs-accuracy.png`` and ``.svg``: ``speed_vs_accuracy_figure``."""
    fig = speed_vs_accuracy_figure(rows)
    for ext in ("png", "svg"):
        fig.savefig(out / f"speed-vs-accuracy.{ext}", dpi=DPI)
    pyplot().close(fig)


DPI = 110
"""The pictures' resolution (dots per inch)."""


def speed_vs_accuracy_figure(rows: list[dict]):
    """A column per scene (at the sweep's first size) of three panels: error against
    triangles, time against triangles (the same x axis), and the Pareto front of time
    against error, labelled; one legend right of them all."""
    plt = pyplot()
    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    fig, axes = plt.subplots(3, len(scenes), figsize=(4.6 * len(scenes) + 1.6, 11.5),
                             dpi=DPI, squeeze=False, gridspec_kw={"hspace": 0.35})
    fronts = []
    for k, scene in enumerate(scenes):
        series = by_method(rows, scene)
        error_ax, time_ax, front_ax = axes[:, k]
        time_ax.sharex(error_ax)
        error_panel(error_ax, series, scene)
        time_panel(time_ax, series)
        fronts.append(front_panel(front_ax, series))
        for ax in axes[:, k]:
            plain_log_ticks(ax)
        triangle_ticks(time_ax, series)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.subplots_adjust(left=0.06, right=1 - 1.5 / fig.get_figwidth(), top=0.95, bottom=0.05,
                        wspace=0.28)
    fig.legend(handles, labels, loc="upper left", bbox_to_anchor=(1 - 1.4 / fig.get_figwidth(),
                                                                  0.95), title="method")
    for ax, front in zip(axes[2], fronts, strict=True):
        label_front(ax, front)
    return fig


def error_panel(ax, series: dict[str, list[dict]], scene: str) -> None:
    """RMS error against triangles, a line per method, the one-level line dotted."""
    for method, points in series.items():
        ax.plot([r["triangles"] for r in points],
                [max(r["rms_error_levels"], FLOOR) for r in points], style(method), ms=4,
                color=study_methods()[method].color, label=method)
    ax.axhline(1.0, color="k", lw=0.6, ls=":")
    ax.set(xscale="log", yscale="log", ylabel="RMS error (8-bit levels)",
           title=f"{scene}\nerror: lower is better (dotted: 1 level)")
    ax.grid(True, which="major", lw=0.3)


def time_panel(ax, series: dict[str, list[dict]]) -> None:
    """Render time against triangles, a line per method."""
    for method, points in series.items():
        ax.plot([r["triangles"] for r in points], [r["time_s"] for r in points],
                style(method), ms=4, color=study_methods()[method].color)
    ax.set(xscale="log", yscale="log", xlabel="triangles", ylabel="render time (s)",
           title="time: about constant to 20k triangles, then grows")
    ax.grid(True, which="major", lw=0.3)


def pareto_front(points: list[dict]) -> list[dict]:
    """The rows no other row beats in both time and RMS error, fastest first (of equal
    errors, the faster)."""
    front: list[dict] = []
    for row in sorted(points, key=lambda r: (r["time_s"], r["rms_error_levels"])):
        if not front or row["rms_error_levels"] < front[-1]["rms_error_levels"]:
            front.append(row)
    return front


def front_panel(ax, series: dict[str, list[dict]]) -> list[dict]:
    """Every run as a faint dot in its method's colour, the Pareto front (``pareto_front``)
    as a black line through its runs (dots in their methods' colours), which are returned
    (with their method) for ``label_front`` to name once the layout is set."""
    runs = [(r, method) for method, points in series.items() for r in points]
    for r, method in runs:
        ax.plot(r["time_s"], max(r["rms_error_levels"], FLOOR), "o", ms=3, alpha=0.35,
                color=study_methods()[method].color)
    front = pareto_front([dict(r, method=m) for r, m in runs])
    ax.plot([r["time_s"] for r in front], [max(r["rms_error_levels"], FLOOR) for r in front],
            "-", color="k", lw=1)
    for r in front:
        ax.plot(r["time_s"], max(r["rms_error_levels"], FLOOR), "o", ms=5, mec="k", mew=0.6,
                color=study_methods()[r["method"]].color)
    times = [r["time_s"] for r, _ in runs]
    errors = [max(r["rms_error_levels"], FLOOR) for r, _ in runs]
    ax.set(xscale="log", yscale="log", xlim=(min(times) / 2.8, max(times) * 1.3),
           ylim=(min(errors) / 5, max(errors) * 1.5), xlabel="render time (s)",
           ylabel="RMS error (8-bit levels)", title="Pareto front: the best error for the time")
    ax.grid(True, which="major", lw=0.3)
    return front


def triangles_text(count: float) -> str:
    """A triangle count in three figures at most: ``80``, ``5.1k``, ``1.3M``."""
    for scale, suffix in ((1e6, "M"), (1e3, "k")):
        if count >= scale:
            return f"{count / scale:.2g}{suffix}" if count < 10 * scale else \
                f"{count / scale:.0f}{suffix}"
    return f"{count:.0f}"


LABEL_PT = 9.5
"""The height (points) each label of the front is given: labels are at least this apart."""


def label_front(ax, front: list[dict]) -> None:
    """Name each run of the front ``method triangles``, right-aligned below-left of it (no
    run lies there: it would beat the front), each at least ``LABEL_PT`` below the last."""
    to_points = 72 / ax.figure.dpi
    last_top = np.inf
    for r in front:
        x, y = ax.transData.transform((r["time_s"], max(r["rms_error_levels"], FLOOR)))
        top = min(y * to_points - 2, last_top - LABEL_PT)
        ax.annotate(f"{r['method']} {triangles_text(r['triangles'])}",
                    (r["time_s"], max(r["rms_error_levels"], FLOOR)), fontsize=7,
                    textcoords="offset points", xytext=(-4, top - y * to_points),
                    ha="right", va="top", color=study_methods()[r["method"]].color,
                    arrowprops={"arrowstyle": "-", "lw": 0.6, "color": "0.3"}
                    if top < y * to_points - 2.5 else None)
        last_top = top


def triangle_ticks(ax, series: dict[str, list[dict]]) -> None:
    """The shared triangle axis ticked at the sweep's counts (``triangles_text``)."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullLocator

    counts = sorted({r["triangles"] for points in series.values() for r in points})
    ax.xaxis.set_major_locator(FixedLocator(counts))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: triangles_text(v)))
    ax.xaxis.set_minor_locator(NullLocator())


def plain_log_ticks(ax) -> None:
    """Log axes labelled at 1, 2, 5 times the powers of ten in plain numbers, minor ticks
    unlabelled."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
        axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:,.6g}"))
        axis.set_minor_formatter(NullFormatter())


FLOOR = 1e-3
"""Where log axes draw exact zeros."""


def failures(rows: list[dict], failure_rows: list[dict], out: Path) -> None:
    """``failures.png``: the failure map, six panels, from the sweep's ``rows`` and the
    ``sweep.failure_map`` rows."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(16, 8.5))

    def series(panel: str) -> Iterator[tuple[str, list[float], list[float]]]:
        return failure_series(failure_rows, panel)

    spread_panel(axes[0, 0], series("fast-phong-spread"))
    for ax, panel, xlabel, ylabel, title in (
            (axes[0, 1], "forward-difference-drift", "span length (pixels)",
             "max drift (levels)", "forward differences: drift along a span"),
            (axes[0, 2], "interpolation-depth-ratio", "far / near depth of a floor quad",
             "max colour error (levels)", "interpolation against depth ratio")):
        for name, x, y in series(panel):
            ax.plot(x, y, "o-", label=name)
        ax.set(xscale="log", yscale="log", xlabel=xlabel, ylabel=ylabel, title=title)
        ax.legend(fontsize=8)
    sweep_panels(axes[1, 0], axes[1, 1], rows)
    flat_panel(axes[1, 2], series("flat-light-distance"))
    fig.tight_layout()
    fig.savefig(out / "failures.png", dpi=110)
    plt.close(fig)


def positive(values: list[float]) -> list[float]:
    """``values`` with zeros (and below) at ``FLOOR``, for log axes."""
    return [v if v > 0 else FLOOR for v in values]


def failure_series(failure_rows: list[dict], panel: str
                   ) -> Iterator[tuple[str, list[float], list[float]]]:
    """Each series of a panel of ``failures.csv``: its name, x and (``positive``) y."""
    names = dict.fromkeys(r["series"] for r in failure_rows if r["panel"] == panel)
    for name in names:
        points = [r for r in failure_rows if r["panel"] == panel and r["series"] == name]
        yield name, [p["x"] for p in points], positive([p["y"] for p in points])


def spread_panel(ax, series: Iterator[tuple[str, list[float], list[float]]]) -> None:
    """fast-phong against Phong over the normals' spread, raw and with the fallback."""
    colors: dict[str, str] = {}
    for name, x, y in series:
        ns = name.split()[0]
        colors.setdefault(ns, f"C{len(colors)}")
        ax.plot(x, y, ":" if "fallback" in name else "-", color=colors[ns], label=name)
    ax.axhline(1.0, color="k", lw=0.6, ls="--")
    ax.set(yscale="log", xlabel="normal spread (degrees)", ylabel="max error (levels)",
           title="fast-phong against Phong: raw, and with the fallback (0 at 1e-3)")
    ax.legend(fontsize=6, ncol=2)


def sweep_panels(mach_ax, highlight_ax, rows: list[dict]) -> None:
    """From the sweep's first scene: Mach bands of the interpolating methods and missed
    highlights of every method, against the triangle count."""
    scene = rows[0]["scene"]
    sweep = by_method(rows, scene)
    for ax, key, methods, ylabel, title in (
            (mach_ax, "mach_band", ("gouraud", "phong", "fast-phong"),
             "Mach-band strength (levels)", f"Mach bands against tessellation ({scene})"),
            (highlight_ax, "highlight_error", tuple(study_methods()), "peak error (levels)",
             "missed highlights: brightest pixel against the exact one")):
        for method in methods:
            ax.plot([r["triangles"] for r in sweep[method]],
                    positive([r[key] for r in sweep[method]]), style(method),
                    color=study_methods()[method].color, label=method)
        ax.set(xscale="log", yscale="log", xlabel="triangles", ylabel=ylabel, title=title)
        ax.legend(fontsize=8)


def flat_panel(ax, series: Iterator[tuple[str, list[float], list[float]]]) -> None:
    """Flat shading of a polyhedron against the light's distance (directional: a line)."""
    for _, x, y in series:
        finite = [(a, b) for a, b in zip(x, y, strict=True) if np.isfinite(a)]
        ax.plot(*zip(*finite, strict=True), "o-", color=METHODS["flat"].color, label="point light")
        ax.axhline(y[x.index(np.inf)], color=METHODS["flat"].color, ls=":",
                   label=f"directional light: {y[x.index(np.inf)]:.1g}")
    ax.set(xscale="log", yscale="log", xlabel="light distance (circumradii)",
           ylabel="max error (levels)", title="flat shading of an icosahedron")
    ax.legend(fontsize=8)


def contact_sheet(out: Path, settings: StudySettings, level: int = 3) -> None:
    """``contact-sheet.png``: the first scene at ``level`` by every method, with the error
    maps (levels) below."""
    plt = pyplot()
    scene = settings.scenes[0] if settings.scenes else SCENES[0]
    size = settings.size
    labels = list(study_methods())
    fig, axes = plt.subplots(2, len(labels), figsize=(3.2 * len(labels), 6.6))
    exact = None
    for k, method in enumerate(labels):
        row, image, exact = measure(scene, level, method, size, 1, exact)
        reference = exact[0]
        axes[0, k].imshow(srgb_encode(image))
        axes[0, k].set_title(f"{method}\n{row['triangles']} triangles", fontsize=9)
        shown = axes[1, k].imshow(np.abs(image - reference).max(axis=2) * 255, cmap="magma",
                                  vmin=0, vmax=8)
        axes[1, k].set_title(f"max {row['max_error_levels']:.1f}, "
                             f"rms {row['rms_error_levels']:.2f} levels", fontsize=9)
        for ax in axes[:, k]:
            ax.set_axis_off()
    fig.colorbar(shown, ax=axes[1].tolist(), shrink=0.8, label="error (levels)")
    fig.savefig(out / "contact-sheet.png", dpi=110)
    plt.close(fig)

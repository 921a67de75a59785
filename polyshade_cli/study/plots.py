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
    """``speed-vs-accuracy.png`` and ``.svg``: a panel per scene."""
    plt = pyplot()
    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    fig, axes = plt.subplots(1, len(scenes), figsize=(5.5 * len(scenes), 4.5), squeeze=False)
    for ax, scene in zip(axes[0], scenes, strict=True):
        for method, series in by_method(rows, scene).items():
            t = [r["time_s"] for r in series]
            e = [max(r["rms_error_levels"], 1e-3) for r in series]
            ax.plot(t, e, style(method), color=study_methods()[method].color, label=method)
            for r, x, y in zip(series, t, e, strict=True):
                if method == "phong":
                    ax.annotate(f"{int(r['triangles'])}", (x, y), fontsize=7,
                                textcoords="offset points", xytext=(4, 4))
        ax.set(xscale="log", yscale="log", xlabel="render time (s, raster + shade)",
               ylabel="RMS error (8-bit levels)", title=scene)
        ax.axhline(1.0, color="k", lw=0.5, ls=":")
        ax.grid(True, which="both", lw=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    for ext in ("png", "svg"):
        fig.savefig(out / f"speed-vs-accuracy.{ext}", dpi=110)
    plt.close(fig)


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

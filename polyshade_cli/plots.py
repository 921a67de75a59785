"""The study's pictures (matplotlib, imported only here: ``pip install 'polyshade[study]'``).

``speed-vs-accuracy``: time against RMS error, one curve per method over tessellations.
``failures``: where each method breaks, from the study's rows and from direct measurements
of the Fast Phong mathematics. ``contact-sheet``: one scene by every method, with error maps.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from polyshade_cli import fastphong
from polyshade_cli.shade import KERNELS
from polyshade_cli.study import SCENES, StudySettings, measure

COLORS = {"flat": "tab:gray", "gouraud": "tab:blue", "phong": "tab:green",
          "fast-phong": "tab:red"}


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
    return {m: sorted((r for r in rows if r["method"] == m), key=lambda r: r["triangles"])
            for m in KERNELS}


def speed_vs_accuracy(rows: list[dict], out: Path) -> None:
    """``speed-vs-accuracy.png`` and ``.svg``: a panel per scene."""
    plt = pyplot()
    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    fig, axes = plt.subplots(1, len(scenes), figsize=(5.5 * len(scenes), 4.5), squeeze=False)
    for ax, scene in zip(axes[0], scenes, strict=True):
        for method, series in by_method(rows, scene).items():
            t = [r["time_s"] for r in series]
            e = [max(r["rms_error_levels"], 1e-3) for r in series]
            ax.plot(t, e, "o-", color=COLORS[method], label=method)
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


def fast_phong_spread_errors(spreads_deg: np.ndarray, ns: float) -> np.ndarray:
    """The raw fast-phong error (of full intensity, diffuse 0.5 + specular 0.5 at ``ns``)
    over a triangle whose corner normals are tilted symmetrically, against the largest
    pairwise angle ``spreads_deg``; the light sits on a corner's normal."""
    errors = []
    m = 40
    bary = np.array([(p, q, m - p - q) for p in range(m + 1) for q in range(m + 1 - p)]) / m
    x, y = bary[:, 1:2] - 1 / 3, bary[:, 2:3] - 1 / 3
    for spread in np.radians(spreads_deg):
        tilt = np.arcsin(min(np.sin(spread / 2) / np.sin(np.radians(60)), 1.0))
        phi = np.radians([90.0, 210.0, 330.0])
        normals = np.stack([np.sin(tilt) * np.cos(phi), np.sin(tilt) * np.sin(phi),
                            np.full(3, np.cos(tilt))], axis=1)
        a, b, c = fastphong.barycentric_normals(normals[:, :, None])
        radicand = fastphong.radicand(a, b, c)
        u = normals[1][:, None]
        numerator = np.stack([fastphong.dot3(u, v) for v in (a, b, c)])
        t = fastphong.taylor_coefficients(numerator, radicand)
        approx = np.clip(fastphong.evaluate(t, x, y), 0, 1)
        exact = np.clip(fastphong.exact_cosine(numerator, radicand, x, y), 0, 1)
        errors.append(np.abs(0.5 * (approx - exact) + 0.5 * (approx ** ns - exact ** ns))
                      .max())
    return np.array(errors)


def failures(rows: list[dict], out: Path) -> None:
    """``failures.png``: the failure map."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(11, 8.5))
    ax = axes[0, 0]
    spreads = np.linspace(2, 60, 30)
    for ns in (1.0, 10.0, 50.0, 200.0):
        ax.plot(spreads, fastphong_levels(fast_phong_spread_errors(spreads, ns)),
                label=f"raw, ns={ns:g}")
    ax.axhline(1.0, color="k", ls="--", lw=0.8, label="--fps-tolerance (1 level): fallback")
    ax.set(yscale="log", xlabel="normal spread (degrees)", ylabel="max error (levels)",
           title="fast-phong: Taylor error against normal spread")
    ax.legend(fontsize=7)
    ax = axes[0, 1]
    lengths = np.array([16, 64, 256, 1024, 4096])
    rng = np.random.default_rng(0)
    for dtype in (np.float32, np.float64):
        drift = []
        for n in lengths:
            k = np.arange(n) / (n - 1)
            r = rng.normal(size=(3, 64))
            start, p, q = r[0] * 0.1 + 0.5, r[1] * 0.1 / (n - 1), r[2] * 0.1 / (n - 1) ** 2
            walked = fastphong.forward_difference(start.astype(dtype), (p + q).astype(dtype),
                                                  (2 * q).astype(dtype), n, dtype=dtype)
            exact = start[:, None] + p[:, None] * k * (n - 1) + q[:, None] * (k * (n - 1)) ** 2
            drift.append(np.abs(walked - exact).max() * 255)
        ax.plot(lengths, np.maximum(drift, 1e-12), "o-", label=np.dtype(dtype).name)
    ax.set(xscale="log", yscale="log", xlabel="span length (pixels)",
           ylabel="max drift (levels)", title="forward differences: drift along a span")
    ax.legend(fontsize=8)
    scene = rows[0]["scene"]
    series = by_method(rows, scene)
    ax = axes[1, 0]
    for method in ("gouraud", "phong", "fast-phong"):
        ax.plot([r["triangles"] for r in series[method]],
                [max(r["mach_band"], 1e-3) for r in series[method]], "o-",
                color=COLORS[method], label=method)
    ax.set(xscale="log", yscale="log", xlabel="triangles", ylabel="Mach-band strength (levels)",
           title=f"Mach bands against tessellation ({scene})")
    ax.legend(fontsize=8)
    ax = axes[1, 1]
    for method in KERNELS:
        ax.plot([r["triangles"] for r in series[method]],
                [max(r["highlight_error"], 1e-3) for r in series[method]], "o-",
                color=COLORS[method], label=method)
    ax.set(xscale="log", yscale="log", xlabel="triangles", ylabel="peak error (levels)",
           title="missed highlights: brightest pixel against the exact one")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "failures.png", dpi=110)
    plt.close(fig)


def fastphong_levels(errors: np.ndarray) -> np.ndarray:
    """Errors of full intensity in 8-bit levels, floored for log axes."""
    return np.maximum(errors * 255, 1e-4)


def contact_sheet(out: Path, settings: StudySettings, level: int = 3) -> None:
    """``contact-sheet.png``: the first scene at ``level`` by every method, with the error
    maps (levels) below."""
    plt = pyplot()
    study = settings.scenes[0] if settings.scenes else SCENES[0]
    size = settings.sizes[0]
    fig, axes = plt.subplots(2, len(KERNELS), figsize=(3.2 * len(KERNELS), 6.6))
    exact = None
    for k, method in enumerate(KERNELS):
        row, image, exact = measure(study, level, method, size, 1, exact)
        reference = exact[0]
        axes[0, k].imshow(np.clip(image, 0, 1) ** (1 / 2.2))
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

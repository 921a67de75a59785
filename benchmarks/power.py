"""The specular power for Fast Phong: exact (repeated squaring, np.power) against a lookup
table restricted to [eps^(1/ns), 1], as the issue asks to measure. Run with
``.venv/bin/python benchmarks/power.py``."""

from __future__ import annotations

import time

import numpy as np

from polyshade_cli.shading.illumination import power

PIXELS = 672_212  # the 80k icosphere's visible pixels at 1024x1024
EPS = 1.0 / 1024.0


def table_power(x: np.ndarray, ns: float, entries: int) -> np.ndarray:
    """x^ns (N,) from a nearest-entry table over [EPS^(1/ns), 1], 0 below it."""
    lo = EPS ** (1.0 / ns)
    table = (np.linspace(lo, 1.0, entries) ** ns).astype(np.float32)
    index = np.clip(np.rint((x - lo) * ((entries - 1) / (1.0 - lo))), 0, entries - 1)
    return np.where(x < lo, np.float32(0.0), np.take(table, index.astype(np.int32)))


def median_ms(f, repeats: int = 15) -> float:
    f()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        f()
        times.append(time.perf_counter() - start)
    return 1000.0 * float(np.median(times))


def main() -> None:
    x = np.random.default_rng(0).random(PIXELS, dtype=np.float32)
    print(f"# {PIXELS} float32 values; median ms; table error against float64 x**ns")
    for ns in (10.0, 40.0, 200.0):
        exact = x.astype(np.float64) ** ns
        rows = [("repeated squaring", lambda n=ns: power(x, n)),
                ("np.power", lambda n=ns: np.power(x, np.float32(n)))]
        for entries in (1024, 4096):
            rows.append((f"table {entries}", lambda e=entries, n=ns: table_power(x, n, e)))
        for name, f in rows:
            error = float(np.abs(f() - exact).max())
            print(f"ns={ns:<5g} {name:<18} {median_ms(f):7.2f} ms  max error {error:.2e}")


if __name__ == "__main__":
    main()

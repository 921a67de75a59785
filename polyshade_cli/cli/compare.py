"""``polyshade compare A B``: how far apart two images are, in 8-bit levels.

For a Makefile's regression check: the largest and the RMS difference of the colour channels
(those of R, G, B and A that both images hold, ``io.image.read_levels``), how many pixels
differ by more than a threshold, and a heat map of the difference."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from polyshade_cli.errors import InputError
from polyshade_cli.io.image import read_levels


@dataclass(frozen=True)
class Difference:
    """How far apart two images are.

    Attributes
    ----------
    max_levels : the largest difference of one channel of one pixel, in 8-bit levels (inf
        where one image holds a non-finite value the other does not).
    rms_levels : the root mean square of the differences of all channels and pixels.
    over : how many pixels differ by more than ``threshold`` in some channel.
    pixels : how many pixels the images have.
    threshold : the threshold, in 8-bit levels.
    channels : the channels compared.
    per_pixel : (H, W) float64 the largest difference of each pixel's channels.
    """

    max_levels: float
    rms_levels: float
    over: int
    pixels: int
    threshold: float
    channels: tuple[str, ...]
    per_pixel: np.ndarray

    def report(self) -> dict:
        """The JSON report (``per_pixel`` left out; inf as the string "inf")."""
        def number(x: float) -> float | str:
            return x if np.isfinite(x) else "inf"

        return {"max_levels": number(self.max_levels), "rms_levels": number(self.rms_levels),
                "over": self.over, "pixels": self.pixels, "threshold": self.threshold,
                "channels": list(self.channels), "differ": self.max_levels > self.threshold}

    def line(self) -> str:
        """One line for people: ``max 3.00 levels, RMS 0.012, 5 of 4,096 pixels over 1``."""
        return (f"max {self.max_levels:.2f} levels, RMS {self.rms_levels:.3f}, {self.over:,} "
                f"of {self.pixels:,} pixels over {self.threshold:g}")


def compare_images(first: Path, second: Path, threshold: float) -> Difference:
    """Compare two images of sRGB levels (PNG, TIFF, JPEG) or two EXRs, of one size
    (``Difference``).

    Raises
    ------
    InputError
        A file that cannot be read, images of different sizes, an EXR against another
        format (their levels measure different things: linear against sRGB-encoded
        values), or no colour channel in common.
    """
    if (first.suffix.lower() == ".exr") != (second.suffix.lower() == ".exr"):
        raise InputError(f"{first}, {second}: an EXR (linear values) against sRGB levels: "
                         "compare an EXR with an EXR")
    a, channels_a = read_levels(first)
    b, channels_b = read_levels(second)
    if a.shape[:2] != b.shape[:2]:
        raise InputError(f"{first}, {second}: sizes differ ({a.shape[1]}x{a.shape[0]} and "
                         f"{b.shape[1]}x{b.shape[0]})")
    channels = tuple(c for c in channels_a if c in channels_b)
    if not channels:
        raise InputError(f"{first}, {second}: no colour channel in common")
    a = a[..., [channels_a.index(c) for c in channels]]
    b = b[..., [channels_b.index(c) for c in channels]]
    with np.errstate(invalid="ignore"):
        diff = np.abs(a - b)
    diff[a == b] = 0.0  # the same infinity in both
    diff[np.isnan(diff)] = np.inf
    per_pixel = diff.max(axis=2)
    with np.errstate(over="ignore", invalid="ignore"):
        rms = float(np.sqrt(np.mean(diff * diff))) if diff.size else 0.0
    return Difference(max_levels=float(per_pixel.max(initial=0.0)), rms_levels=rms,
                      over=int((per_pixel > threshold).sum()), pixels=int(per_pixel.size),
                      threshold=threshold, channels=channels, per_pixel=per_pixel)


def heat_map(per_pixel: np.ndarray, threshold: float) -> np.ndarray:
    """(H, W, 3) uint8 of a difference (H, W) in levels: black where the images agree, red
    rising to full at ``threshold`` (at least one level), then yellow rising to full at
    twice it: the pixels over the threshold show yellow."""
    scale = max(threshold, 1.0)
    ratio = np.nan_to_num(per_pixel / scale, posinf=2.0)
    out = np.zeros((*per_pixel.shape, 3), dtype=np.uint8)
    out[..., 0] = np.rint(np.clip(ratio, 0.0, 1.0) * 255)
    out[..., 1] = np.rint(np.clip(ratio - 1.0, 0.0, 1.0) * 255)
    return out

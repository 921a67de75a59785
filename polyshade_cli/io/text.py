"""Numbers from lines of text, by NumPy's C parser (shared by the OBJ and PLY readers)."""

from __future__ import annotations

import warnings

import numpy as np


def read_rows(lines: list[str], dtype: type, **options) -> np.ndarray | None:
    """Parse rows of numbers with ``np.loadtxt``.

    Parameters
    ----------
    lines : list of str, (N,)
        One row per line.
    dtype : type
        The NumPy type of the numbers.
    **options
        Passed on to ``np.loadtxt`` (``usecols``, ``comments``...).

    Returns
    -------
    (N, k) array of ``dtype`` or None
        None if the lines are not numbers, not all of one length or empty.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # "input contained no data" is a UserWarning
        try:
            return np.loadtxt(lines, dtype=dtype, ndmin=2, **options)
        except (ValueError, OverflowError, UserWarning):
            return None


def is_ascii_number(word: str) -> bool:
    """Whether NumPy reads ``word`` as a float (spelled in ASCII, without underscores)."""
    if not word.isascii() or "_" in word:
        return False
    try:
        np.float64(word)
    except ValueError:
        return False
    return True

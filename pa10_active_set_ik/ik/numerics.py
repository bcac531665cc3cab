# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Small kernels of the solver's steps, on numpy's public API and on Python floats.

The steps are a handful of operations on 3- to 7-element arrays, where the Python overhead of
numpy's wrappers costs more than the arithmetic (benchmarks/README.md has the figures).

* :func:`clip`: ``ndarray.clip``, the same ufunc as ``np.clip`` with fewer Python layers.
* :func:`solve`: a symmetric positive definite system, every system the solver solves (damped
  or regularised Gram matrices). Three rows (a position target) by Cholesky on Python floats,
  close to numpy's LAPACK kernel and without ``np.linalg.solve``'s ``errstate`` context,
  which costs several times the work; more rows through ``np.linalg.solve``. Contract: NaN
  instead of an exception where the matrix is not positive definite (3 rows) or singular,
  which every caller treats as a failed step.
* :func:`gram3` and :func:`solve3`: the same for three task rows held as Python floats, for
  the working-set passes of the box QP and of the posture, which stay in floats between
  passes: the Gram matrix of the free columns with its right-hand side, and its solve.
"""

from collections.abc import Iterable, Sequence
import math

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def clip(values: Array, lower: Array | float, upper: Array | float) -> Array:
    """Return ``values`` clipped into [lower, upper] element by element, as np.clip does."""
    return values.clip(lower, upper)


def solve(matrix: Array, rhs: Array) -> Array:
    """
    Return x with ``matrix`` x = ``rhs``; a 2-D ``rhs`` (k, m) is k right-hand sides, by row.

    ``matrix`` (m, m) must be symmetric; NaN where it is not positive definite (m = 3) or is
    singular.
    """
    if len(matrix) != 3:
        try:
            return np.asarray(np.linalg.solve(matrix, rhs.T).T, np.float64)   # 2-D rhs: by column
        except np.linalg.LinAlgError:
            return np.full(rhs.shape, np.nan)
    factor = _cholesky3(matrix.tolist())
    if factor is None:
        return np.full(rhs.shape, np.nan)
    if rhs.ndim == 1:
        return np.array(_substitute3(factor, *rhs.tolist()))
    return np.array([_substitute3(factor, *row) for row in rhs.tolist()]).reshape(rhs.shape)


def gram3(columns: Iterable[Sequence[float]], held: Iterable[object], values: Iterable[float],
          base: Sequence[float]) -> tuple[tuple[float, ...], tuple[float, float, float]]:
    """
    Return the systems of a working set with three task rows, on Python floats.

    (g00, g10, g11, g20, g21, g22), the lower triangle of the sum of c c^T over the columns c
    whose ``held`` flag is false (J_F J_F^T), and ``base`` + the sum of c x over the nonzero
    ``values`` x (base + J x).
    """
    g00 = g10 = g11 = g20 = g21 = g22 = 0.0
    r0, r1, r2 = base
    for (a, b, c), is_held, x in zip(columns, held, values):
        if not is_held:
            g00 += a * a
            g10 += b * a
            g11 += b * b
            g20 += c * a
            g21 += c * b
            g22 += c * c
        if x:
            r0 += a * x
            r1 += b * x
            r2 += c * x
    return (g00, g10, g11, g20, g21, g22), (r0, r1, r2)


def solve3(matrix: Sequence[Sequence[float]], r1: float, r2: float,
           r3: float) -> tuple[float, float, float]:
    """Return x with ``matrix`` x = r, for a symmetric 3x3 of Python floats; NaN if not PD."""
    factor = _cholesky3(matrix)
    if factor is None:
        return math.nan, math.nan, math.nan
    return _substitute3(factor, r1, r2, r3)


def _cholesky3(rows: Sequence[Sequence[float]]) -> tuple[float, ...] | None:
    """Return L (l11, l21, l31, l22, l32, l33) with L L^T = the 3x3 matrix, or None if not PD."""
    (a, b, c), (_, e, f), (_, _, i) = rows          # the upper triangle
    if not a > 0.0:
        return None
    l11 = math.sqrt(a)
    l21, l31 = b / l11, c / l11
    pivot = e - l21 * l21
    if not pivot > 0.0:
        return None
    l22 = math.sqrt(pivot)
    l32 = (f - l31 * l21) / l22
    pivot = i - l31 * l31 - l32 * l32
    if not pivot > 0.0:
        return None
    return l11, l21, l31, l22, l32, math.sqrt(pivot)


def _substitute3(factor: tuple[float, ...], r1: float, r2: float,
                 r3: float) -> tuple[float, float, float]:
    """Return x with L L^T x = r: forward substitution for y = L^-1 r, back for x = L^-T y."""
    l11, l21, l31, l22, l32, l33 = factor
    y1 = r1 / l11
    y2 = (r2 - l21 * y1) / l22
    y3 = (r3 - l31 * y1 - l32 * y2) / l33
    x3 = y3 / l33
    x2 = (y2 - l32 * x3) / l22
    return (y1 - l21 * x2 - l31 * x3) / l11, x2, x3


__all__ = ['clip', 'gram3', 'solve', 'solve3']

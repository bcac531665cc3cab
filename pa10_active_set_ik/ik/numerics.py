# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Small kernels of the solver's steps: numpy's own, without the Python layers around them.

:func:`clip`, :func:`solve`, :func:`solve_rows` and :func:`concatenate` are numpy's private
kernels, checked at import against the public functions (:data:`PUBLIC`, which take their
place if they differ);
:func:`gram3` and :func:`solve3` hold three task rows as Python floats (doc/design.md,
"numpy's own kernels behind `ik/numerics.py`").
"""

from collections.abc import Callable, Iterable, Sequence
import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


class Kernels(NamedTuple):
    """One implementation of each array kernel: :data:`PRIVATE` or :data:`PUBLIC`."""

    clip: Callable[[Array, Array | float, Array | float], Array]
    solve: Callable[[Array, Array], Array]
    solve_rows: Callable[[Array, Array], Array]
    concatenate: Callable[[Sequence[Array]], Array]


def _public_clip(values: Array, lower: Array | float, upper: Array | float) -> Array:
    """Return ``values`` clipped into [lower, upper] element by element, as np.clip does."""
    return values.clip(lower, upper)


def _public_solve(matrix: Array, rhs: Array) -> Array:
    """Return x with ``matrix`` x = ``rhs`` (m,) by np.linalg.solve, or NaN if singular."""
    try:
        return np.asarray(np.linalg.solve(matrix, rhs), np.float64)
    except np.linalg.LinAlgError:
        return np.full(rhs.shape, np.nan)


def _public_solve_rows(matrix: Array, rhs: Array) -> Array:
    """Return X with ``matrix`` X^T = ``rhs``^T (k right-hand sides by row), NaN if singular."""
    try:
        return np.asarray(np.linalg.solve(matrix, rhs.T).T, np.float64)
    except np.linalg.LinAlgError:
        return np.full(rhs.shape, np.nan)


PUBLIC = Kernels(_public_clip, _public_solve, _public_solve_rows, np.concatenate)


def _private() -> Kernels | None:
    """Return numpy's private kernels if they are there and work as the public ones, else None."""
    try:
        from numpy._core.umath import clip as clip_ufunc  # type: ignore[attr-defined]
        from numpy.linalg._umath_linalg import solve as solve_columns, solve1
        # np.concatenate's C function, without the __array_function__ dispatch in front of it.
        from numpy._core._multiarray_umath import concatenate  # type: ignore[import-not-found]
    except ImportError:
        return None

    def solve_rows(matrix: Array, rhs: Array) -> Array:
        return solve_columns(matrix, rhs.T).T

    kernels = Kernels(clip_ufunc, solve1, solve_rows, concatenate)
    probe = np.array([[4.0, 2.0, 0.0], [2.0, 5.0, 1.0], [0.0, 1.0, 3.0]])
    rhs = np.array([1.0, -2.0, 0.5])
    try:
        agree = all(np.array_equal(getattr(kernels, name)(*args), getattr(PUBLIC, name)(*args))
                    for name, args in (('clip', (rhs, -1.0, 0.75)), ('solve', (probe, rhs)),
                                       ('solve_rows', (probe, np.vstack((rhs, 2.0 * rhs)))),
                                       ('concatenate', ((rhs, probe[0]),))))
    except (TypeError, ValueError):
        return None
    return kernels if agree else None


PRIVATE = _private()
clip, solve, solve_rows, concatenate = PRIVATE or PUBLIC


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


__all__ = ['Array', 'clip', 'concatenate', 'gram3', 'Kernels', 'PRIVATE', 'PUBLIC', 'solve',
           'solve3', 'solve_rows']

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Two numpy kernels without the Python wrappers around them, behind public fallbacks.

The solver's steps are a handful of operations on 3- to 7-element arrays, where the wrappers'
Python overhead costs more than the arithmetic (benchmarks/README.md has the figures). Both
kernels are numpy's own, reached through private modules; if a numpy release moves them, the
public function takes over with the same contract, which test/unit/test_numerics.py checks.

* :func:`clip`: the ufunc behind ``np.clip`` (the wrapper only adds argument handling).
* :func:`solve`: the gufunc behind ``np.linalg.solve``, without its ``errstate`` context.
  Contract: it returns NaN (with a RuntimeWarning) for a singular matrix instead of raising
  LinAlgError. The solver only solves positive definite systems (damped Gram matrices), and
  every caller treats a NaN result as a failed step.
"""

import numpy as np
from numpy.typing import NDArray


def _public_solve(matrix: NDArray[np.float64], rhs: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return np.linalg.solve(matrix, rhs), or NaN where it finds the matrix singular."""
    try:
        return np.asarray(np.linalg.solve(matrix, rhs), dtype=np.float64)
    except np.linalg.LinAlgError:
        return np.full(np.shape(rhs), np.nan)


try:
    from numpy._core.umath import clip  # type: ignore[attr-defined]
except ImportError:  # pragma: no cover - a numpy without the private module
    clip = np.clip

try:
    from numpy.linalg._umath_linalg import solve1 as solve
except ImportError:  # pragma: no cover - a numpy without the private module
    solve = _public_solve  # type: ignore[assignment, misc]

__all__ = ['clip', 'solve']

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The coupled step: a box-constrained damped least-squares problem, solved exactly.

    minimise 1/2 ||J d + e||_W^2 + 1/2 mu ||d||^2  subject to  lower <= d <= upper

The method, its KKT conditions and its working-set passes: doc/design.md, "The coupled step".
"""

from collections.abc import Sequence
from functools import lru_cache
import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from .bounds import Side
from .numerics import Array, gram3, solve as _solve, solve3
from ..exceptions import ConfigError

FREE, LOWER, UPPER = int(Side.FREE), int(Side.LOWER), int(Side.UPPER)   # in working sets
EXCHANGES = 4   # primal-dual passes before the primal loop (_exchange)


class CoupledStep(NamedTuple):
    """
    Result of :meth:`CoupledStepSolver.solve`.

    Attributes
    ----------
    step
        The step d (n,).
    held
        The ``Side`` of each joint (int8, n): -1 at its lower bound, 0 free, +1 upper.
    multipliers
        The KKT multiplier (>= 0) of each held bound, 0 for a free joint (n,).
    passes
        The working-set solves done.
    optimal
        False only if ``max_passes`` stopped the loop; ``step`` is then feasible
        and no worse than d = 0, but not the minimiser.

    """

    step: Array
    held: NDArray[np.int8]
    multipliers: NDArray[np.floating]
    passes: int
    optimal: bool


class CoupledStepSolver:
    """
    Exact solver of the coupled step for one diagonal weight W = diag(weights).

    Parameters
    ----------
    weights
        The task rows' weights w (m,), positive and finite.
    max_passes
        The most working-set solves of a step (default 4 n + 4).

    Raises
    ------
    ConfigError
        Weights that are not positive finite values.

    """

    def __init__(self, weights: Sequence[float], max_passes: int | None = None):
        values = np.array(weights, dtype=float)
        if values.ndim != 1 or not np.all(np.isfinite(values)) or np.any(values <= 0):
            raise ConfigError(f'weights must be a vector of positive finite values, got {values}')
        self.weights = values
        self._inverse_weights = np.diag(1.0 / values)
        self.max_passes = max_passes

    def solve(self, jacobian: Array, error: Array, damping: float, lower: Array, upper: Array,
              held: NDArray[np.int8] | None = None) -> CoupledStep:
        """
        Minimise 1/2 ||J d + e||_W^2 + 1/2 damping ||d||^2 subject to lower <= d <= upper.

        The arrays are not validated: this runs every iteration, and callers check their
        input once.

        Parameters
        ----------
        jacobian
            J (m, n), m = len(weights).
        error
            e (m,).
        damping
            mu > 0.
        lower, upper
            The bounds (n,), lower <= 0 <= upper.
        held
            A previous result's ``held``, to warm-start the working set, or None.

        Returns
        -------
        CoupledStep
            The step, its working set and multipliers.

        Raises
        ------
        ConfigError
            A damping that is not positive.

        """
        if not damping > 0.0:
            raise ConfigError(f'damping must be positive, got {damping}')
        n = jacobian.shape[1]
        limit = 4 * n + 4 if self.max_passes is None else self.max_passes
        passes = 0
        if held is None or not np.count_nonzero(held):
            # Unconstrained step first: with no bound in the way it is the answer.
            candidate = -self.unconstrained(jacobian, error, damping)[0]
            if not outside(candidate, lower, upper):
                return CoupledStep(candidate, np.zeros(n, np.int8), np.zeros(n), 1, True)
            passes = 1
            if passes >= limit:
                return self._stopped(jacobian, error, damping, np.zeros(n), np.zeros(n, np.int8),
                                     passes)
            # Otherwise the bounds it crosses are the first guess of the working set.
            held = (candidate > upper).astype(np.int8) - (candidate < lower)
        problem = _problem(jacobian, error, damping, self._inverse_weights, lower, upper)
        exchanged, sides, passes = _exchange(problem, held.tolist(), passes, limit)
        if exchanged is not None:
            return exchanged
        if passes >= limit:
            return self._stopped(jacobian, error, damping, np.zeros(n), np.zeros(n, np.int8),
                                 passes)
        return self._primal(problem, sides, passes, limit)

    def _primal(self, problem: '_Problem', sides: list[int], passes: int,
                limit: int) -> CoupledStep:
        """Return the minimiser by primal active-set passes from the working set ``sides``."""
        current = _bounded(sides, problem.lows, problem.highs)   # feasible: free joints at 0
        while True:
            passes += 1
            solution, t = problem.on_working_set(sides)
            # Walk towards the solution until the first free joint meets a bound, if one does.
            k, bound, alpha, bound_side = first_blocking(current, solution, problem.lows,
                                                         problem.highs)
            if k >= 0:
                current = [c + alpha * (t - c) for c, t in zip(current, solution)]
                current[k] = bound
                sides[k] = bound_side
            else:
                current = solution
                worst = max(t)
                # Negligible against the scale of v = J^T y (|e| / mu): rounding, not a pull.
                if worst <= 0.0 or worst <= problem.rounding(t):
                    return problem.result(current, sides, t, passes)
                sides[t.index(worst)] = FREE
            if passes >= limit:
                return self._stopped(problem.jacobian, problem.error, problem.damping,
                                     np.array(current), np.array(sides, np.int8), passes)

    def unconstrained(self, jacobian: Array, error: Array,
                      damping: float) -> tuple[Array, Array]:
        """
        Return (v, G) of the unconstrained minimiser d = -v of phi: v = J^T y, G y = e.

        G = J J^T + mu W^-1; one m x m solve (the push-through form of doc/design.md, "The
        coupled step"), no checks: ``damping`` must be positive. G serves :meth:`hold`.
        """
        jt = jacobian.T
        gram = jacobian.dot(jt) + damping * self._inverse_weights
        return jt.dot(_solve(gram, error)), gram

    def hold(self, jacobian: Array, error: Array, gram: Array, joints: list[int],
             values: list[float]) -> tuple[Array, list[float]] | None:
        """
        Return (v', r_A / mu) for the working set {``joints`` at ``values``}, or None if singular.

        The minimiser of phi with d_k = b_k (``values``) for the joints k in A = ``joints``, the
        others free (their bounds are not looked at), is d_F = -v'_F; r_A is phi's gradient
        there, one value per held joint. ``gram`` is :meth:`unconstrained`'s G = J J^T +
        mu W^-1: holding A takes its columns J_A out of it and onto the right-hand side, so
        G_F = G - J_A J_A^T, G_F y = e + J_A b_A and v' = J^T y (one m x m solve whatever A);
        finally r_A / mu = v'_A + b_A.
        """
        columns = jacobian.T
        # Rows of J^T taken, then turned back: J_A column-major, as indexing J[:, A] gives it
        # (the layout decides BLAS's path through the products), at half that indexing's cost.
        held_columns = columns.take(joints, axis=0).T
        y = _solve(gram - held_columns.dot(held_columns.T),
                   error + held_columns.dot(np.array(values)))
        if not math.isfinite(y.dot(y)):
            return None
        v = columns.dot(y)
        return v, [v.item(k) + b for k, b in zip(joints, values)]

    def _stopped(self, jacobian: Array, error: Array, damping: float, current: Array,
                 side: NDArray[np.int8], passes: int) -> CoupledStep:
        """Return the pass-limited result: the current iterate, or d = 0 if that is better."""
        residual = jacobian.dot(current) + error
        if residual @ (self.weights * residual) + damping * (current @ current) > (
                error @ (self.weights * error)):
            current, side = np.zeros_like(current), np.zeros_like(side)
            residual = error
        gradient = jacobian.T.dot(self.weights * residual) + damping * current
        return CoupledStep(current, side, gradient * -side, passes, False)


class _Problem:
    """One solve's data and its working-set solve by numpy's products (any number of rows)."""

    def __init__(self, jacobian: Array, error: Array, damping: float, inverse_weights: Array,
                 lower: Array, upper: Array):
        self.jacobian, self.error, self.damping = jacobian, error, damping
        self.lows, self.highs = lower.tolist(), upper.tolist()
        self._regulariser = damping * inverse_weights       # mu W^-1

    def on_working_set(self, sides: list[int]) -> tuple[list[float], list[float]]:
        """
        Return (d, t): the minimiser on the working set ``sides`` and t = -lambda / mu.

        d is each held joint's bound and -v on the free ones, v = J^T y; on the held joints
        t = (v + d) side, 0 on the free ones (doc/design.md, "The coupled step").
        """
        values = _bounded(sides, self.lows, self.highs)
        v = self._pulls(sides, values)
        return ([x if s else -v_i for v_i, x, s in zip(v, values, sides)],
                [(v_i + x) * s for v_i, x, s in zip(v, values, sides)])

    def _pulls(self, sides: list[int], values: list[float]) -> list[float]:
        """Return v = J^T y, (J_F J_F^T + mu W^-1) y = e + J_A b_A, for a working set."""
        keep = np.array([0.0 if s else 1.0 for s in sides])
        jacobian = self.jacobian
        y = _solve((jacobian * keep).dot(jacobian.T) + self._regulariser,
                   self.error + jacobian.dot(np.array(values)))
        return jacobian.T.dot(y).tolist()

    def rounding(self, t: list[float]) -> float:
        """Return the scale below which t = -lambda / mu is rounding, not a pull: v's, |e| / mu."""
        return 1e-12 * (max(map(abs, self.error.tolist())) / self.damping + max(map(abs, t)))

    def result(self, d: list[float], sides: list[int], t: list[float],
               passes: int) -> CoupledStep:
        """Return the minimiser d of working set ``sides``, with its multipliers -mu t."""
        return CoupledStep(np.array(d), np.array(sides, np.int8),
                           -self.damping * np.array(t), passes, True)


class _FloatProblem(_Problem):
    """
    A problem of three task rows, its working-set solve on Python floats.

    The same solve as :class:`_Problem`'s, to rounding, without numpy's per-call overhead
    (benchmarks/README.md, "Fast paths kept").
    """

    def __init__(self, jacobian: Array, error: Array, damping: float, inverse_weights: Array,
                 lower: Array, upper: Array):
        self.jacobian, self.error, self.damping = jacobian, error, damping
        self.lows, self.highs = lower.tolist(), upper.tolist()
        self._columns = jacobian.T.tolist()
        self._diagonal = [damping * w for w in inverse_weights.diagonal().tolist()]   # mu / w
        self._errors = error.tolist()

    def _pulls(self, sides: list[int], values: list[float]) -> list[float]:
        """Return :meth:`_Problem._pulls`'s v by a 3 x 3 Cholesky solve on floats."""
        (g00, g10, g11, g20, g21, g22), (r0, r1, r2) = gram3(self._columns, sides, values,
                                                             self._errors)
        w0, w1, w2 = self._diagonal
        y0, y1, y2 = solve3(((g00 + w0, g10, g20), (g10, g11 + w1, g21),
                             (g20, g21, g22 + w2)), r0, r1, r2)
        return [a * y0 + b * y1 + c * y2 for a, b, c in self._columns]


def _problem(jacobian: Array, error: Array, damping: float, inverse_weights: Array,
             lower: Array, upper: Array) -> _Problem:
    """Return the problem of :meth:`CoupledStepSolver.solve`'s arguments: floats for 3 rows."""
    kind = _FloatProblem if len(error) == 3 else _Problem
    return kind(jacobian, error, damping, inverse_weights, lower, upper)


def _exchange(problem: _Problem, sides: list[int], passes: int,
              limit: int) -> tuple[CoupledStep | None, list[int], int]:
    """
    Return (the minimiser or None, a working set, passes) after up to EXCHANGES exchanges.

    Primal-dual active-set passes: each changes at once every joint that breaks a KKT
    condition; a working set that stands is the minimiser (doc/design.md, "The coupled step").
    """
    lows, highs = problem.lows, problem.highs
    for _ in range(min(EXCHANGES, limit - passes)):
        passes += 1
        candidate, t = problem.on_working_set(sides)
        worst = max(t)
        threshold = math.inf if worst <= 0.0 else problem.rounding(t)
        changed = [(0 if t_i > threshold else s) if s else
                   (UPPER if c > high else LOWER if c < low else FREE)
                   for s, c, low, high, t_i in zip(sides, candidate, lows, highs, t)]
        if changed == sides:
            return problem.result(candidate, sides, t, passes), sides, passes
        sides = changed
    return None, sides, passes


def _bounded(sides: list[int], lows: list[float], highs: list[float]) -> list[float]:
    """Return d on a working set: held joints at their bounds, 0 elsewhere."""
    return [high if s > 0 else low if s else 0.0 for s, low, high in zip(sides, lows, highs)]


@lru_cache(maxsize=16)
def step_solver(orientation_weight: float) -> CoupledStepSolver:
    """Return the (stateless, shared) step solver of W = diag(1, 1, 1[, w, w, w]), w > 0."""
    rotation = (orientation_weight,) * 3 if orientation_weight else ()
    return CoupledStepSolver((1.0, 1.0, 1.0) + rotation)


def outside(d: Array, lower: Array, upper: Array) -> bool:
    """Return whether an entry of d leaves [lower, upper]."""
    return bool(((d > upper) | (d < lower)).any())


def first_blocking(current: Sequence[float], candidate: Sequence[float], lower: Sequence[float],
                   upper: Sequence[float]) -> tuple[int, float, float, int]:
    """
    Return index, bound, step fraction and side of the first bound met towards candidate.

    Index -1 (and fraction 2) when the candidate is inside the bounds: the test of
    :func:`outside` comes with the walk.
    """
    best = (-1, 0.0, 2.0, FREE)
    for i, (c, t, lo, hi) in enumerate(zip(current, candidate, lower, upper)):
        if t > hi:
            alpha = (hi - c) / (t - c)
            if alpha < best[2]:
                best = (i, hi, alpha, UPPER)
        elif t < lo:
            alpha = (lo - c) / (t - c)
            if alpha < best[2]:
                best = (i, lo, alpha, LOWER)
    return best

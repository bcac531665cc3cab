# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The coupled step: a box-constrained damped least-squares problem, solved exactly.

The problem, for one iteration of the ``coupled`` method::

    minimise    phi(d) = 1/2 ||J d + e||_W^2 + 1/2 mu ||d||^2
    subject to  lower <= d <= upper

with J (m, n), e (m,), W = diag(w), w > 0, mu > 0 and lower <= 0 <= upper (so d = 0 is
feasible). Its Hessian H = J^T W J + mu I is positive definite: phi is strictly convex and the
minimiser unique. With the gradient r = H d + g = J^T W (J d + e) + mu d, the KKT conditions
(necessary and sufficient here) are, joint by joint:

* stationarity: r_i + lambda_i^+ - lambda_i^- = 0, i.e. r_i = 0 for a joint strictly inside
  its box, r_i >= 0 (lambda^- = r_i) at its lower bound, r_i <= 0 (lambda^+ = -r_i) at its upper;
* primal feasibility lower_i <= d_i <= upper_i, dual feasibility lambda^+, lambda^- >= 0;
* complementary slackness lambda_i^- (d_i - lower_i) = 0 and lambda_i^+ (upper_i - d_i) = 0.

:meth:`CoupledStepSolver.solve` returns d, the held side of each joint (a ``Side``: -1 lower,
0 free, +1 upper) and the multiplier of the held bound (lambda >= 0; 0 for a free joint).

Solving for a working set. Hold the joints of a working set A at their bounds (d_A = b_A) and
free the rest (F). The free part minimises 1/2 ||J_F d_F + e'||_W^2 + 1/2 mu ||d_F||^2 with
e' = e + J_A b_A. Its normal equations (J_F^T W J_F + mu I) d_F = -J_F^T W e' are rewritten
with the push-through identity as

    d_F = -J_F^T y,    (J_F J_F^T + mu W^-1) y = e',

an m x m system (3 or 6 rows) whatever the free set (J_F J_F^T sums the outer products of the
free joints' columns, J_A b_A the held ones' columns). The residual then is J d + e =
mu W^-1 y, so with v = J^T y the whole gradient is r = mu (v + d): zero on F, and the
multipliers on A, from one product.

The loop is the primal active-set method for bounds (Nocedal and Wright, Numerical
Optimization, section 16.5), starting from the warm-start working set with the free joints at
0 (feasible). Without a warm start the unconstrained step is tried first and, if it leaves
the box, the bounds it crosses are the first working set (one pass instead of one per
saturating joint). Each pass solves the working-set problem; if its solution leaves the box,
the iterate moves along the step until the first free joint hits a bound and that bound joins
the working set; otherwise the iterate takes the solution and, if some active joint's
multiplier is negative, the most negative one leaves the working set. The cost falls at every
pass and no working set repeats, so it ends at the KKT point, in one pass when the warm start
is right. A joint that saturates is thus held at its bound while the others are re-solved,
which redistributes the error over the free joints (not what clamping the unconstrained step
does).

Before that loop, up to EXCHANGES primal-dual active-set passes
(:func:`_exchange`) change every joint that breaks a KKT condition at once:
a warm start several joints off the answer, as a control period's moving acceleration window
makes it, costs a pass or two instead of one per joint. They may cycle, so the primal loop,
which cannot, finishes from where they stop; a working set either accepts is the same KKT
point, by the same test.

Each pass is a few dozen multiplications, where numpy's per-call overhead is larger than the
work: for three rows (a position target) the passes run on Python floats, the 3 x 3 system
by :func:`.numerics.solve3`; six rows go through numpy (benchmarks/README.md has the
figures, and the comparison with the DAQP solver).
"""

from collections.abc import Sequence
from functools import lru_cache
import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from .bounds import Side
from .numerics import gram3, solve as _solve, solve3

Array = NDArray[np.float64]
FREE, LOWER, UPPER = int(Side.FREE), int(Side.LOWER), int(Side.UPPER)
EXCHANGES = 4   # primal-dual passes before the primal loop (_exchange)


class CoupledStep(NamedTuple):
    """
    Result of :meth:`CoupledStepSolver.solve`.

    ``held`` (int8, n): the ``Side`` of each joint, -1 at the lower bound, 0 free, +1 at the
    upper bound; ``multipliers`` (n): the KKT multiplier (>= 0) of each held bound, 0 for free
    joints; ``passes``: the
    working-set solves done; ``optimal``: False only if ``max_passes`` stopped the loop, when
    ``step`` is feasible and no worse than d = 0 but not the minimiser.
    """

    step: Array
    held: NDArray[np.int8]
    multipliers: NDArray[np.floating]
    passes: int
    optimal: bool


class CoupledStepSolver:
    """Exact solver of the coupled step for one diagonal weight W = diag(weights), weights > 0."""

    def __init__(self, weights: Sequence[float]):
        values = np.array(weights, dtype=float)
        if values.ndim != 1 or not np.all(np.isfinite(values)) or np.any(values <= 0):
            raise ValueError(f'weights must be a vector of positive finite values, got {values}')
        self.weights = values
        self._inverse_weights = np.diag(1.0 / values)

    def solve(self, jacobian: Array, error: Array, damping: float, lower: Array, upper: Array,
              held: NDArray[np.int8] | None = None,
              max_passes: int | None = None) -> CoupledStep:
        """
        Minimise 1/2 ||J d + e||_W^2 + 1/2 damping ||d||^2 subject to lower <= d <= upper.

        ``jacobian`` (m, n) and ``error`` (m,) are float arrays with m = len(weights),
        ``damping`` > 0, ``lower`` <= 0 <= ``upper`` (n,). ``held`` (n,) warm-starts the
        working set from a previous result's ``held``. The arrays are not validated (this runs
        every iteration; callers check their input once); a non-positive damping raises
        ValueError. ``max_passes`` bounds the working-set solves (default 4 n + 4).
        """
        if not damping > 0.0:
            raise ValueError(f'damping must be positive, got {damping}')
        n = jacobian.shape[1]
        limit = 4 * n + 4 if max_passes is None else max_passes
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
        problem = _Problem.of(jacobian, error, damping, self._inverse_weights, lower, upper)
        exchanged, sides, passes = _exchange(problem, held.tolist(), passes, limit)
        if exchanged is not None:
            return exchanged
        if passes >= limit:
            return self._stopped(jacobian, error, damping, np.zeros(n), np.zeros(n, np.int8),
                                 passes)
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
                return self._stopped(jacobian, error, damping, np.array(current),
                                     np.array(sides, np.int8), passes)

    def unconstrained(self, jacobian: Array, error: Array,
                      damping: float) -> tuple[Array, Array]:
        """
        Return (v, G) of the unconstrained minimiser d = -v of phi: v = J^T y, G y = e.

        G = J J^T + mu W^-1; one m x m solve (the push-through form of the module docstring),
        no checks: ``damping`` must be positive. G serves :meth:`hold`.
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
        held_columns = jacobian[:, joints]
        held_values = np.array(values)
        y = _solve(gram - held_columns.dot(held_columns.T), error + held_columns.dot(held_values))
        if not math.isfinite(y.dot(y)):
            return None
        v = jacobian.T.dot(y)
        return v, (v[joints] + held_values).tolist()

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


class _Problem(NamedTuple):
    """One solve's data, as numpy arrays and as the Python floats of its passes."""

    jacobian: Array
    error: Array
    damping: float
    regulariser: Array | None        # mu W^-1 (m, m), for numpy's passes (six rows)
    columns: list[list[float]]       # J's columns (three rows)
    diagonal: list[float]            # mu / w (three rows)
    errors: list[float]              # e (three rows)
    lows: list[float]
    highs: list[float]

    @classmethod
    def of(cls, jacobian: Array, error: Array, damping: float, inverse_weights: Array,
           lower: Array, upper: Array) -> '_Problem':
        """Return the problem of :meth:`CoupledStepSolver.solve`'s arguments."""
        if len(error) != 3:
            return cls(jacobian, error, damping, damping * inverse_weights, [], [], [],
                       lower.tolist(), upper.tolist())
        return cls(jacobian, error, damping, None, jacobian.T.tolist(),
                   [damping * w for w in inverse_weights.diagonal().tolist()], error.tolist(),
                   lower.tolist(), upper.tolist())

    def on_working_set(self, sides: list[int]) -> tuple[list[float], list[float]]:
        """
        Return (d, t): the minimiser on the working set ``sides`` and t = -lambda / mu.

        d is each held joint's bound and -v on the free ones, v = J^T y (module docstring). On
        the held joints the gradient is r = mu (v + d) and the multiplier lambda = -side r, so
        t = (v + d) side, 0 on the free joints. Three rows (a position target) on Python floats,
        where numpy's per-call overhead is most of the work; six through numpy.
        """
        values = _bounded(sides, self.lows, self.highs)
        if self.regulariser is not None:
            keep = np.array([0.0 if s else 1.0 for s in sides])
            jacobian = self.jacobian
            y = _solve((jacobian * keep).dot(jacobian.T) + self.regulariser,
                       self.error + jacobian.dot(np.array(values)))
            v = jacobian.T.dot(y).tolist()
        else:
            # J_F J_F^T, and e + J_A b_A (d_W is 0 on F)
            (g00, g10, g11, g20, g21, g22), (r0, r1, r2) = gram3(self.columns, sides, values,
                                                                 self.errors)
            w0, w1, w2 = self.diagonal
            y0, y1, y2 = solve3(((g00 + w0, g10, g20), (g10, g11 + w1, g21),
                                 (g20, g21, g22 + w2)), r0, r1, r2)
            v = [a * y0 + b * y1 + c * y2 for a, b, c in self.columns]
        return ([x if s else -v_i for v_i, x, s in zip(v, values, sides)],
                [(v_i + x) * s for v_i, x, s in zip(v, values, sides)])

    def rounding(self, t: list[float]) -> float:
        """Return the scale below which t = -lambda / mu is rounding, not a pull: v's, |e| / mu."""
        return 1e-12 * (max(map(abs, self.error.tolist())) / self.damping + max(map(abs, t)))

    def result(self, d: list[float], sides: list[int], t: list[float],
               passes: int) -> CoupledStep:
        """Return the minimiser d of working set ``sides``, with its multipliers -mu t."""
        return CoupledStep(np.array(d), np.array(sides, np.int8),
                           -self.damping * np.array(t), passes, True)


def _exchange(problem: _Problem, sides: list[int], passes: int,
              limit: int) -> tuple[CoupledStep | None, list[int], int]:
    """
    Return (the minimiser or None, a working set, passes) after up to EXCHANGES exchanges.

    Primal-dual active-set passes (Hintermueller, Ito and Kunisch, SIAM J. Optim. 13, 2002):
    each solves the working set's problem, then changes at once every joint that breaks a KKT
    condition, a free joint outside the box to the bound it crosses and a held one whose
    multiplier pulls it inside to free. A working set that stands is the minimiser, with the
    same test as the primal loop's. A warm start a few joints off the answer (a control
    period's acceleration window moves every period) is then corrected in a pass or two
    instead of a pass per joint; but exchanges may cycle, so past EXCHANGES the primal loop of
    :meth:`CoupledStepSolver.solve` goes on from the last working set (held joints at their
    bounds and free ones at 0 are feasible).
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
    """Return whether an entry of d leaves [lower, upper] (a bytes search: the cheapest any)."""
    return b'\x01' in ((d > upper) | (d < lower)).tobytes()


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

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The coupled active-set step of issue 6: a box-constrained damped least-squares step, exactly.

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

:meth:`CoupledStepSolver.solve` returns d, the active side of each joint (-1 lower, 0 free,
+1 upper) and the multiplier of the active bound (lambda >= 0; 0 for a free joint).

Solving for a working set. Hold the joints of a working set A at their bounds (d_A = b_A) and
free the rest (F). The free part minimises 1/2 ||J_F d_F + e'||_W^2 + 1/2 mu ||d_F||^2 with
e' = e + J_A b_A. Its normal equations (J_F^T W J_F + mu I) d_F = -J_F^T W e' are rewritten
with the push-through identity as

    d_F = -J_F^T y,    (J_F J_F^T + mu W^-1) y = e',

an m x m system (3 or 6 rows) whatever the free set, built without extracting sub-blocks:
J_F J_F^T = (J * free_mask) J^T. The residual then is J d + e = mu W^-1 y, so with v = J^T y
the whole gradient is r = mu (v + d): zero on F, and the multipliers on A, from one product.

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

Speed (this 2-core Xeon, numpy 2.4, Python 3.11; timeit, best of 5). The call overhead of
small numpy operations dominates: ``np.linalg.solve`` on a 3x3 or 7x7 system costs 3.6-3.8 us,
of which about 2.9 us is its ``errstate`` context; the underlying gufunc costs 0.7 us (3x3),
0.9 us (6x6), 1.0 us (7x7). A hand-written Cholesky over Python floats costs 3.3 us (3x3) and
11 us (7x7). This module calls the gufunc directly (falling back to ``np.linalg.solve`` if a
numpy release renames it); the system is positive definite, so the singular-matrix error that
``errstate`` exists for cannot arise. The row-space system needs no fancy indexing; the n x n
sub-block form would add ``H[np.ix_(F, F)]``, 3.5 us, to every pass. ``ndarray.dot`` is
0.2-0.3 us faster than ``@`` on these shapes, and a bytes search 0.5 us faster than ``any()``.

Against DAQP (PyPI ``daqp`` 0.11, a dual active-set solver in C; benchmarks/coupled_bench.py,
first step towards the 1000 benchmark targets, medians per call, building H and g included):
unconstrained (position limits only, 0.4 joints active on average) 5.0 us here against 7.7 us
(3-D) and 5.4 against 7.8 us (6-D); ``np.linalg.solve`` instead of the gufunc makes ours 8.5 us.
With +-0.2 rad boxes (4 to 5.5 joints active) DAQP's 8.7-8.8 us beats this loop's 26-34 us, but
such steps are a small share of an IK solve (most iterations take the unconstrained pass or a
warm start that is right), so the product keeps this dependency-free loop. Steps agree to 1e-14.
"""

from functools import lru_cache
from typing import NamedTuple

import numpy as np

from .active_set import Case, clip

try:  # The gufunc behind np.linalg.solve, without its errstate context (see the docstring).
    from numpy.linalg._umath_linalg import solve1 as _solve
except ImportError:  # pragma: no cover - a numpy without the private module
    _solve = np.linalg.solve

FREE = 0
LOWER = -1
UPPER = 1


class CoupledStep(NamedTuple):
    """
    Result of :meth:`CoupledStepSolver.solve`.

    ``active`` (int8, n): -1 at the lower bound, 0 free, +1 at the upper bound; ``multipliers``
    (n): the KKT multiplier (>= 0) of each active bound, 0 for free joints; ``passes``: the
    working-set solves done; ``optimal``: False only if ``max_passes`` stopped the loop, when
    ``step`` is feasible and no worse than d = 0 but not the minimiser.
    """

    step: np.ndarray
    active: np.ndarray
    multipliers: np.ndarray
    passes: int
    optimal: bool


class CoupledStepSolver:
    """Exact solver of the coupled step for one diagonal weight W = diag(weights), weights > 0."""

    def __init__(self, weights):
        weights = np.array(weights, dtype=float)
        if weights.ndim != 1 or not np.all(np.isfinite(weights)) or np.any(weights <= 0):
            raise ValueError(f'weights must be a vector of positive finite values, got {weights}')
        self.weights = weights
        self._inverse_weights = np.diag(1.0 / weights)

    def solve(self, jacobian, error, damping, lower, upper, active=None,
              max_passes=None) -> CoupledStep:
        """
        Minimise 1/2 ||J d + e||_W^2 + 1/2 damping ||d||^2 subject to lower <= d <= upper.

        ``jacobian`` (m, n) and ``error`` (m,) are float arrays with m = len(weights),
        ``damping`` > 0, ``lower`` <= 0 <= ``upper`` (n,). ``active`` (n,) warm-starts the
        working set from a previous result's ``active``. The arrays are not validated (this runs
        every iteration; callers check their input once); a non-positive damping raises
        ValueError. ``max_passes`` bounds the working-set solves (default 4 n + 4).
        """
        if not damping > 0.0:
            raise ValueError(f'damping must be positive, got {damping}')
        n = jacobian.shape[1]
        limit = 4 * n + 4 if max_passes is None else max_passes
        passes = 0
        if active is None or not np.count_nonzero(active):
            # Unconstrained step first: with no bound in the way it is the answer.
            candidate = -self.unconstrained(jacobian, error, damping)[0]
            if not _outside(candidate, lower, upper):
                return CoupledStep(candidate, np.zeros(n, np.int8), np.zeros(n), 1, True)
            passes = 1
            if passes >= limit:
                return self._stopped(jacobian, error, damping, np.zeros(n), np.zeros(n, np.int8),
                                     passes)
            # Otherwise the bounds it crosses are the first guess of the working set.
            active = (candidate > upper).astype(np.int8) - (candidate < lower)
        regulariser = damping * self._inverse_weights
        jt = jacobian.T
        side = active.astype(np.int8)         # the working set, updated in place below
        free = np.logical_not(side)
        held = np.where(side < 0, lower, upper)
        held[free] = 0.0
        current = held.copy()                 # feasible: held joints at bounds, free at 0
        while True:
            passes += 1
            v = jt.dot(_solve((jacobian * free).dot(jt) + regulariser,
                              error + jacobian.dot(held)))
            candidate = held - free * v
            if _outside(candidate, lower, upper):
                # Walk towards the candidate until the first free joint meets a bound.
                k, bound, alpha, bound_side = _first_blocking(current, candidate, lower, upper)
                current += alpha * (candidate - current)
                current[k] = held[k] = bound
                side[k] = bound_side
                free[k] = False
            else:
                current = candidate
                # On the held joints the gradient is r = mu (v + d) and the multiplier is
                # lambda = -side r; t = (v + d) side = -lambda / mu, and 0 on the free joints.
                t = (v + held) * side
                leaving = int(t.argmax())
                worst = t[leaving]
                if worst <= 0.0 or worst <= 1e-12 * (1.0 / damping + abs(t).max()):
                    return CoupledStep(current, side, -damping * t, passes, True)
                side[leaving] = FREE
                free[leaving] = True
                held[leaving] = 0.0
            if passes >= limit:
                return self._stopped(jacobian, error, damping, current, side, passes)

    def unconstrained(self, jacobian, error, damping) -> tuple:
        """
        Return (v, G) of the unconstrained minimiser d = -v of phi: v = J^T y, G y = e.

        G = J J^T + mu W^-1; one m x m solve (the push-through form of the module docstring),
        no checks: ``damping`` must be positive. G serves :meth:`held`.
        """
        jt = jacobian.T
        gram = jacobian.dot(jt) + damping * self._inverse_weights
        return jt.dot(_solve(gram, error)), gram

    def held(self, jacobian, error, gram, v, joints, values):
        """
        Return (v', r_A / mu) for the working set {``joints`` at ``values``}, or None if unsafe.

        The minimiser of phi with d_k = b_k (``values``) for the joints k in A = ``joints``, the
        others free (their bounds are not looked at), is d_F = -v'_F; r_A is phi's gradient
        there, one value per held joint. ``v`` and ``gram`` are :meth:`unconstrained`'s.
        Rank-one updates instead of a new m x m system: holding joint k takes its column j out
        of the current G_i (G_i+1 = G_i - j j^T) and onto the right-hand side
        (e_i+1 = e_i + j b_k). With w = G_i^-1 j and s = j^T w, below 1 as G_i+1 is positive
        definite, Sherman-Morrison gives G_i+1^-1 = G_i^-1 + w w^T / (1 - s) and
        y_i+1 = y_i + c w with c = (b_k + w^T e_i) / (1 - s), so v_i+1 = v_i + c J^T w; each
        G_i^-1 is G^-1 plus the earlier terms w w^T / (1 - s). Finally r_k / mu = v'_k + b_k.
        None when some 1 - s < 1e-6: the cancellation would cost more digits than a direct
        solve of G_F.
        """
        jt, rhs, terms = jacobian.T, error, []
        for k, value in zip(joints, values):
            column = jacobian[:, k]
            w = _solve(gram, column)
            for earlier, denominator in terms:
                w = w + earlier * (earlier.dot(column) / denominator)
            denominator = 1.0 - column.dot(w)
            if not denominator >= 1e-6:
                return None
            v = v + ((value + w.dot(rhs)) / denominator) * jt.dot(w)
            rhs = rhs + column * value
            terms.append((w, denominator))
        return v, [v[k] + value for k, value in zip(joints, values)]

    def _stopped(self, jacobian, error, damping, current, side, passes) -> CoupledStep:
        """Return the pass-limited result: the current iterate, or d = 0 if that is better."""
        residual = jacobian.dot(current) + error
        if residual @ (self.weights * residual) + damping * (current @ current) > (
                error @ (self.weights * error)):
            current, side = np.zeros_like(current), np.zeros_like(side)
            residual = error
        gradient = jacobian.T.dot(self.weights * residual) + damping * current
        return CoupledStep(current, side, gradient * -side, passes, False)


_POSITION, _VELOCITY = int(Case.POSITION), int(Case.VELOCITY)


@lru_cache(maxsize=16)
def _step_solver(orientation_weight: float) -> CoupledStepSolver:
    """Return the (stateless, shared) step solver of W = diag(1, 1, 1[, w, w, w]), w > 0."""
    rotation = (orientation_weight,) * 3 if orientation_weight else ()
    return CoupledStepSolver((1.0, 1.0, 1.0) + rotation)


def _outside(d, lower, upper) -> bool:
    """Return whether an entry of d leaves [lower, upper] (a bytes search: the cheapest any)."""
    return b'\x01' in ((d > upper) | (d < lower)).tobytes()


def _first_blocking(current, candidate, lower, upper):
    """Return index, bound, step fraction and side of the first bound met towards candidate."""
    best = (-1, 0.0, 2.0, FREE)
    for i, (c, t, lo, hi) in enumerate(zip(current.tolist(), candidate.tolist(),
                                           lower.tolist(), upper.tolist())):
        if t > hi:
            alpha = (hi - c) / (t - c)
            if alpha < best[2]:
                best = (i, hi, alpha, UPPER)
        elif t < lo:
            alpha = (lo - c) / (t - c)
            if alpha < best[2]:
                best = (i, lo, alpha, LOWER)
    return best


class CoupledRule:
    """
    The step rule of ``method='coupled'``: Levenberg-Marquardt damping around the exact step.

    Each iteration solves the coupled step above with the task Jacobian (3 rows, or 6 with
    orientation weighted by w) and damping mu = mu_k + CHAN_FACTOR * cost (POSITION_CHAN_FACTOR
    for position-only targets), where the cost term (after Chan and Lawrence) makes the step
    cautious far from the target and Gauss-Newton-like near it. A step that would raise the
    cost is re-solved with mu_k multiplied by DAMPING_UP, not shortened along its direction,
    so the retried step turns towards the gradient and the active set is recomputed for it;
    past MAX_DAMPING the rule gives up (the solver then reports a stall). An accepted step
    divides mu_k by DAMPING_DOWN (down to MIN_DAMPING) and its active set warm-starts the next
    iteration's exact solve.

    Fast paths, in configuration space: the bounds on d are a box [lower, upper] on the trial
    q + d (the joint limits, narrowed by the reach), which a single-point solve without
    ``max_step`` and a control period build once; each returns the exact step whenever its KKT
    conditions hold:

    1. the unconstrained step d = -J^T (J J^T + mu W^-1)^-1 e (one m x m solve): if q + d is
       inside the box, it is the minimiser with no bound held (93 % of the steps towards the
       benchmark's position targets, 86 % towards its poses);
    2. if it leaves the box (at HELD_CROSSINGS joints at most): the joint whose bound it meets
       first held there, then the joints the re-solved step still takes outside, by rank-one
       updates (:meth:`CoupledStepSolver.held`): the minimiser if the free joints stay inside
       and every held bound's multiplier is >= 0 (99 % and 93 % of the other steps).

    Otherwise the exact solver runs, from the bounds the unconstrained step crosses (on the
    benchmark targets 10-20 % fewer passes than from the last step's working set, or the union
    of both). Within a control period (a reach bound) a step after one that held bounds goes
    to the exact solver at once, warm-started from that working set: a joint at its velocity
    budget tends to stay there, and the fast paths would fail first (p99 of a 1 kHz circle
    tracked faster than the velocity limits allow: 0.7 ms against 3-4 ms). ``active`` carries
    the held bounds of the previous control period's last step into the first step of this
    one, for the same reason (the paper's circle streamed at 1 kHz: p90 of a period 46 us
    against 100 us, p99 83-131 us against 150-220 us).

    ``bounds`` is the solver loop's step bounds: ``box(q)`` on configurations, ``step(q)``,
    ``position(q)`` and ``velocity(q)`` -> (lo, hi) on d.
    """

    MIN_STEP = 1e-14          # rad; a smaller step (2-norm) means a constrained stationary point
    _MIN_STEP_SQUARED = MIN_STEP ** 2
    # Dividing by 3 rather than 10 rejects a third as many steps: 3 % fewer cost evaluations on
    # the benchmark targets, 7-10 % from random seeds (measured; an initial 1e-2 is no better).
    INITIAL_DAMPING = 1e-3
    MIN_DAMPING = 1e-12
    MAX_DAMPING = 1e3
    CHAN_FACTOR = 0.1
    # Position-only targets leave 4 of the 7 joints redundant, and their longer undamped steps
    # fail the cost test more often: on the benchmark targets 0.2 takes 6 % fewer cost
    # evaluations than 0.1 (3 % from random seeds), while pose targets are best at 0.1.
    POSITION_CHAN_FACTOR = 0.2
    DAMPING_UP = 10.0
    DAMPING_DOWN = 3.0
    # Fast path 2 only when the free step crosses at most this many bounds: beyond, it seldom
    # succeeds (a control period with most joints at their velocity budgets: 3 of 234 tries).
    HELD_CROSSINGS = 2

    def __init__(self, orientation_weight: float, n: int, bounds, active=None):
        self._position = _step_solver(0.0)
        self._pose = _step_solver(orientation_weight) if orientation_weight else None
        self._n = n
        self._bounds = bounds
        self.damping = self.INITIAL_DAMPING
        self.active = active     # the held bounds of the last accepted step; None: none held
        self._side = None        # the held bounds of the last trial's step; None: none held

    def propose(self, q, jacobian, cost, position_error, rotation_error):
        """Return q + d for the coupled step d within the bounds, or None if d < MIN_STEP."""
        if rotation_error is None:
            self._solver, self._jacobian = self._position, jacobian[:3]
            self._error, factor = position_error, self.POSITION_CHAN_FACTOR
        else:
            self._solver, self._jacobian = self._pose, jacobian
            self._error = np.concatenate((position_error, rotation_error))
            factor = self.CHAN_FACTOR
        self._q, self._cost_damping = q, factor * cost
        return self._trial()

    def retry(self):
        """Return the trial re-solved with more damping after a cost rise, or None to give up."""
        self.damping *= self.DAMPING_UP
        return None if self.damping > self.MAX_DAMPING else self._trial()

    def accepted(self):
        """Record an accepted step: less damping, and its active set as the next warm start."""
        self.damping = max(self.damping / self.DAMPING_DOWN, self.MIN_DAMPING)
        self.active = self._side

    def cases(self, q):
        """Return the active constraint of each joint at the last step (from q), as ``Case``."""
        side = self._side
        if side is None:
            return np.zeros(self._n, np.int8)
        position_bounds = self._bounds.position(q)
        velocity_bounds = self._bounds.velocity(q)
        # The held bound is the tighter of the two on the joint's side (both when equal).
        position = np.where(side > 0, position_bounds[1], -position_bounds[0])
        velocity = np.where(side > 0, velocity_bounds[1], -velocity_bounds[0])
        cases = (position <= velocity) * _POSITION + (velocity <= position) * _VELOCITY
        return np.where(side != 0, cases, 0).astype(np.int8)

    def _trial(self):
        """Return q + d for the current damping (fast paths first), or None if d < MIN_STEP."""
        damping = self.damping + self._cost_damping
        q, solver, guess = self._q, self._solver, self.active
        lower, upper = self._bounds.box(q)
        if guess is None or self._bounds.reach is None:
            v, gram = solver.unconstrained(self._jacobian, self._error, damping)
            trial = q - v
            clamped = clip(trial, lower, upper)
            if clamped.tobytes() == trial.tobytes():              # fast path 1
                self._side = None
                return trial if v.dot(v) >= self._MIN_STEP_SQUARED else None
            held = self._held_at_bounds(v, gram, trial, clamped, lower, upper)  # fast path 2
            if held is not None:
                d = held - q
                return held if d.dot(d) >= self._MIN_STEP_SQUARED else None
            guess = np.sign(trial - clamped)      # +1 past the upper bound, -1 past the lower
        result = solver.solve(self._jacobian, self._error, damping, *self._bounds.step(q),
                              guess)
        self._side = result.active if np.count_nonzero(result.active) else None
        d = result.step
        # The bounds of held joints are differences to the box: q + d can round outside.
        return clip(q + d, lower, upper) if d.dot(d) >= self._MIN_STEP_SQUARED else None

    def _held_at_bounds(self, v, gram, trial, clamped, lower, upper):
        """
        Return q + d with joints held at bounds the free step q - v crosses (fast path 2), or None.

        First the joint whose bound the step meets first ((bound - q) / d smallest), then, if
        the re-solved step leaves the box [lower, upper] at other joints, those too (once). The
        result is the coupled step whenever it is a KKT point: the free joints inside the box
        and every held bound's multiplier non-negative (the bound holds its joint back).
        Otherwise (None) the exact solver decides. ``clamped`` is ``trial`` clamped to the box.
        """
        q = self._q
        crossing = np.flatnonzero(clamped != trial)
        if len(crossing) > self.HELD_CROSSINGS:
            return None
        first = int(crossing[((clamped - q)[crossing] / v[crossing]).argmax()])
        joints, held_at = [first], [clamped[first]]
        for _ in range(2):
            held = self._solver.held(self._jacobian, self._error, gram, v, joints,
                                     [bound - q[k] for k, bound in zip(joints, held_at)])
            if held is None:
                return None
            sides = [UPPER if bound == upper[k] else LOWER for k, bound in zip(joints, held_at)]
            # lambda = -side r < 0: that bound would pull its joint back inside.
            if any(side * gradient > 0.0 for side, gradient in zip(sides, held[1])):
                return None
            trial = q - held[0]
            trial[joints] = held_at
            clamped = clip(trial, lower, upper)
            outside = np.flatnonzero(clamped != trial)
            if not len(outside):
                self._side = np.zeros(self._n, np.int8)
                self._side[joints] = sides
                return trial
            joints += outside.tolist()
            held_at += clamped[outside].tolist()
        return None

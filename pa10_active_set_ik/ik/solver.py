# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
r"""
The paper's method as a solver: one IK query, one control period, or a whole path.

Each iteration solves the joint problems of :mod:`.active_set` (or the coupled step of
:mod:`.coupled_rule`) and updates theta <- theta + eta dtheta (Eq. 4), in the shared loop of
:mod:`.loop`, on the cost of :mod:`.target` with gradient c = J_p^T (p - p_d) +
w J_w^T log(R R_d^T) (Eq. 20; the log map's Jacobian drops out because its transpose maps the
log vector to itself).

Choices where the paper is loose:

* Stopping: the paper stops at a least-squares error ||p - p_d||^2 < 1e-6, i.e. a position
  error of sqrt(1e-6) = 1e-3 m; ``position_tolerance`` states it in metres directly
  (``SolverSettings.paper()`` gives the paper's values).
* Cost never rises: Section 4's Lyapunov argument (c_i dtheta_i < 0) holds only to first
  order, so a step that would raise J is retried shorter (backtracking on eta) until it does
  not; a shortened step stays inside the bounds because every bound contains zero.
* Velocity limits (``step_period``): the limit bounds the joint motion over a whole control
  period dt, summed over its inner iterations, |theta_end - theta_start| <= theta_dot_max dt,
  so each inner iteration gets the part of the budget that is left. With ``method='coupled'``
  a period whose step is held by a velocity bound ends when a step lowers J by less than a
  fraction PERIOD_PROGRESS of it: the arm gets little closer within this period (the next
  continues), and the period no longer spends its compute budget on it. The paper's steps
  keep iterating, as in the paper: each takes eta of the budget that is left, so they reach a
  velocity bound only geometrically, and an early stop would leave the joints short of it.
* Joint 7: with the tip on its axis c_7 = 0 for position-only targets, so it moves only when
  orientation is used.
"""

import time

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .bounds import StepBounds
from .coupled_rule import CoupledRule
from .loop import iterate, Run, ShouldStop
from .model import ArmModel
from .numerics import clip
from .paper_rule import PaperRule
from .results import IKResult, PeriodResult, Status, TrackResult
from .rule import StepRule
from .settings import Method, SolverSettings
from .target import checked_request, Target
from ..exceptions import RequestError

Array = NDArray[np.float64]
_COUPLED, _CONVERGED = Method.COUPLED, Status.CONVERGED    # bound once (see loop.py)
ATTEMPT_ITERATIONS = 30  # 'coupled' solve(): restart from a new seed after this many
_CUT_SHORT = (Status.TIME_BUDGET, Status.INTERRUPTED)    # no restart after these


class ActiveSetIK:
    """
    Inverse kinematics by the paper's per-joint active-set method, or its coupled variant.

    ``model`` and ``settings`` may be reassigned between calls; they take effect at the next.
    """

    def __init__(self, model: ArmModel, settings: SolverSettings | None = None):
        self.model = model
        self.settings = settings or SolverSettings()
        # step_period's warm start: the held bounds of the last period's last step.
        self._period_held: NDArray[np.int8] | None = None

    def solve(self, target_position: ArrayLike, seed: ArrayLike,
              target_orientation: ArrayLike | None = None,
              time_budget: float | None = None,
              should_stop: ShouldStop | None = None) -> IKResult:
        """
        One IK query from ``seed``: iterate until converged, stalled or out of budget.

        ``should_stop()``, asked before every iteration, ends the solve early (INTERRUPTED).
        """
        settings, model = self.settings, self.model
        target, start = checked_request(settings, target_position, target_orientation, 'seed',
                                        seed, model.n)
        budget = time_budget if time_budget is not None else settings.time_budget
        deadline = None if budget is None else time.perf_counter() + budget
        q = clip(start, model.lower, model.upper) if settings.enforce_limits else start
        # Clamping changes a bit of the seed only if it changes a joint (or a -0.0).
        seed_clamped = q.tobytes() != start.tobytes() and bool((q != start).any())
        bounds = self._bounds(None if settings.max_step is None
                              else np.full(model.n, settings.max_step))
        if settings.method is _COUPLED:
            run, restarts = self._restarted(q, target, bounds, deadline, start, should_stop)
        else:
            run = iterate(self._rule(target, bounds), model.tip_state, target, q, deadline,
                          settings.max_iterations, should_stop=should_stop)
            restarts = 0
        return IKResult(run.q, run.status is _CONVERGED, run.position_error,
                        run.orientation_error, run.iterations, run.status, run.backtracks,
                        seed_clamped, run.cases, restarts)

    def step_period(self, q: ArrayLike, target_position: ArrayLike, dt: float,
                    target_orientation: ArrayLike | None = None,
                    compute_budget: float | None = None,
                    should_stop: ShouldStop | None = None) -> PeriodResult:
        """
        One control period of the paper's outer loop, warm-started from ``q``.

        Inner iterations share the velocity budget velocity_limits * dt of the period. With
        ``method='coupled'`` the first step's exact solve also starts from the bounds held at
        the last step of the previous call (a joint at its velocity budget tends to stay
        there): this saves working-set passes, never changes the step, which is the unique
        minimiser of a strictly convex problem. ``should_stop`` as in :meth:`solve`.
        """
        start_time = time.perf_counter()
        settings = self.settings
        if not (np.isfinite(dt) and dt > 0):
            raise RequestError(f'dt must be a positive number of seconds, got {dt}')
        model = self.model
        target, start = checked_request(settings, target_position, target_orientation, 'q', q,
                                        model.n)
        if settings.enforce_limits:
            start = clip(start, model.lower, model.upper)
            bounds = self._bounds(model.velocity_limits * dt, start=start)
        else:
            bounds = self._bounds()
        deadline = None if compute_budget is None else start_time + compute_budget
        held = self._period_held
        if held is not None and (held.shape != start.shape or bounds.reach is None):
            held = None
        run = iterate(self._rule(target, bounds, held), self.model.tip_state, target, start,
                      deadline, settings.max_iterations, period=settings.enforce_limits,
                      progress_stop=settings.enforce_limits and settings.method is _COUPLED,
                      should_stop=should_stop)
        if run.iterations:
            self._period_held = run.held
        return PeriodResult(run.q, (run.q - start) / dt, run.position_error,
                            run.orientation_error, run.status is _CONVERGED,
                            run.iterations, run.cases, run.backtracks > 0,
                            time.perf_counter() - start_time, run.status)

    def track(self, positions: ArrayLike, dt: float, q0: ArrayLike,
              orientations: ArrayLike | None = None,
              should_stop: ShouldStop | None = None) -> TrackResult:
        """
        Follow one target per control period ``dt`` (the paper's "for t = 1 to t_final").

        Once ``should_stop()`` is true, every remaining period ends before its first iteration.
        """
        points = np.asarray(positions, dtype=float)
        if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
            raise RequestError(f'positions must have shape (T, 3), got {points.shape}')
        rotations = None if orientations is None else np.asarray(orientations, dtype=float)
        if rotations is not None and rotations.shape != (len(points), 3, 3):
            raise RequestError(f'orientations must have shape ({len(points)}, 3, 3), '
                               f'got {rotations.shape}')
        q = q0
        periods = []
        for t, position in enumerate(points):
            period = self.step_period(q, position, dt,
                                      None if rotations is None else rotations[t],
                                      should_stop=should_stop)
            periods.append(period)
            q = period.q
        return TrackResult(*(np.array([getattr(p, name) for p in periods]) for name in (
            'q', 'velocity', 'position_error', 'orientation_error', 'converged',
            'iterations', 'cases', 'backtracked', 'compute_time')))

    def _bounds(self, reach: Array | None = None, start: Array | None = None) -> StepBounds:
        """Return the step bounds of one loop: the joint limits if enforced, and ``reach``."""
        if self.settings.enforce_limits:
            return StepBounds(self.model.lower, self.model.upper, reach, start)
        n = self.model.n
        return StepBounds(np.full(n, -np.inf), np.full(n, np.inf), reach, start)

    def _rule(self, target: Target, bounds: StepBounds,
              held: NDArray[np.int8] | None = None) -> StepRule:
        """Return a fresh step rule of the settings' method for one loop."""
        if self.settings.method is _COUPLED:
            return CoupledRule(target.weight, self.model.n, bounds, held)
        return PaperRule(self.settings, target.weight, self.model.n, bounds)

    def _restarted(self, q: Array, target: Target, bounds: StepBounds, deadline: float | None,
                   seed: Array, should_stop: ShouldStop | None) -> tuple[Run, int]:
        """
        Coupled iterations from ``q``, restarted from random seeds while progress stalls.

        An attempt that neither converges nor runs out of time within ATTEMPT_ITERATIONS is
        followed by one from a configuration drawn uniformly inside the limits, by a generator
        seeded from the request (target and seed), so the same request gives the same answer
        (unless the time budget cuts the sequence short). Returns the converged attempt, else
        the lowest-cost one, with the iterations and backtracks of all, and the restarts.
        """
        remaining = self.settings.max_iterations
        best: Run | None = None
        restarts, total, backtracks, rng = 0, 0, 0, None
        while True:
            run = iterate(self._rule(target, bounds), self.model.tip_state, target, q, deadline,
                          min(remaining, ATTEMPT_ITERATIONS), should_stop=should_stop)
            total += run.iterations
            backtracks += run.backtracks
            remaining -= run.iterations
            if run.status is _CONVERGED:
                best = run
                break
            if best is None or (target.cost(run.position_error, run.orientation_error)
                                < target.cost(best.position_error, best.orientation_error)):
                best = run
            if run.status in _CUT_SHORT or remaining <= 0:
                best.status = run.status if run.status in _CUT_SHORT else Status.MAX_ITERATIONS
                break
            if rng is None:
                rng = np.random.default_rng(np.frombuffer(target.key() + seed.tobytes(),
                                                          dtype=np.uint32))
            q = rng.uniform(self.model.lower, self.model.upper)
            restarts += 1
        best.iterations, best.backtracks = total, backtracks
        return best, restarts

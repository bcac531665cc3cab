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
  Under acceleration limits (beyond the paper) the window holds a joint in most periods and
  the paper's steps would run to ``max_iterations`` in each; such a period ends once a step
  gains less than PERIOD_GAIN of what the period has gained (a scale of its own: the cost of
  an arm that lags is large against what one period can gain). That is the early stop above,
  taken for the time: it leaves under a thousandth of the period's gain (README, measured).
* Acceleration limits (``ArmModel.with_limits``; beyond the paper): the period's motion box
  also bounds the change of velocity from ``velocity``, the previous period's, and keeps every
  joint able to brake before its position limits (:mod:`.motion_limits`). That box may exclude
  standing still, so the period's iterations start at the point of the box closest to it (the
  hardest braking allowed): every bound on an iteration's step then contains 0 again, and both
  step rules work on it unchanged.
* Joint 7: with the tip on its axis c_7 = 0 for position-only targets, so it moves only when
  orientation is used, or towards its rest position with ``posture_weight`` > 0.
* Posture (beyond the paper, :mod:`.posture`): a control period takes one null-space posture
  step, once its primary iterations have met the target (settled, with the continuous stop),
  at whatever iteration; until then its steps are those of the period without the posture,
  so a period still on its way to the target (at its velocity or acceleration bounds) leaves
  the same state, velocity included, to the next. The task moves by the posture step only to
  first order: up to POSTURE_CORRECTIONS primary iterations follow a posture step that raised
  the cost, and if they do not bring it back to where the posture step started (or below
  COST_FLOOR times the squared position tolerance, the rounding of a joint that does not move
  the tip), the period ends where the posture step started. With acceleration limits the
  posture asks each joint for no more than it can brake from at its rest (``braking`` of
  :class:`.posture.Posture`), and its step is shortened to the box rather than re-solved
  (``shorten``). ``solve`` converges as without
  it, then slides the solution towards the rest configuration by null-space steps that keep
  it within the tolerances (the cost may rise there, never past them) and bring it closer to
  the rest, until none is left, the iterations run out or the deadline: the same request
  gives the same answer (unless the time budget cuts it short).
"""

from collections.abc import Iterator
import math
import time

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .bounds import containing, StepBounds
from .coupled_rule import CoupledRule
from .loop import iterate, ProgressStop, Run, ShouldStop
from .model import ArmModel
from .motion_limits import braking_step, goal_step, Leash, motion_box
from .numerics import clip
from .paper_rule import PaperRule
from .posture import COST_FLOOR, Posture
from .results import IKResult, PeriodResult, Status, TrackResult
from .rule import StepRule
from .settings import Method, PeriodStop, SolverSettings
from .target import bounded, checked_request, MAX_COORDINATE, Target
from ..exceptions import ConfigError, RequestError

Array = NDArray[np.float64]
_COUPLED, _CONVERGED = Method.COUPLED, Status.CONVERGED    # bound once (see loop.py)
_CONTINUOUS = PeriodStop.CONTINUOUS
ATTEMPT_ITERATIONS = 30  # 'coupled' solve(): restart from a new seed after this many
RESTART_SPAN = 0.6       # restart seeds: uniform over the middle 60 % of each joint range
PLATEAU_ITERATIONS = 3   # ... or once its cost has not halved over this many (loop.py)
SETTLE_PERIODS = 200     # track(): periods onto the last target before braking to rest
POSTURE_CORRECTIONS = 2  # step_period(): primary iterations that may correct a posture step
_CUT_SHORT = (Status.TIME_BUDGET, Status.INTERRUPTED)    # no restart after these
MIN_PERIOD, MAX_PERIOD = 1e-6, 3600.0     # s; the control periods a call may ask for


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
        # The target of the last acceleration-limited period: how fast the target moves.
        self._period_target: Target | None = None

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
                                        seed, model.n, model.target_bound)
        budget = _budget('time_budget', time_budget if time_budget is not None
                         else settings.time_budget)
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
        posture = self._posture(run.q, 1.0)
        if posture is not None and run.status is _CONVERGED:
            run = self._settled(run, target, bounds, deadline, posture)
        return IKResult(run.q, run.status is _CONVERGED, run.position_error,
                        run.orientation_error, run.iterations, run.status, run.backtracks,
                        seed_clamped, run.cases, restarts)

    def step_period(self, q: ArrayLike, target_position: ArrayLike, dt: float,
                    target_orientation: ArrayLike | None = None,
                    compute_budget: float | None = None,
                    velocity: ArrayLike | None = None,
                    should_stop: ShouldStop | None = None,
                    leash: Leash | None = None) -> PeriodResult:
        """
        One control period of the paper's outer loop, warm-started from ``q``.

        Inner iterations share the velocity budget velocity_limits * dt of the period and,
        with acceleration limits, the motion box from ``velocity`` (rad/s, the previous
        period's; None: at rest). With ``method='coupled'`` the first step's exact solve also
        starts from the bounds held at the last step of the previous call (a joint at its
        velocity budget tends to stay there): this saves working-set passes, never changes the
        step, which is the unique minimiser of a strictly convex problem. ``should_stop`` as in
        :meth:`solve`. A joint of ``q`` outside its position limits moves only back towards
        them. ``leash`` (with limits enforced): the motion also keeps to that band as far as
        the limits allow (:class:`.motion_limits.Leash`).
        """
        start_time = time.perf_counter()
        settings = self.settings
        _check_period(dt)
        model = self.model
        target, start = checked_request(settings, target_position, target_orientation, 'q', q,
                                        model.n, model.target_bound)
        previous = self._velocity(velocity)
        compute_budget = _budget('compute_budget', compute_budget)
        seed = start
        lower, upper = containing(model.lower, model.upper, start)
        if not settings.enforce_limits:
            bounds = self._bounds()
        elif model.acceleration_limited or leash is not None:
            goal, goal_velocity = (self._goal_motion(target, start, dt)
                                   if model.acceleration_limited else (None, None))
            bounds = StepBounds(lower, upper, start=start, motion=motion_box(
                start, previous, dt, lower, upper, model.velocity_limits,
                model.acceleration_limits, model.deceleration_limits, goal, goal_velocity,
                leash), velocity_reach=model.velocity_limits * dt)
            seed = clip(start, *bounds.box(start))
        else:
            bounds = StepBounds(lower, upper, model.velocity_limits * dt, start)
        deadline = None if compute_budget is None else start_time + compute_budget
        held = self._period_held
        if held is not None and (held.shape != start.shape or bounds.motion is None):
            held = None
        limited = (settings.posture_weight and settings.enforce_limits
                   and model.acceleration_limited)
        posture = self._posture(start, settings.posture_weight, relative=True, braking=(
            model.deceleration_limits * dt * dt if limited else None), shorten=True)
        run = iterate(self._rule(target, bounds, held, posture), self.model.tip_state, target,
                      seed, deadline, settings.max_iterations, period=settings.enforce_limits,
                      progress_stop=self._progress_stop(),
                      continuous=settings.period_stop is _CONTINUOUS,
                      refine=0 if posture is None else 1,
                      ceiling=COST_FLOOR * settings.position_tolerance ** 2,
                      correct=POSTURE_CORRECTIONS, should_stop=should_stop)
        if run.iterations:
            self._period_held = run.held
        # A step to a bound, from a state the box cannot brake, can round past a limit.
        end = clip(run.q, lower, upper) if settings.enforce_limits else run.q
        moved = (end - start) / dt
        return PeriodResult(end, moved, run.position_error,
                            run.orientation_error, run.status is _CONVERGED,
                            run.iterations, run.cases, run.backtracks > 0,
                            time.perf_counter() - start_time, run.status,
                            (moved - previous) / dt)

    def brake(self, q: ArrayLike, velocity: ArrayLike | None, dt: float,
              target_position: ArrayLike,
              target_orientation: ArrayLike | None = None) -> PeriodResult:
        """
        One control period braking as hard as the deceleration limits allow, towards rest.

        For an arm that must stop (no goal, the end of a path): from a state the motion box
        admits, the braking step is in it (:mod:`.motion_limits`). Without limits enforced, or
        without deceleration limits, the arm stops at once. The errors are those to the target.
        """
        start_time = time.perf_counter()
        model, settings = self.model, self.settings
        _check_period(dt)
        target, start = checked_request(settings, target_position, target_orientation, 'q', q,
                                        model.n, model.target_bound)
        previous = self._velocity(velocity)
        moved = start
        if settings.enforce_limits:
            moved = clip(start + braking_step(previous, model.deceleration_limits, dt) * dt,
                         *containing(model.lower, model.upper, start))
        _, position, rotation = model.tip_state(moved)
        _, reached, position_error, rotation_error = target.evaluate(position, rotation)
        rate = (moved - start) / dt
        return PeriodResult(moved, rate, float(np.linalg.norm(position_error)),
                            0.0 if rotation_error is None else float(
                                np.linalg.norm(rotation_error)),
                            bool(reached), 0, np.zeros(model.n, np.int8), False,
                            time.perf_counter() - start_time,
                            Status.CONVERGED if reached else Status.STALLED,
                            (rate - previous) / dt)

    def track(self, positions: ArrayLike, dt: float, q0: ArrayLike,
              orientations: ArrayLike | None = None, velocity0: ArrayLike | None = None,
              come_to_rest: bool = True, compute_budget: float | None = None,
              should_stop: ShouldStop | None = None) -> TrackResult:
        """
        Follow one target per control period ``dt`` (the paper's "for t = 1 to t_final").

        The periods of :meth:`periods`, as arrays.
        """
        return TrackResult.of(list(self.periods(positions, dt, q0, orientations, velocity0,
                                                come_to_rest, compute_budget, should_stop)))

    def periods(self, positions: ArrayLike, dt: float, q0: ArrayLike,
                orientations: ArrayLike | None = None, velocity0: ArrayLike | None = None,
                come_to_rest: bool = True, compute_budget: float | None = None,
                should_stop: ShouldStop | None = None) -> Iterator[PeriodResult]:
        """
        Yield the control periods that follow one target each, computed as they are asked for.

        Each is :meth:`step_period` with ``compute_budget`` (seconds per period; None: no
        limit), from the joint velocity ``velocity0`` (None: at rest). With acceleration limits and
        ``come_to_rest``, periods towards the last target follow until it is reached slowly
        enough to stop in one period (at most SETTLE_PERIODS of them), then braking periods
        (:meth:`brake`) until the arm is at rest, so the motion ends at rest. Once
        ``should_stop()`` is true, every remaining period ends before its first iteration.
        """
        points = np.asarray(positions, dtype=float)
        if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
            raise RequestError(f'positions must have shape (T, 3), got {points.shape}')
        rotations = None if orientations is None else np.asarray(orientations, dtype=float)
        if rotations is not None and rotations.shape != (len(points), 3, 3):
            raise RequestError(f'orientations must have shape ({len(points)}, 3, 3), '
                               f'got {rotations.shape}')
        q, velocity = q0, self._velocity(velocity0)
        period = None
        for t, position in enumerate(points):
            period = self.step_period(q, position, dt,
                                      None if rotations is None else rotations[t],
                                      compute_budget, velocity, should_stop)
            yield period
            q, velocity = period.q, period.velocity
        if come_to_rest and self.settings.enforce_limits and self.model.acceleration_limited:
            last = None if rotations is None else rotations[-1]
            stop = self.model.deceleration_limits * dt      # a period can stop from this
            for _ in range(SETTLE_PERIODS):       # on to the last target, braking onto it
                assert period is not None
                if period.converged and np.all(np.abs(velocity) <= stop):
                    break
                period = self.step_period(q, points[-1], dt, last, compute_budget, velocity,
                                          should_stop)
                yield period
                q, velocity = period.q, period.velocity
            while np.any(velocity):
                period = self.brake(q, velocity, dt, points[-1], last)
                yield period
                q, velocity = period.q, period.velocity

    def _goal_motion(self, target: Target, q: Array,
                     dt: float) -> tuple[Array | None, Array | None]:
        """
        Return the joint motion from ``q`` to ``target`` and how fast the target moves.

        (None, None) when ``q`` already meets the target's tolerances: goal braking keeps the
        arm from passing a target it approaches, and at the target it would hold every joint
        whose share of the (rounding-sized) remaining error is not exactly zero, the motion
        in the task's null space (the posture's) included; the limits still bound that motion.

        Both to first order (:func:`.motion_limits.goal_step`): the second from the change of
        the target since the last call (at rest the first time), J^+ (p_d - p_d,last) / dt,
        clamped to the velocity limits, which a target that jumps (a new goal) exceeds for one
        period. Taken from the targets, not from the joints: an arm moving in its null space
        must not read that as a target it follows.
        """
        jacobian, position, rotation = self.model.tip_state(q)
        last, self._period_target = self._period_target, target
        _, reached, position_error, rotation_error = target.evaluate(position, rotation)
        if reached:
            return None, None
        error = self._task_error(target, position_error, rotation_error)
        if target.rotation is None:
            jacobian = jacobian[:3]
        else:
            jacobian = np.vstack((jacobian[:3], np.sqrt(target.weight) * jacobian[3:]))
        if last is None or last.weight != target.weight or (last.rotation is None) != (
                target.rotation is None):
            return goal_step(jacobian, error), np.zeros(self.model.n)
        _, _, last_position_error, last_rotation_error = last.evaluate(position, rotation)
        moved = error - self._task_error(last, last_position_error, last_rotation_error)
        goal, follow = goal_step(jacobian, np.array((error, moved)))
        limits = self.model.velocity_limits
        return goal, clip(follow / dt, -limits, limits)

    @staticmethod
    def _task_error(target: Target, position_error: Array,
                    rotation_error: Array | None) -> Array:
        """Return the task error of ``target.evaluate``'s errors, orientation scaled by sqrt(w)."""
        if rotation_error is None:
            return position_error
        return np.concatenate((position_error, np.sqrt(target.weight) * rotation_error))

    def _velocity(self, velocity: ArrayLike | None) -> Array:
        """Return the previous period's joint velocity as an array; None is rest."""
        if velocity is None:
            return np.zeros(self.model.n)
        array = np.asarray(velocity, dtype=float)
        if array.shape != (self.model.n,) or not bounded(array, MAX_COORDINATE):
            raise RequestError(f'velocity must be {self.model.n} finite values within '
                               f'+-{MAX_COORDINATE:g} rad/s, got {array.tolist()}')
        return array

    def _progress_stop(self) -> ProgressStop | None:
        """Return what ends a period held short of its target by a motion bound, if anything."""
        if not self.settings.enforce_limits:
            return None
        if self.settings.method is _COUPLED:
            return ProgressStop.COST
        return ProgressStop.GAIN if self.model.acceleration_limited else None

    def _bounds(self, reach: Array | None = None, start: Array | None = None) -> StepBounds:
        """Return the step bounds of one loop: the joint limits if enforced, and ``reach``."""
        if self.settings.enforce_limits:
            return StepBounds(self.model.lower, self.model.upper, reach, start)
        n = self.model.n
        return StepBounds(np.full(n, -np.inf), np.full(n, np.inf), reach, start)

    def _rule(self, target: Target, bounds: StepBounds, held: NDArray[np.int8] | None = None,
              posture: Posture | None = None) -> StepRule:
        """Return a fresh step rule of the settings' method for one loop."""
        if self.settings.method is _COUPLED:
            return CoupledRule(target.weight, self.model.n, bounds, held, posture)
        return PaperRule(self.settings, target.weight, self.model.n, bounds, posture)

    def _posture(self, q: Array, gain: float, relative: bool = False,
                 braking: Array | None = None, shorten: bool = False) -> Posture | None:
        """
        Return the settings' posture objective (:class:`.posture.Posture`), None if off.

        A joint without position limits rests at the turn of its rest angle nearest to ``q``:
        its posture never unwinds whole turns.
        """
        settings, model = self.settings, self.model
        if not settings.posture_weight:
            return None
        if settings.rest_positions is None:
            rest = 0.5 * (model.finite_lower + model.finite_upper)
        elif len(settings.rest_positions) != model.n:
            raise ConfigError(f'rest_positions must have {model.n} values (one per joint), '
                              f'got {len(settings.rest_positions)}')
        else:
            rest = np.array(settings.rest_positions)
        if model.unbounded.any():
            turns = np.round((q - rest) / (2.0 * np.pi))
            rest = np.where(model.unbounded, rest + 2.0 * np.pi * turns, rest)
        return Posture(rest, gain, relative, braking, shorten)

    def _settled(self, run: Run, target: Target, bounds: StepBounds, deadline: float | None,
                 posture: Posture) -> Run:
        """Return the converged ``run`` slid by posture steps within the tolerances."""
        remaining = self.settings.max_iterations - run.iterations
        if remaining <= 0:
            return run
        settled = iterate(self._rule(target, bounds, posture=posture),
                          self.model.tip_state, target, run.q, deadline, remaining,
                          refine=remaining, ceiling=math.inf)
        settled.iterations += run.iterations
        settled.backtracks += run.backtracks
        if not settled.iterations > run.iterations:
            settled.cases = run.cases
        return settled

    def _restarted(self, q: Array, target: Target, bounds: StepBounds, deadline: float | None,
                   seed: Array, should_stop: ShouldStop | None) -> tuple[Run, int]:
        """
        Coupled iterations from ``q``, restarted from random seeds while progress stalls.

        An attempt that neither converges nor runs out of time within ATTEMPT_ITERATIONS, or
        whose cost stops falling (a plateau: not halved over PLATEAU_ITERATIONS, typically a
        local minimum with joints at their limits), is followed by one from a configuration
        of :func:`restart_seeds`, seeded from the request (target and seed), so the same
        request gives the same answer (unless the time budget cuts the sequence short).
        Returns the converged attempt, else the lowest-cost one, with the iterations and
        backtracks of all, and the restarts.
        """
        remaining = self.settings.max_iterations
        best: Run | None = None
        restarts, total, backtracks = 0, 0, 0
        seeds: Iterator[Array] | None = None
        while True:
            run = iterate(self._rule(target, bounds), self.model.tip_state, target, q, deadline,
                          min(remaining, ATTEMPT_ITERATIONS), plateau=PLATEAU_ITERATIONS,
                          should_stop=should_stop)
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
            if seeds is None:
                seeds = restart_seeds(target.key() + seed.tobytes(), self.model.finite_lower,
                                      self.model.finite_upper, self.model.unbounded, seed)
            q = next(seeds)
            restarts += 1
        best.iterations, best.backtracks = total, backtracks
        return best, restarts


def _check_period(dt: float) -> None:
    """Refuse a control period outside [MIN_PERIOD, MAX_PERIOD] (NaN too)."""
    if not MIN_PERIOD <= dt <= MAX_PERIOD:
        raise RequestError(f'dt must be a number of seconds in [{MIN_PERIOD:g}, '
                           f'{MAX_PERIOD:g}], got {dt}')


def _budget(name: str, seconds: float | None) -> float | None:
    """Return a time budget in seconds (None: none); refuse one that is not positive."""
    if seconds is not None and not seconds > 0:
        raise RequestError(f'{name} must be a positive number of seconds or None, got {seconds}')
    return seconds


def restart_seeds(key: bytes, lower: Array, upper: Array, unbounded: NDArray[np.bool_],
                  seed: Array) -> Iterator[Array]:
    """
    Yield the restart configurations of one request, drawn by a generator seeded by ``key``.

    Uniform over the middle RESTART_SPAN of each joint's range [lower, upper], away from the
    limits where the minima that stall an attempt lie; an ``unbounded`` joint (no limits to
    keep away from) over a whole turn about its ``seed`` angle, so that no answer is turns away.
    """
    rng = np.random.default_rng(np.frombuffer(key, dtype=np.uint32))
    middle = np.where(unbounded, seed, 0.5 * (upper + lower))
    half = np.where(unbounded, np.pi, RESTART_SPAN * 0.5 * (upper - lower))
    while True:
        yield rng.uniform(middle - half, middle + half)

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The solver: one IK query, one control period, or a whole path, under the joint limits.

The method and where it departs from the paper: doc/design.md, "The method".
"""

from collections.abc import Callable, Iterator
import functools
import itertools
import time

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .bounds import containing, StepBounds
from .coupled_rule import CoupledRule
from .loop import ATTEMPT_ITERATIONS, Budget, COST_FLOOR, period, PeriodBudget, \
    PeriodRules, Plateau, PLATEAU_FRACTION, ProgressStop, Run, search, SEED_HELD_FRACTION, \
    settle, ShouldStop
from .model import ArmModel
from .motion_limits import braking_step, goal_step, JointLimits, Leash, motion_box, \
    TargetMotion
from .numerics import Array, clip, concatenate
from .paper_rule import PaperRule
from .posture import Posture
from .results import IKResult, PeriodResult, Status, TrackResult
from .rule import StepRule
from .settings import Method, PeriodStop, SolverSettings
from .target import as_float, as_floats, bounded, checked_configuration, checked_target, \
    MAX_COORDINATE, Target
from ..exceptions import ConfigError, RequestError

RESTART_SPAN = 0.8       # restart seeds: over the middle 80 % of each joint range ...
RESTART_CYCLE = 1024     # ... in cells of a scrambled Halton sequence, distinct for this many
HALTON_JOINTS = 12       # ... for the first joints; those past them are drawn independently
SETTLE_PERIODS = 200     # track(): periods onto the last target before braking to rest
MIN_PERIOD, MAX_PERIOD = 1e-6, 3600.0     # s; the control periods a call may ask for
# When a restarted search's first attempt gives up, and when an attempt from a restart seed
# does (made once: a NamedTuple built by keyword costs as much as a numpy call).
_FIRST_PLATEAU = Plateau(held=SEED_HELD_FRACTION)
_RESTART_PLATEAU = Plateau(held=PLATEAU_FRACTION)


class ActiveSetIK:
    """
    Inverse kinematics by the paper's per-joint active-set method, or its coupled variant.

    Parameters
    ----------
    model
        The arm. It may be reassigned between calls, as ``settings`` may; a change
        takes effect at the next call.
    settings
        The solver's tuning (default: ``SolverSettings()``).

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
        Solve one IK query from ``seed``: iterate until converged, stalled or out of budget.

        Parameters
        ----------
        target_position
            Tip position (3,), m, in the base frame.
        seed
            Start configuration (n,); clamped into the limits if outside them.
        target_orientation
            Tip rotation matrix (3, 3), or None for position only.
        time_budget
            Seconds for the call (default: ``settings.time_budget``; None: none).
        should_stop
            Asked before every iteration; True ends the solve (INTERRUPTED).

        Returns
        -------
        IKResult
            The answer; with a posture, the converged answer slid towards the rest.

        Raises
        ------
        RequestError
            A target, seed or budget that is not a valid request.
        ConfigError
            ``rest_positions`` of the wrong length.

        """
        settings, model = self.settings, self.model
        target = checked_target(settings, target_position, target_orientation, model.target_bound)
        start = checked_configuration('seed', seed, model.n)
        seconds = _budget('time_budget', time_budget if time_budget is not None
                          else settings.time_budget)
        deadline = None if seconds is None else time.perf_counter() + seconds
        q = clip(start, model.lower, model.upper) if settings.enforce_limits else start
        # Clamping changes a bit of the seed only if it changes a joint (or a -0.0).
        seed_clamped = q.tobytes() != start.tobytes() and bool((q != start).any())
        bounds = self._bounds(None if settings.max_step is None
                              else np.full(model.n, settings.max_step))
        if settings.method is Method.COUPLED:
            run, restarts = self._restarted(q, target, bounds, deadline, start, should_stop)
        else:
            run = search(self._rule(target, bounds), model.tip_state, target, q,
                         Budget(settings.max_iterations, deadline, should_stop))
            restarts = 0
        posture = self._posture(run.q, 1.0)
        if posture is not None and run.status is Status.CONVERGED:
            run = self._settled(run, target, bounds, deadline, posture)
        return _result(run, seed_clamped, restarts)

    def step_period(self, q: ArrayLike, target_position: ArrayLike, dt: float,
                    target_orientation: ArrayLike | None = None,
                    velocity: ArrayLike | None = None, budget: PeriodBudget = PeriodBudget(),
                    leash: Leash | None = None) -> PeriodResult:
        """
        Run one control period of the paper's outer loop, warm-started from ``q``.

        The iterations share the period's motion: the velocity limits times dt and, with
        acceleration limits, the motion box from ``velocity``. A joint outside its position
        limits moves only back towards them.

        Parameters
        ----------
        q
            The configuration at the start of the period (n,).
        target_position
            The period's tip position (3,), m.
        dt
            The control period, s.
        target_orientation
            The period's tip rotation (3, 3), or None.
        velocity
            The previous period's joint velocity (n,), rad/s (None: at rest).
        budget
            Its compute time and early stop (default: none).
        leash
            With limits enforced, a band the motion keeps to as far as the limits allow; not
            checked (the node's is around a measured state its intake checked).

        Returns
        -------
        PeriodResult
            The period's outcome.

        Raises
        ------
        RequestError
            A target, state, period or budget that is not a valid request.
        ConfigError
            ``rest_positions`` of the wrong length.

        """
        start_time = time.perf_counter()
        settings, model = self.settings, self.model
        target, start, previous, dt = self._period_request(q, target_position,
                                                           target_orientation, dt, velocity)
        seconds = _budget('compute_budget', budget.seconds)
        limits = containing(model.lower, model.upper, start)
        bounds, seed = self._period_bounds(target, start, previous, dt, limits, leash)
        rule = self._rule(target, bounds, self._warm_start(start, bounds),
                          self._period_posture(start, dt))
        run = period(rule, model.tip_state, target, seed,
                     Budget(settings.max_iterations,
                            None if seconds is None else start_time + seconds,
                            budget.should_stop),
                     self._period_rules())
        if run.iterations:
            self._period_held = run.held
        # A step to a bound, from a state the box cannot brake, can round past a limit.
        end = clip(run.q, *limits) if settings.enforce_limits else run.q
        moved = (end - start) / dt
        return PeriodResult(q=end, velocity=moved, position_error=run.position_error,
                            orientation_error=run.orientation_error,
                            converged=run.status is Status.CONVERGED,
                            iterations=run.iterations, cases=run.cases,
                            backtracked=run.backtracks > 0,
                            compute_time=time.perf_counter() - start_time, status=run.status,
                            acceleration=(moved - previous) / dt)

    def brake(self, q: ArrayLike, velocity: ArrayLike | None, dt: float,
              target_position: ArrayLike,
              target_orientation: ArrayLike | None = None) -> PeriodResult:
        """
        Run one control period braking as hard as the deceleration limits allow, towards rest.

        For an arm that must stop (no goal, the end of a path): from a state the motion box
        admits, the braking step is in it (doc/design.md, "The motion box"). Without limits
        enforced, or without deceleration limits, the arm stops at once.

        Parameters
        ----------
        q
            The arm's configuration (n,).
        velocity
            Its velocity (n,), rad/s (None: at rest).
        dt
            The control period, s.
        target_position
            The target the errors are measured to (3,), m.
        target_orientation
            Its rotation (3, 3), or None.

        Returns
        -------
        PeriodResult
            The braking period, CONVERGED if it ends within the tolerances, else STALLED.

        Raises
        ------
        RequestError
            A target, state or period that is not a valid request.

        """
        start_time = time.perf_counter()
        model, settings = self.model, self.settings
        target, start, previous, dt = self._period_request(q, target_position,
                                                           target_orientation, dt, velocity)
        moved = start
        if settings.enforce_limits:
            moved = clip(start + braking_step(previous, model.deceleration_limits, dt) * dt,
                         *containing(model.lower, model.upper, start))
        _, position, rotation = model.tip_state(moved)
        _, reached, position_error, rotation_error = target.evaluate(position, rotation)
        rate = (moved - start) / dt
        return PeriodResult(q=moved, velocity=rate,
                            position_error=float(np.linalg.norm(position_error)),
                            orientation_error=0.0 if rotation_error is None else float(
                                np.linalg.norm(rotation_error)),
                            converged=bool(reached), iterations=0,
                            cases=np.zeros(model.n, np.int8), backtracked=False,
                            compute_time=time.perf_counter() - start_time,
                            status=Status.CONVERGED if reached else Status.STALLED,
                            acceleration=(rate - previous) / dt)

    def track(self, positions: ArrayLike, dt: float, q0: ArrayLike,
              orientations: ArrayLike | None = None, velocity0: ArrayLike | None = None,
              come_to_rest: bool = True, budget: PeriodBudget = PeriodBudget()) -> TrackResult:
        """
        Follow one target per control period ``dt`` (the paper's "for t = 1 to t_final").

        The arguments are :meth:`periods`'s.

        Returns
        -------
        TrackResult
            The periods of :meth:`periods`, as arrays.

        Raises
        ------
        RequestError
            As :meth:`periods`.

        """
        return TrackResult.of(list(self.periods(positions, dt, q0, orientations, velocity0,
                                                come_to_rest, budget)))

    def periods(self, positions: ArrayLike, dt: float, q0: ArrayLike,
                orientations: ArrayLike | None = None, velocity0: ArrayLike | None = None,
                come_to_rest: bool = True,
                budget: PeriodBudget = PeriodBudget()) -> Iterator[PeriodResult]:
        """
        Yield the control periods that follow one target each, computed as they are asked for.

        With acceleration limits and ``come_to_rest``, periods towards the last target follow
        until it is reached slowly enough to stop in one period (at most SETTLE_PERIODS of
        them), then braking periods (:meth:`brake`) until the arm is at rest.

        Parameters
        ----------
        positions
            One tip position per period (T, 3), m.
        dt
            The control period, s.
        q0
            The start configuration (n,).
        orientations
            One tip rotation per period (T, 3, 3), or None.
        velocity0
            The start velocity (n,), rad/s (None: at rest).
        come_to_rest
            End at rest (with acceleration limits).
        budget
            Each period's compute time and early stop (default: none); once its
            ``should_stop`` is True, every remaining period ends before its first iteration.

        Yields
        ------
        PeriodResult
            Each period's :meth:`step_period` (or :meth:`brake`) outcome.

        Raises
        ------
        RequestError
            Targets of the wrong shape, or a period :meth:`step_period` refuses.

        """
        points = as_floats('positions', positions)
        if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
            raise RequestError(f'positions must have shape (T, 3), got {points.shape}')
        rotations = None if orientations is None else as_floats('orientations', orientations)
        if rotations is not None and rotations.shape != (len(points), 3, 3):
            raise RequestError(f'orientations must have shape ({len(points)}, 3, 3), '
                               f'got {rotations.shape}')
        q, velocity = q0, self._velocity(velocity0)
        outcome = None
        for t, position in enumerate(points):
            outcome = self.step_period(q, position, dt,
                                       None if rotations is None else rotations[t],
                                       velocity, budget)
            yield outcome
            q, velocity = outcome.q, outcome.velocity
        if come_to_rest and self.settings.enforce_limits and self.model.acceleration_limited:
            assert outcome is not None
            yield from self._to_rest(outcome, points[-1],
                                     None if rotations is None else rotations[-1], dt, budget)

    def _to_rest(self, last: PeriodResult, position: Array, rotation: Array | None, dt: float,
                 budget: PeriodBudget) -> Iterator[PeriodResult]:
        """Yield the periods onto the last target, braking onto it, then those to rest."""
        stop = self.model.deceleration_limits * dt      # a period can stop from this
        outcome, q, velocity = last, last.q, last.velocity
        for _ in range(SETTLE_PERIODS):
            if outcome.converged and np.all(np.abs(velocity) <= stop):
                break
            outcome = self.step_period(q, position, dt, rotation, velocity, budget)
            yield outcome
            q, velocity = outcome.q, outcome.velocity
        while np.any(velocity):
            outcome = self.brake(q, velocity, dt, position, rotation)
            yield outcome
            q, velocity = outcome.q, outcome.velocity

    def _period_request(self, q: ArrayLike, position: ArrayLike, rotation: ArrayLike | None,
                        dt: float, velocity: ArrayLike | None
                        ) -> tuple[Target, Array, Array, float]:
        """Return a period's checked target, configuration, previous velocity and period."""
        period = _checked_period(dt)
        target = checked_target(self.settings, position, rotation, self.model.target_bound)
        start = checked_configuration('q', q, self.model.n)
        return target, start, self._velocity(velocity), period

    def _period_bounds(self, target: Target, start: Array, previous: Array, dt: float,
                       limits: tuple[Array, Array],
                       leash: Leash | None) -> tuple[StepBounds, Array]:
        """
        Return a period's step bounds and the start of its iterations.

        With acceleration limits (or a leash) the motion box may exclude standing still: the
        iterations then start at its point closest to ``start`` (doc/design.md, "The motion
        box").
        """
        model = self.model
        if not self.settings.enforce_limits:
            return self._bounds(), start
        if not (model.acceleration_limited or leash is not None):
            return StepBounds(*limits, model.velocity_limits * dt, start), start
        joint_limits = JointLimits(*limits, model.velocity_limits, model.acceleration_limits,
                                   model.deceleration_limits)
        box = motion_box(start, previous, dt, joint_limits, self._goal_motion(target, start, dt)
                         if model.acceleration_limited else None, leash)
        bounds = StepBounds(*limits, start=start, motion=box,
                            velocity_reach=model.velocity_limits * dt)
        return bounds, clip(start, *bounds.box(start))

    def _warm_start(self, start: Array, bounds: StepBounds) -> NDArray[np.int8] | None:
        """Return the held bounds of the last period's last step, if they apply to this one."""
        held = self._period_held
        if held is not None and (held.shape != start.shape or bounds.motion is None):
            return None
        return held

    def _period_rules(self) -> PeriodRules:
        """Return how a control period of these settings ends."""
        settings = self.settings
        if not settings.enforce_limits:
            progress = None
        elif settings.method is Method.COUPLED:
            progress = ProgressStop.COST
        else:
            progress = ProgressStop.GAIN if self.model.acceleration_limited else None
        return PeriodRules(settings.enforce_limits, progress,
                           settings.period_stop is PeriodStop.CONTINUOUS,
                           bool(settings.posture_weight),
                           COST_FLOOR * settings.position_tolerance ** 2)

    def _goal_motion(self, target: Target, q: Array, dt: float) -> TargetMotion | None:
        """
        Return the joint motion from ``q`` to ``target`` and how fast the target moves.

        None when ``q`` meets the target's tolerances. Both to first order
        (:func:`.motion_limits.goal_step`); the target's speed from its change since the
        last call (doc/design.md, "The motion box").
        """
        jacobian, position, rotation = self.model.tip_state(q)
        last, self._period_target = self._period_target, target
        _, reached, position_error, rotation_error = target.evaluate(position, rotation)
        if reached:
            return None
        error = _task_error(target, position_error, rotation_error)
        if target.rotation is None:
            jacobian = jacobian[:3]
        else:
            jacobian = np.vstack((jacobian[:3], np.sqrt(target.weight) * jacobian[3:]))
        if last is None or last.weight != target.weight or (last.rotation is None) != (
                target.rotation is None):
            return TargetMotion(goal_step(jacobian, error), np.zeros(self.model.n))
        _, _, last_position_error, last_rotation_error = last.evaluate(position, rotation)
        moved = error - _task_error(last, last_position_error, last_rotation_error)
        goal, follow = goal_step(jacobian, np.array((error, moved)))
        limits = self.model.velocity_limits
        return TargetMotion(goal, clip(follow / dt, -limits, limits))

    def _velocity(self, velocity: ArrayLike | None) -> Array:
        """Return the previous period's joint velocity as an array; None is rest."""
        if velocity is None:
            return np.zeros(self.model.n)
        array = as_floats('velocity', velocity)
        if array.shape != (self.model.n,) or not bounded(array, MAX_COORDINATE):
            raise RequestError(f'velocity must be {self.model.n} finite values within '
                               f'+-{MAX_COORDINATE:g} rad/s, got {array.tolist()}')
        return array

    def _bounds(self, reach: Array | None = None, start: Array | None = None) -> StepBounds:
        """Return the step bounds of one loop: the joint limits if enforced, and ``reach``."""
        if self.settings.enforce_limits:
            return StepBounds(self.model.lower, self.model.upper, reach, start)
        n = self.model.n
        return StepBounds(np.full(n, -np.inf), np.full(n, np.inf), reach, start)

    def _rule(self, target: Target, bounds: StepBounds, held: NDArray[np.int8] | None = None,
              posture: Posture | None = None,
              task_error: Callable[[Array], Array] | None = None) -> StepRule:
        """
        Return a fresh step rule of the settings' method for one loop.

        ``task_error``: the coupled rule's curvature correction (the paper's rule has none).
        """
        if self.settings.method is Method.COUPLED:
            return CoupledRule(target.weight, self.model.n, bounds, held, posture, task_error)
        return PaperRule(self.settings, target.weight, self.model.n, bounds, posture)

    def _period_posture(self, start: Array, dt: float) -> Posture | None:
        """Return a control period's posture objective, None if off."""
        settings, model = self.settings, self.model
        limited = (settings.posture_weight and settings.enforce_limits
                   and model.acceleration_limited)
        return self._posture(start, settings.posture_weight, relative=True, braking=(
            model.deceleration_limits * dt * dt if limited else None), shorten=True)

    def _posture(self, q: Array, gain: float, relative: bool = False,
                 braking: Array | None = None, shorten: bool = False) -> Posture | None:
        """
        Return the settings' posture objective (:class:`.posture.Posture`), None if off.

        A joint without position limits rests at the turn of its rest angle nearest to ``q``.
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
        settled = settle(self._rule(target, bounds, posture=posture), self.model.tip_state,
                         target, run.q, Budget(remaining, deadline))
        settled.iterations += run.iterations
        settled.backtracks += run.backtracks
        if not settled.iterations > run.iterations:
            settled.cases = run.cases
        return settled

    def _restarted(self, q: Array, target: Target, bounds: StepBounds, deadline: float | None,
                   seed: Array, should_stop: ShouldStop | None) -> tuple[Run, int]:
        """
        Search from ``q``, restarted from :func:`restart_seeds` while attempts stall.

        Restart attempts of the coupled method correct their steps for the curvature of a
        valley (:meth:`_restart_rule`). Returns the converged attempt, else the lowest-cost
        one, with the iterations and backtracks of all, and the number of restarts
        (doc/design.md, "Restarts, plateau stop and damping on several arms").
        """
        remaining = self.settings.max_iterations
        best: Run | None = None
        restarts, total, backtracks = 0, 0, 0
        seeds: Iterator[Array] | None = None
        cut_short = (Status.TIME_BUDGET, Status.INTERRUPTED)
        rule = self._rule(target, bounds)
        while True:
            # Every attempt also ends on a held step that does not pay, a restart's sooner.
            run = search(rule, self.model.tip_state, target, q,
                         Budget(min(remaining, ATTEMPT_ITERATIONS), deadline, should_stop),
                         _RESTART_PLATEAU if restarts else _FIRST_PLATEAU)
            total += run.iterations
            backtracks += run.backtracks
            remaining -= run.iterations
            if run.status is Status.CONVERGED:
                best = run
                break
            if best is None or (target.cost(run.position_error, run.orientation_error)
                                < target.cost(best.position_error, best.orientation_error)):
                best = run
            if run.status in cut_short or remaining <= 0:
                best.status = run.status if run.status in cut_short else Status.MAX_ITERATIONS
                break
            if seeds is None:
                seeds = restart_seeds(target.key() + seed.tobytes(), self.model.finite_lower,
                                      self.model.finite_upper, self.model.unbounded, seed)
            q = next(seeds)
            rule = self._restart_rule(target, bounds)
            restarts += 1
        best.iterations, best.backtracks = total, backtracks
        return best, restarts

    def _restart_rule(self, target: Target, bounds: StepBounds) -> StepRule:
        """
        Return the rule of an attempt from a restart seed.

        The coupled method's steps on a valley floor get the curvature correction there; the
        paper's rule stays the paper's.
        """
        tip_state = self.model.tip_state

        def task_error(q: Array) -> Array:
            _, position, rotation = tip_state(q)
            _, _, position_error, rotation_error = target.evaluate(position, rotation)
            if rotation_error is None:
                return position_error
            return concatenate((position_error, rotation_error))

        return self._rule(target, bounds, task_error=task_error)


def restart_seeds(key: bytes, lower: Array, upper: Array, unbounded: NDArray[np.bool_],
                  seed: Array) -> Iterator[Array]:
    """
    Yield the restart configurations of one request, from a generator seeded by ``key``.

    The k-th seed is the k-th point of a Halton sequence, joint i in base the i-th prime
    (2 for the first joint), each digit place of each joint scrambled by a random
    permutation of its digits, and jittered uniformly within its finest cell: every joint's
    seeds cover its span evenly from the first ones on (doc/design.md, "Restarts, plateau
    stop and damping on several arms"). Joints past the first HALTON_JOINTS are drawn
    uniformly, each seed on its own.

    Parameters
    ----------
    key
        The request's bytes: the same request gets the same seeds.
    lower, upper
        The finite joint ranges (n,).
    unbounded
        Which joints have no position limit (n,).
    seed
        The request's seed (n,).

    Yields
    ------
    Array
        Configurations over the middle RESTART_SPAN of each range; for an unbounded joint,
        over a whole turn about its ``seed`` angle.

    """
    rng = np.random.default_rng(np.frombuffer(key, dtype=np.uint32))
    middle = np.where(unbounded, seed, 0.5 * (upper + lower))
    half = np.where(unbounded, np.pi, RESTART_SPAN * 0.5 * (upper - lower))
    low = middle - half
    width = (middle + half) - low
    n = len(low)
    m = min(n, HALTON_JOINTS)
    bases, divisors, weights, finest, offsets, padding = _halton_layout(m)
    # One permutation of the digits 0 .. base - 1 per joint and place, by sorting random keys;
    # values[j, l, d] is digit d's share of joint j's coordinate at place l (flat, from
    # offsets[j, l]). The padding sorts the digits past a joint's base last, where no index
    # reads them. A stable sort: the default one's order of equal keys depends on numpy's
    # SIMD dispatch, and it takes three times as long on these short rows.
    keys = rng.random(padding.shape)
    keys += padding
    values = (keys.argsort(axis=2, kind='stable') * weights[:, :, None]).ravel()
    for k in itertools.count():
        index = (k // divisors % bases + offsets).astype(np.intp)
        point = values.take(index).sum(axis=1) + finest * rng.random(m)
        yield low + width * (point if m == n else np.concatenate([point, rng.random(n - m)]))


@functools.cache
def _halton_layout(n: int) -> tuple[Array, Array, Array, Array, Array, Array]:
    """
    Return what the restart seeds of n joints share: bases, places, weights, cells and more.

    Joint i's base b (``bases``, n x 1) is the i-th prime; its digit places (``divisors``
    b^l, n x places) are as many as RESTART_CYCLE takes in base 2, the weight b^-(l+1) of a
    place past RESTART_CYCLE cells 0; its finest cell (n,) is its smallest weight; row (j, l)
    of the flat digit values starts at ``offsets[j, l]``; ``padding`` (n x places x the
    largest base) is 0 for joint j's digits below its base, 2 past them (above any key in
    [0, 1)). Cached: it depends on n alone.
    """
    primes: list[int] = []
    candidate = 2
    while len(primes) < n:
        if all(candidate % p for p in primes):
            primes.append(candidate)
        candidate += 1
    bases: Array = np.array(primes, dtype=float)[:, None]
    divisors: Array = bases ** np.arange(RESTART_CYCLE.bit_length() - 1, dtype=float)
    weights: Array = np.where(divisors < RESTART_CYCLE, 1.0 / (bases * divisors), 0.0)
    finest: Array = weights.min(axis=1, where=weights > 0.0, initial=1.0)
    offsets: Array = np.arange(divisors.size, dtype=float).reshape(divisors.shape) * primes[-1]
    padding: Array = np.where(np.arange(primes[-1]) < bases[:, :, None], 0.0, 2.0).repeat(
        divisors.shape[1], axis=1)
    return bases, divisors, weights, finest, offsets, padding


def _result(run: Run, seed_clamped: bool, restarts: int) -> IKResult:
    """
    Return the IKResult of a solve's ``run``.

    Built as the frozen dataclass's ``__init__`` builds it, its fields in the instance's
    ``__dict__``, without the ``object.__setattr__`` call per field that costs as much as
    the rest of a solve's return (benchmarks/README.md, "Cost per iteration").
    """
    result = object.__new__(IKResult)
    result.__dict__.update(q=run.q, converged=run.status is Status.CONVERGED,
                           position_error=run.position_error,
                           orientation_error=run.orientation_error, iterations=run.iterations,
                           status=run.status, backtracks=run.backtracks,
                           seed_clamped=seed_clamped, cases=run.cases, restarts=restarts)
    return result


def _task_error(target: Target, position_error: Array, rotation_error: Array | None) -> Array:
    """Return the task error of ``target.evaluate``'s errors, orientation scaled by sqrt(w)."""
    if rotation_error is None:
        return position_error
    return concatenate((position_error, np.sqrt(target.weight) * rotation_error))


def _checked_period(dt: float) -> float:
    """Return the control period as a float; refuse one outside [MIN_PERIOD, MAX_PERIOD] (NaN)."""
    seconds = as_float('dt', dt)
    if not MIN_PERIOD <= seconds <= MAX_PERIOD:
        raise RequestError(f'dt must be a number of seconds in [{MIN_PERIOD:g}, '
                           f'{MAX_PERIOD:g}], got {dt}')
    return seconds


def _budget(name: str, seconds: float | None) -> float | None:
    """Return a time budget in seconds (None: none); refuse one that is not positive."""
    seconds = None if seconds is None else as_float(name, seconds)
    if seconds is not None and not seconds > 0:
        raise RequestError(f'{name} must be a positive number of seconds or None, got {seconds}')
    return seconds

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
r"""
The iteration of the paper's Section 3: per-joint active-set steps until the error is small.

Cost (Eq. 1), extended by an optional orientation term (beyond the paper):

    J(theta) = 1/2 ||p(theta) - p_d||^2 + 1/2 w ||log(R(theta) R_d^T)||^2

with gradient c = J_p^T (p - p_d) + w J_w^T log(R R_d^T) (Eq. 20; the log map's Jacobian
drops out because its transpose maps the log vector to itself). Each iteration solves the
joint problems of :mod:`active_set` and updates theta <- theta + eta dtheta (Eq. 4).

Choices where the paper is loose:

* Stopping: the paper stops at a least-squares error ||p - p_d||^2 < 1e-6, i.e. a position
  error of sqrt(1e-6) = 1e-3 m; ``position_tolerance`` states it in metres directly
  (``SolverSettings.paper()`` gives the paper's values).
* Cost never rises: Section 4's Lyapunov argument (c_i dtheta_i < 0) holds only to first
  order, so a step that would raise J is halved until it does not (backtracking on eta);
  a shortened step stays inside the bounds because every bound contains zero.
* Velocity limits (``step_period``): the limit bounds the joint motion over a whole control
  period dt, summed over its inner iterations, |theta_end - theta_start| <= theta_dot_max dt,
  so each inner iteration gets the part of the budget that is left. With ``method='coupled'``
  a period whose step is held by a velocity bound ends when a step lowers J by less than a
  fraction 1e-4 of it: the arm gets little closer within this period (the next continues; of
  292 random velocity-limited periods, iterating on would have lowered J by at most 0.99 %),
  and the period no longer spends its compute budget on it. The paper's steps keep
  iterating, as in the paper: each takes eta of the budget that is left, so they reach a
  velocity bound only geometrically, and an early stop would leave the joints short of it.
* Joint 7: with the tip on its axis c_7 = 0 for position-only targets, so it moves only when
  orientation is used.
"""

from dataclasses import dataclass
import math
import time

import numpy as np
import pinocchio as pin

from .active_set import Case, clip, clipped_step, joint_steps
from .coupled import CoupledRule
from .kinematics import ArmModel

METHODS = ('paper', 'coupled')
STATUSES = ('converged', 'max_iterations', 'time_budget', 'stalled', 'velocity_limited')
_MIN_ETA = 1e-10     # backtracking stops here: no descent along this step
_MIN_STEP = 1e-14    # rad; a smaller step means a (constrained) stationary point
# A coupled control period whose step is held by a velocity bound ends when a step lowers the
# cost by less than this fraction: little is left to gain within the period's velocity budget.
_PERIOD_PROGRESS = 1e-4
_VELOCITY_CASES = (int(Case.VELOCITY), int(Case.BOTH))
# Step rules (_PaperRule, coupled.CoupledRule) work on the _StepBounds of a loop:
# propose(q, jacobian, cost, position error, rotation error or None) -> the trial configuration
# q + d with d within the bounds, or None at a stationary point; retry() -> a safer trial after
# a cost rise, or None to give up; accepted(); cases(q of the last proposal) -> the active
# constraint of each joint at the last step, as Case values; active -> the bounds held at the
# last accepted step (int8 sides, or None), the next control period's warm start.
_ATTEMPT_ITERATIONS = 30  # 'coupled' solve(): restart from a new seed after this many
_EYE3 = np.eye(3)
_ROTATION_TOLERANCE = 1e-6 + 1e-5 * _EYE3   # np.allclose(R R^T, I, atol=1e-6), elementwise


@dataclass(frozen=True)
class SolverSettings:
    """
    Tuning of :class:`ActiveSetIK`; invalid values raise ``ValueError``.

    ``method='paper'`` takes the per-joint steps of Section 2 (``q_gain``, ``learning_rate``);
    ``method='coupled'`` takes the exact coupled step of :mod:`coupled` with adapted damping
    and ignores those two.
    """

    method: str = 'paper'
    q_gain: float | tuple = 1.0
    learning_rate: float = 0.5
    position_tolerance: float = 1e-4
    orientation_tolerance: float = 1e-3
    max_iterations: int = 1000
    time_budget: float | None = None
    max_step: float | None = None
    enforce_limits: bool = True
    orientation_weight: float = 0.0

    def __post_init__(self):
        if self.method not in METHODS:
            raise ValueError(f'method must be one of {METHODS}, got {self.method!r}')
        gain = np.asarray(self.q_gain, dtype=float)
        if gain.ndim > 1 or not np.all(np.isfinite(gain)) or np.any(gain <= 0):
            raise ValueError(f'q_gain must be positive and finite, got {self.q_gain}')
        _require(0 < self.learning_rate <= 1, 'learning_rate must be in (0, 1]',
                 self.learning_rate)
        _require(self.position_tolerance > 0, 'position_tolerance must be positive',
                 self.position_tolerance)
        _require(self.orientation_tolerance > 0, 'orientation_tolerance must be positive',
                 self.orientation_tolerance)
        _require(self.max_iterations >= 1, 'max_iterations must be at least 1',
                 self.max_iterations)
        _require(self.time_budget is None or self.time_budget > 0,
                 'time_budget must be positive or None', self.time_budget)
        _require(self.max_step is None or self.max_step > 0,
                 'max_step must be positive or None', self.max_step)
        _require(self.orientation_weight >= 0, 'orientation_weight must be >= 0',
                 self.orientation_weight)

    @classmethod
    def paper(cls, **changes) -> 'SolverSettings':
        """Return the paper's Section 5 settings: q_i = 1, eta = 0.5, ||e||^2 < 1e-6."""
        return cls(**{'q_gain': 1.0, 'learning_rate': 0.5, 'position_tolerance': 1e-3,
                      **changes})


@dataclass(frozen=True)
class IKResult:
    """Outcome of :meth:`ActiveSetIK.solve`."""

    q: np.ndarray
    converged: bool
    position_error: float
    orientation_error: float
    iterations: int
    status: str
    backtracks: int
    seed_clamped: bool
    cases: np.ndarray
    restarts: int = 0


@dataclass(frozen=True)
class PeriodResult:
    """
    Outcome of one control period, :meth:`ActiveSetIK.step_period`.

    ``status`` is one of STATUSES; 'velocity_limited': the period ended short of the target with
    a velocity bound holding the step (no descent left within the period's budget, or, for
    ``coupled``, steps gaining under _PERIOD_PROGRESS of the cost); the next period goes on.
    """

    q: np.ndarray
    velocity: np.ndarray
    position_error: float
    orientation_error: float
    converged: bool
    iterations: int
    cases: np.ndarray
    backtracked: bool
    compute_time: float
    status: str


@dataclass(frozen=True)
class TrackResult:
    """Per-period arrays of :meth:`ActiveSetIK.track` (first axis: period)."""

    q: np.ndarray
    velocity: np.ndarray
    position_error: np.ndarray
    orientation_error: np.ndarray
    converged: np.ndarray
    iterations: np.ndarray
    cases: np.ndarray
    backtracked: np.ndarray
    compute_time: np.ndarray      # s spent in each period's step_period


@dataclass
class _Run:
    """Outcome of one inner iteration loop (one solve attempt or one control period)."""

    q: np.ndarray
    cases: np.ndarray
    status: str
    iterations: int
    backtracks: int
    position_error: float
    orientation_error: float
    held: np.ndarray | None = None     # the coupled rule's held bounds at the last step


class _Target:
    """A target pose with its tolerances: the cost, errors and convergence at a tip pose."""

    def __init__(self, position, rotation, settings):
        """Take a position (3,) and, if orientation is weighted, a rotation, both checked."""
        self.position = position
        self.rotation = rotation
        self.weight = settings.orientation_weight
        self._half_weight = 0.5 * self.weight
        # The rotation error's product runs every evaluation: a C-ordered transpose, once.
        self._rotation_t = None if rotation is None else np.ascontiguousarray(rotation.T)
        self._position_tolerance = settings.position_tolerance ** 2
        self._orientation_tolerance = settings.orientation_tolerance ** 2

    def key(self) -> bytes:
        """Return the target's bytes (position, and rotation when used), to seed restarts."""
        rotation = b'' if self.rotation is None else self.rotation.tobytes()
        return self.position.tobytes() + rotation

    def evaluate(self, position, rotation):
        """
        Return the cost J, whether the tolerances are met, p - p_d and log(R R_d^T) (or None).

        ``position`` and ``rotation`` are the tip's (views are fine: nothing keeps them).
        """
        position_error = position - self.position
        squared = position_error.dot(position_error)
        cost = 0.5 * squared
        if self.rotation is None:
            return cost, squared <= self._position_tolerance, position_error, None
        rotation_error = pin.log3(rotation.dot(self._rotation_t))
        rotation_squared = rotation_error.dot(rotation_error)
        cost += self._half_weight * rotation_squared
        reached = (squared <= self._position_tolerance
                   and rotation_squared <= self._orientation_tolerance)
        return cost, reached, position_error, rotation_error


class _StepBounds:
    """
    The bounds lo <= d <= hi on the step d of every iteration of one loop; both contain 0.

    Joint limits: lower - q <= d <= upper - q (+-inf without ``enforce_limits``), so every
    trial q + d stays inside [lower, upper]. A ``reach`` r (``max_step``, or a control period's
    velocity budget) adds -r <= d <= r for each iteration or, with ``start``, for the total
    motion of the loop: -r <= q + d - start <= r. With ``reach=None`` only the joint limits
    bound the step.
    """

    def __init__(self, lower, upper, reach=None, start=None):
        """Bound the trials to [lower, upper] and the motion by ``reach`` (n,) or None."""
        self.lower, self.upper = lower, upper
        self.reach, self._start = reach, start
        self._box = (lower, upper) if reach is None else None if start is None else (
            np.maximum(lower, start - reach), np.minimum(upper, start + reach))

    def box(self, q):
        """Return (lower, upper) on the trial q + d: the same bounds, on configurations."""
        if self._box is not None:          # the same for every iteration of the loop
            return self._box
        return np.maximum(self.lower, q - self.reach), np.minimum(self.upper, q + self.reach)

    def position(self, q):
        """Return the joint-limit bounds on d at q, which must be inside the limits."""
        # Every iterate is inside (the seed and every trial are clamped), and a rounded
        # difference keeps the sign of the exact one, so lower - q <= 0 <= upper - q exactly.
        return self.lower - q, self.upper - q

    def velocity(self, q):
        """Return the reach bounds on d at q (what is left of a shared budget)."""
        if self.reach is None:
            return -np.inf, np.inf
        if self._start is None:
            return -self.reach, self.reach
        moved = q - self._start
        return np.minimum(-self.reach - moved, 0.0), np.maximum(self.reach - moved, 0.0)

    def step(self, q):
        """Return (lo, hi): both bounds of every joint as one interval."""
        position = self.position(q)
        if self.reach is None:
            return position
        velocity = self.velocity(q)
        return np.maximum(position[0], velocity[0]), np.minimum(position[1], velocity[1])

    def clamp(self, trial):
        """Return ``trial`` clamped to the joint limits (a step to a bound may round past it)."""
        return clip(trial, self.lower, self.upper)


class ActiveSetIK:
    """
    Inverse kinematics by the paper's per-joint active-set method.

    ``model`` and ``settings`` may be reassigned between calls; they take effect at the next.
    """

    def __init__(self, model: ArmModel, settings: SolverSettings | None = None):
        self.model = model
        self.settings = settings or SolverSettings()
        self._period_held = None    # step_period's warm start: the last period's held bounds

    def solve(self, target_position, seed, target_orientation=None,
              time_budget=None) -> IKResult:
        """One IK query from ``seed``: iterate until converged, stalled or out of budget."""
        settings, model = self.settings, self.model
        target, seed = _request(settings, target_position, target_orientation, 'seed', seed,
                                model.n)
        budget = time_budget if time_budget is not None else settings.time_budget
        deadline = None if budget is None else time.perf_counter() + budget
        q = clip(seed, model.lower, model.upper) if settings.enforce_limits else seed
        # Clamping changes a bit of the seed only if it changes a joint (or a -0.0).
        seed_clamped = q.tobytes() != seed.tobytes() and bool((q != seed).any())
        bounds = self._bounds(None if settings.max_step is None
                              else np.full(model.n, settings.max_step))
        if settings.method == 'coupled':
            run, restarts = self._restarted(q, target, bounds, deadline, seed)
        else:
            run, restarts = self._iterate(q, target, bounds, deadline,
                                          settings.max_iterations), 0
        return IKResult(run.q, run.status == 'converged', run.position_error,
                        run.orientation_error, run.iterations, run.status, run.backtracks,
                        seed_clamped, run.cases, restarts)

    def step_period(self, q, target_position, dt, target_orientation=None,
                    compute_budget=None) -> PeriodResult:
        """
        One control period of the paper's outer loop, warm-started from ``q``.

        Inner iterations share the velocity budget velocity_limits * dt of the period. With
        ``method='coupled'`` the first step's exact solve also starts from the bounds held at
        the last step of the previous call (a joint at its velocity budget tends to stay
        there): this saves working-set passes, never changes the step, which is the unique
        minimiser of a strictly convex problem.
        """
        start_time = time.perf_counter()
        settings = self.settings
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f'dt must be a positive number of seconds, got {dt}')
        target, q = _request(settings, target_position, target_orientation, 'q', q,
                             self.model.n)
        if settings.enforce_limits:
            q = clip(q, self.model.lower, self.model.upper)
            bounds = self._bounds(self.model.velocity_limits * dt, start=q)
        else:
            bounds = self._bounds()
        deadline = None if compute_budget is None else start_time + compute_budget
        held = self._period_held
        if held is not None and (held.shape != q.shape or bounds.reach is None):
            held = None
        run = self._iterate(q, target, bounds, deadline, settings.max_iterations, held,
                            period=settings.enforce_limits)
        if run.iterations:
            self._period_held = run.held
        return PeriodResult(run.q, (run.q - q) / dt, run.position_error, run.orientation_error,
                            run.status == 'converged', run.iterations, run.cases,
                            run.backtracks > 0, time.perf_counter() - start_time, run.status)

    def track(self, positions, dt, q0, orientations=None) -> TrackResult:
        """Follow one target per control period ``dt`` (the paper's "for t = 1 to t_final")."""
        positions = np.asarray(positions, dtype=float)
        if positions.ndim != 2 or positions.shape[1] != 3 or len(positions) == 0:
            raise ValueError(f'positions must have shape (T, 3), got {positions.shape}')
        if orientations is not None and np.shape(orientations) != (len(positions), 3, 3):
            raise ValueError(f'orientations must have shape ({len(positions)}, 3, 3), '
                             f'got {np.shape(orientations)}')
        q = q0
        periods = []
        for t, position in enumerate(positions):
            rotation = None if orientations is None else orientations[t]
            period = self.step_period(q, position, dt, rotation)
            periods.append(period)
            q = period.q
        return TrackResult(*(np.array([getattr(p, name) for p in periods]) for name in (
            'q', 'velocity', 'position_error', 'orientation_error', 'converged',
            'iterations', 'cases', 'backtracked', 'compute_time')))

    def _bounds(self, reach=None, start=None) -> _StepBounds:
        """Return the step bounds of one loop: the joint limits if enforced, and ``reach``."""
        if self.settings.enforce_limits:
            return _StepBounds(self.model.lower, self.model.upper, reach, start)
        return _StepBounds(-np.inf, np.inf, reach, start)

    def _restarted(self, q, target, bounds, deadline, seed):
        """
        Coupled iterations from ``q``, restarted from random seeds while progress stalls.

        An attempt that neither converges nor runs out of time within _ATTEMPT_ITERATIONS is
        followed by one from a configuration drawn uniformly inside the limits, by a generator
        seeded from the request (target and seed), so the same request gives the same answer
        (unless the time budget cuts the sequence short). Returns the converged attempt, else
        the lowest-cost one, with the iterations and backtracks of all, and the restarts.
        """
        remaining = self.settings.max_iterations
        best, restarts, total, backtracks, rng = None, 0, 0, 0, None
        while True:
            run = self._iterate(q, target, bounds, deadline, min(remaining, _ATTEMPT_ITERATIONS))
            total += run.iterations
            backtracks += run.backtracks
            remaining -= run.iterations
            if run.status == 'converged':
                best = run
                break
            if best is None or _cost(run, target.weight) < _cost(best, target.weight):
                best = run
            if run.status == 'time_budget' or remaining <= 0:
                best.status = 'time_budget' if run.status == 'time_budget' else 'max_iterations'
                break
            if rng is None:
                rng = np.random.default_rng(np.frombuffer(target.key() + seed.tobytes(),
                                                          dtype=np.uint32))
            q = rng.uniform(self.model.lower, self.model.upper)
            restarts += 1
        best.iterations, best.backtracks = total, backtracks
        return best, restarts

    def _iterate(self, q, target, bounds, deadline, limit, held=None, period=False) -> _Run:
        """
        Up to ``limit`` iterations of the settings' step rule from ``q`` within ``bounds``.

        A trial is accepted only if its cost is no higher than the current one; otherwise the
        rule retries with a safer step. The loop ends when the target's tolerances are met
        ('converged'), at the deadline, at a stationary point or when no retry lowers the cost
        ('stalled'), or after ``limit`` iterations. ``held`` warm-starts the coupled rule.
        ``period``: the bounds hold a control period's velocity budget; a coupled loop then also
        stops by _PERIOD_PROGRESS, and a stop at a velocity bound is 'velocity_limited'.
        """
        n = len(q)
        progress_stop = period and self.settings.method == 'coupled'
        rule = (CoupledRule(target.weight, n, bounds, held) if self.settings.method == 'coupled'
                else _PaperRule(self.settings, target.weight, n, bounds))
        tip_state, evaluate, clock = self.model.tip_state, target.evaluate, time.perf_counter
        jacobian, position, rotation = tip_state(q)
        cost, reached, position_error, rotation_error = evaluate(position, rotation)
        status, iterations, backtracks, proposed_at = 'max_iterations', 0, 0, None
        while True:
            if reached:                  # checked first: the last allowed step may reach it
                status = 'converged'
                break
            if iterations >= limit:
                break
            if deadline is not None and clock() >= deadline:
                status = 'time_budget'
                break
            trial = rule.propose(q, jacobian, cost, position_error, rotation_error)
            iterations += 1
            proposed_at = q
            while trial is not None:
                trial_jacobian, position, rotation = tip_state(trial)
                trial_cost, trial_reached, trial_position_error, trial_rotation_error = (
                    evaluate(position, rotation))
                if trial_cost <= cost:
                    break
                backtracks += 1
                trial = rule.retry()
            if trial is None:        # a (constrained) stationary point, or no descent left
                status = 'stalled'
                break
            rule.accepted()
            small = progress_stop and cost - trial_cost < _PERIOD_PROGRESS * cost
            q, jacobian, cost, reached = trial, trial_jacobian, trial_cost, trial_reached
            position_error, rotation_error = trial_position_error, trial_rotation_error
            if small and not reached:
                cases = rule.cases(proposed_at)
                if _velocity_held(cases):
                    status = 'velocity_limited'  # see _PERIOD_PROGRESS
                    break
        if status != 'velocity_limited':
            cases = np.zeros(n, np.int8) if proposed_at is None else rule.cases(proposed_at)
        if period and status == 'stalled' and _velocity_held(cases):
            status = 'velocity_limited'          # no descent left within this period's budget
        return _Run(q, cases, status, iterations, backtracks,
                    math.sqrt(position_error.dot(position_error)),
                    0.0 if rotation_error is None
                    else math.sqrt(rotation_error.dot(rotation_error)),
                    rule.active)


class _PaperRule:
    """The paper's step: per-joint KKT steps (Eqs. 8-15) along -c, backtracked on eta (Eq. 4)."""

    active = None    # per-joint steps: no working set to carry into the next period

    def __init__(self, settings, weight, n, bounds):
        self.gain = np.asarray(settings.q_gain, dtype=float)
        if self.gain.ndim and self.gain.shape != (n,):
            raise ValueError(f'q_gain must be one value or {n}, got {self.gain.shape[0]}')
        self.learning_rate = settings.learning_rate
        self.weight = weight
        self.bounds = bounds

    def propose(self, q, jacobian, cost, position_error, rotation_error):
        gradient = jacobian[:3].T @ position_error                                 # Eq. (20)
        if rotation_error is not None:
            gradient += self.weight * (jacobian[3:].T @ rotation_error)
        self.gradient = gradient
        self.direction = clipped_step(gradient, self.gain, *self.bounds.step(q))
        if abs(self.direction).max() < _MIN_STEP:
            return None
        self.q, self.eta = q, self.learning_rate
        return self.bounds.clamp(q + self.eta * self.direction)

    def retry(self):
        self.eta *= 0.5
        if self.eta < _MIN_ETA:
            return None
        return self.bounds.clamp(self.q + self.eta * self.direction)

    def accepted(self):
        pass

    def cases(self, q):
        return joint_steps(self.gradient, self.gain, *self.bounds.position(q),
                           *self.bounds.velocity(q)).case


def _velocity_held(cases) -> bool:
    """Return whether some joint's step is held by its velocity bound (``Case`` values)."""
    return any(case in _VELOCITY_CASES for case in cases.tolist())


def _cost(run, weight) -> float:
    """Return twice the cost J at the end of a run."""
    return run.position_error ** 2 + weight * run.orientation_error ** 2


def _request(settings, position, rotation, name, q, n):
    """
    Return the checked target and configuration ``q`` (called ``name``) of one request.

    Raises ValueError for wrong shapes, non-finite numbers or a target orientation (used when
    ``orientation_weight`` > 0) that is not a rotation matrix.
    """
    position = np.asarray(position, dtype=float)
    if position.shape != (3,):
        raise ValueError(f'target position must have 3 values, got shape {position.shape}')
    _require_finite('target position', position)
    if rotation is None or settings.orientation_weight == 0:
        rotation = None
    else:
        rotation = np.asarray(rotation, dtype=float)
        # All 9 entries of R R^T within the tolerance of I; nan or inf fail this test too.
        if rotation.shape != (3, 3) or np.count_nonzero(
                abs(rotation.dot(rotation.T) - _EYE3) <= _ROTATION_TOLERANCE) != 9:
            if rotation.shape != (3, 3) or not np.isfinite(rotation).all():
                raise ValueError(f'target orientation must be a finite 3x3 rotation matrix, '
                                 f'got shape {rotation.shape}')
            raise ValueError('target orientation is not a rotation matrix')
    q = np.asarray(q, dtype=float)
    if q.shape != (n,):
        raise ValueError(f'{name} must have {n} values, got shape {q.shape}')
    _require_finite(name, q)
    return _Target(position, rotation, settings), q


def _require_finite(name, values):
    """Raise ValueError unless every value is finite."""
    # v.v is finite only if every v_i is (0.3 us against 0.9 us for isfinite().all()); it
    # also overflows for entries beyond 1e154, so the exact test decides whenever it is not.
    if not math.isfinite(values.dot(values)) and not np.isfinite(values).all():
        raise ValueError(f'{name} must be finite, got {values.tolist()}')


def _require(condition, message, value):
    if not condition:
        raise ValueError(f'{message}, got {value!r}')


__all__ = ['ActiveSetIK', 'Case', 'IKResult', 'PeriodResult', 'SolverSettings', 'TrackResult']

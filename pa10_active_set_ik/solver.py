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
  so each inner iteration gets the part of the budget that is left.
* Joint 7: with the tip on its axis c_7 = 0 for position-only targets, so it moves only when
  orientation is used.
"""

from dataclasses import dataclass
import time

import numpy as np
import pinocchio as pin

from .active_set import Case, clipped_step, joint_steps
from .coupled import CoupledRule
from .kinematics import ArmModel

METHODS = ('paper', 'coupled')
STATUSES = ('converged', 'max_iterations', 'time_budget', 'stalled')
_MIN_ETA = 1e-10     # backtracking stops here: no descent along this step
_MIN_STEP = 1e-14    # rad; a smaller step means a (constrained) stationary point
# Step rules (_PaperRule, coupled.CoupledRule): propose(jacobian, cost, position error,
# rotation error or None, lower, upper) -> step within the bounds, or None at a stationary
# point; retry() -> a safer step after a cost rise, or None; accepted(); cases(bounds).
_ATTEMPT_ITERATIONS = 30  # 'coupled' solve(): restart from a new seed after this many
_EYE3 = np.eye(3)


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
    """Outcome of one control period, :meth:`ActiveSetIK.step_period`."""

    q: np.ndarray
    velocity: np.ndarray
    position_error: float
    orientation_error: float
    converged: bool
    iterations: int
    cases: np.ndarray
    backtracked: bool
    compute_time: float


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


@dataclass
class _Run:
    """State of one inner iteration loop (one solve or one control period)."""

    q: np.ndarray
    cases: np.ndarray
    position_error: float = np.inf
    orientation_error: float = 0.0
    iterations: int = 0
    backtracks: int = 0
    status: str = 'max_iterations'

    def finish(self, status, position_error, rotation_error):
        self.status = status
        self.position_error = float(np.sqrt(position_error @ position_error))
        if rotation_error is not None:
            self.orientation_error = float(np.sqrt(rotation_error @ rotation_error))
        return self


class _Target:
    """A target pose and the error and cost it gives at a configuration."""

    def __init__(self, position, rotation, weight):
        self.position = _finite_vector('target position', position, 3)
        self.rotation = None
        if rotation is not None and weight > 0:
            rotation = np.asarray(rotation, dtype=float)
            if rotation.shape != (3, 3) or not np.isfinite(rotation).all():
                raise ValueError(f'target orientation must be a finite 3x3 rotation matrix, '
                                 f'got shape {rotation.shape}')
            # np.allclose(R R^T, I, atol=1e-6) without its overhead (about 15 us).
            if not (abs(rotation @ rotation.T - _EYE3) <= 1e-6 + 1e-5 * _EYE3).all():
                raise ValueError('target orientation is not a rotation matrix')
            self.rotation = rotation
        self.weight = weight

    def key(self) -> bytes:
        """Return the target's bytes (position, and rotation when used), to seed restarts."""
        rotation = b'' if self.rotation is None else self.rotation.tobytes()
        return self.position.tobytes() + rotation

    def evaluate(self, state):
        """Return the cost J, the position error p - p_d and the rotation error (or None)."""
        position_error = state.position - self.position
        cost = 0.5 * (position_error @ position_error)
        if self.rotation is None:
            return cost, position_error, None
        rotation_error = pin.log3(state.rotation @ self.rotation.T)
        cost += 0.5 * self.weight * (rotation_error @ rotation_error)
        return cost, position_error, rotation_error


class ActiveSetIK:
    """
    Inverse kinematics by the paper's per-joint active-set method.

    ``model`` and ``settings`` may be reassigned between calls; they take effect at the next.
    """

    def __init__(self, model: ArmModel, settings: SolverSettings | None = None):
        self.model = model
        self.settings = settings or SolverSettings()

    def solve(self, target_position, seed, target_orientation=None,
              time_budget=None) -> IKResult:
        """One IK query from ``seed``: iterate until converged, stalled or out of budget."""
        settings = self.settings
        target = _Target(target_position, target_orientation, settings.orientation_weight)
        seed = _finite_vector('seed', seed, self.model.n)
        q = (np.minimum(np.maximum(seed, self.model.lower), self.model.upper)
             if settings.enforce_limits else seed)
        budget = time_budget if time_budget is not None else settings.time_budget
        deadline = None if budget is None else time.perf_counter() + budget
        reach = np.full(self.model.n, np.inf if settings.max_step is None else settings.max_step)
        if settings.method == 'coupled':
            run, restarts = self._restarted(q, target, reach, deadline, seed)
        else:
            run, restarts = self._iterate(q, target, reach, False, deadline), 0
        return IKResult(run.q, run.status == 'converged', run.position_error,
                        run.orientation_error, run.iterations, run.status, run.backtracks,
                        bool((q != seed).any()), run.cases, restarts)

    def step_period(self, q, target_position, dt, target_orientation=None,
                    compute_budget=None) -> PeriodResult:
        """
        One control period of the paper's outer loop, warm-started from ``q``.

        Inner iterations share the velocity budget velocity_limits * dt of the period.
        """
        start_time = time.perf_counter()
        settings = self.settings
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f'dt must be a positive number of seconds, got {dt}')
        target = _Target(target_position, target_orientation, settings.orientation_weight)
        q = _finite_vector('q', q, self.model.n)
        if settings.enforce_limits:
            q = np.clip(q, self.model.lower, self.model.upper)
            reach = self.model.velocity_limits * dt
        else:
            reach = np.full(self.model.n, np.inf)
        deadline = None if compute_budget is None else start_time + compute_budget
        run = self._iterate(q, target, reach, True, deadline)
        return PeriodResult(run.q, (run.q - q) / dt, run.position_error, run.orientation_error,
                            run.status == 'converged', run.iterations, run.cases,
                            run.backtracks > 0, time.perf_counter() - start_time)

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
            'iterations', 'cases', 'backtracked')))

    def _restarted(self, q, target, reach, deadline, seed):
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
            run = self._iterate(q, target, reach, False, deadline,
                                min(remaining, _ATTEMPT_ITERATIONS))
            total += run.iterations
            backtracks += run.backtracks
            remaining -= run.iterations
            if best is None or _cost(run, target.weight) < _cost(best, target.weight):
                best = run
            if run.status == 'converged':
                best = run
                break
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

    def _iterate(self, q, target, reach, shared_reach, deadline, max_iterations=None) -> _Run:
        """
        Active-set iterations from ``q`` with each joint's step bounded by ``reach``.

        With ``shared_reach`` the bound holds for the total motion from ``q`` (a control
        period's velocity budget); otherwise for each iteration's step alone. The step rule
        is the settings' method; ``max_iterations`` defaults to the settings'.
        """
        settings, model = self.settings, self.model
        rule = (CoupledRule(target.weight, model.n) if settings.method == 'coupled'
                else _PaperRule(settings, target.weight, model.n))
        lower, upper = (model.lower, model.upper) if settings.enforce_limits else (-np.inf, np.inf)
        run = _Run(q, np.zeros(model.n, dtype=np.int8))
        state = model.frame_state(q, validate=False)
        cost, position_error, rotation_error = target.evaluate(state)
        status = 'max_iterations'
        limit = settings.max_iterations if max_iterations is None else max_iterations
        velocity_bounds = (-reach, reach)       # per iteration; a shared budget shrinks below
        unlimited_reach = not shared_reach and settings.max_step is None   # reach is all inf
        while run.iterations < limit:
            if self._converged(position_error, rotation_error):
                status = 'converged'
                break
            if deadline is not None and time.perf_counter() >= deadline:
                status = 'time_budget'
                break
            # Both bounds of every joint as one interval; min/max with 0 keep zero inside it
            # despite rounding at a bound, so a shortened step stays feasible.
            position_bounds = (np.minimum(lower - run.q, 0.0), np.maximum(upper - run.q, 0.0))
            if shared_reach:
                moved = run.q - q
                velocity_bounds = (np.minimum(-reach - moved, 0.0),
                                   np.maximum(reach - moved, 0.0))
            step_bounds = position_bounds if unlimited_reach else (
                np.maximum(position_bounds[0], velocity_bounds[0]),
                np.minimum(position_bounds[1], velocity_bounds[1]))
            step = rule.propose(state.jacobian, cost, position_error, rotation_error,
                                *step_bounds)
            run.iterations += 1
            if step is None:             # a (constrained) stationary point
                status = 'stalled'
                break
            while step is not None:
                trial = run.q + step
                trial_state = model.frame_state(trial, validate=False)
                trial_cost, trial_position, trial_rotation = target.evaluate(trial_state)
                if trial_cost <= cost:
                    rule.accepted()
                    break
                run.backtracks += 1
                step = rule.retry()
            if trial_cost > cost:
                status = 'stalled'
                break
            if settings.enforce_limits:    # rounding only: the step is inside the bounds
                trial = np.minimum(np.maximum(trial, model.lower), model.upper)
            run.q, state = trial, trial_state
            cost, position_error, rotation_error = trial_cost, trial_position, trial_rotation
        if run.iterations:
            run.cases = rule.cases(position_bounds, velocity_bounds)
        return run.finish(status, position_error, rotation_error)

    def _converged(self, position_error, rotation_error) -> bool:
        settings = self.settings
        if position_error @ position_error > settings.position_tolerance ** 2:
            return False
        return rotation_error is None or (
            rotation_error @ rotation_error <= settings.orientation_tolerance ** 2)


class _PaperRule:
    """The paper's step: per-joint KKT steps (Eqs. 8-15) along -c, backtracked on eta (Eq. 4)."""

    def __init__(self, settings, weight, n):
        self.gain = np.asarray(settings.q_gain, dtype=float)
        if self.gain.ndim and self.gain.shape != (n,):
            raise ValueError(f'q_gain must be one value or {n}, got {self.gain.shape[0]}')
        self.learning_rate = settings.learning_rate
        self.weight = weight

    def propose(self, jacobian, cost, position_error, rotation_error, lower, upper):
        gradient = jacobian[:3].T @ position_error                                 # Eq. (20)
        if rotation_error is not None:
            gradient += self.weight * (jacobian[3:].T @ rotation_error)
        self.gradient = gradient
        self.direction = clipped_step(gradient, self.gain, lower, upper)
        if abs(self.direction).max() < _MIN_STEP:
            return None
        self.eta = self.learning_rate
        return self.eta * self.direction

    def retry(self):
        self.eta *= 0.5
        return None if self.eta < _MIN_ETA else self.eta * self.direction

    def accepted(self):
        pass

    def cases(self, position_bounds, velocity_bounds):
        return joint_steps(self.gradient, self.gain, *position_bounds, *velocity_bounds).case


def _cost(run, weight) -> float:
    """Return twice the cost J at the end of a run."""
    return run.position_error ** 2 + weight * run.orientation_error ** 2


def _finite_vector(name, values, size) -> np.ndarray:
    array = np.asarray(values, dtype=float)
    if array.shape != (size,):
        raise ValueError(f'{name} must have {size} values, got shape {array.shape}')
    if not np.isfinite(array).all():
        raise ValueError(f'{name} must be finite, got {array.tolist()}')
    return array


def _require(condition, message, value):
    if not condition:
        raise ValueError(f'{message}, got {value!r}')


__all__ = ['ActiveSetIK', 'Case', 'IKResult', 'PeriodResult', 'SolverSettings', 'TrackResult']

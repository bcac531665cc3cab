# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
What ik_node follows and where the arm is, without ROS: the goal tracker.

The node's callbacks (targets, paths, parameters, solve_ik) and its control loop run in
different threads; they share this object, which keeps the joint state, the current goal and
the configuration consistent under one lock that is never held while solving. The rules:

* Only the control loop (:meth:`GoalTracker.cycle`) moves the joint state.
* A newer goal of any kind replaces the current one at once; a path being solved stops.
* A period whose result would follow a path or a configuration that arrived while it was
  being computed is dropped (the arm brakes for that period): those were checked against, or
  solved from, the state as it was when they arrived.
* The joint velocity carries across periods and goals: a newer goal starts from the arm's
  motion, and with no goal (idle, or while a path is solved) the arm brakes to rest as hard
  as the deceleration limits allow (at once without them). A path is solved from the state
  it starts from: one that moved while the path was solved (braking) solves it again.
* A configuration whose limits exclude the current state is refused (the arm would jump), and
  so is one under which the moving arm could not brake within its limits, or moves faster
  than they allow; one that arrives while a solved path plays stops the path, which was
  solved with the old.
* Once closed (the node is stopping), it follows no goal any more.
"""

from dataclasses import dataclass, fields, replace
from enum import IntEnum
import threading

import numpy as np
from numpy.typing import NDArray

from .config import NodeConfig, outside_limits
from ..exceptions import ConfigError
from ..ik.bounds import Case
from ..ik.loop import ShouldStop
from ..ik.model import pose_errors
from ..ik.motion_limits import braking_step, unbrakeable
from ..ik.numerics import clip
from ..ik.results import TrackResult

Array = NDArray[np.float64]
SERVICE_ORIENTATION_WEIGHT = 1.0   # m^2/rad^2 for use_orientation while orientation_weight = 0
STALLED_STEP = 1e-9         # rad; a period moving less than this has stopped
PATH_CHUNK = 10             # path samples solved between two checks for a newer goal


class Mode(IntEnum):
    """What the arm follows (values match IKStatus.MODE_*)."""

    IDLE = 0
    POINT = 1
    POSE = 2
    PATH = 3


@dataclass(frozen=True)
class Goal:
    """What the control loop follows; replaced whole, never mutated."""

    mode: Mode
    position: Array | None = None
    rotation: Array | None = None
    plan: TrackResult | None = None    # Mode.PATH; None while the path is being solved
    path_length: int = 0


IDLE = Goal(Mode.IDLE)


@dataclass(frozen=True)
class CycleReport:
    """One control period, as joint_states and ik_status publish it."""

    q: Array
    velocity: Array
    position_error: float
    orientation_error: float
    converged: bool
    mode: Mode
    path_index: int = 0
    path_length: int = 0
    iterations: int = 0
    backtracked: bool = False
    compute_time: float = 0.0           # s; for a path, when the sample was solved
    cases: tuple[int, ...] = ()
    message: str = ''


@dataclass(frozen=True)
class SolveOutcome:
    """The answer to one solve_ik request, checked by forward kinematics and the limits."""

    success: bool
    message: str
    q: Array
    position_error: float
    orientation_error: float
    iterations: int


def check_state(config: NodeConfig, q: Array, what: str) -> None:
    """Refuse limits that exclude the state the arm is in: it would have to jump."""
    outside = config.settings.enforce_limits and config.outside_limits(q)
    if outside:
        raise ConfigError(f'{what}: {outside}')


def check_motion(config: NodeConfig, q: Array, velocity: Array) -> None:
    """Refuse limits under which the moving arm is too fast or cannot brake before a limit."""
    model = config.model
    if not config.settings.enforce_limits:
        return
    joints = np.flatnonzero(unbrakeable(q, velocity, config.period, model.lower, model.upper,
                                        model.velocity_limits, model.deceleration_limits))
    if len(joints):
        i = joints[0]
        raise ConfigError(f'{model.joint_names[i]} moves at {velocity[i]:.6g} rad/s: beyond '
                          'the new max_velocity, or unable to stop before its position limit '
                          'with the new max_deceleration; change them when it is slower')


def braked(config: NodeConfig, q: Array, velocity: Array) -> tuple[Array, Array]:
    """Return the state after one period braking as hard as allowed (q itself at rest)."""
    if not np.any(velocity):
        return q, velocity
    if not config.settings.enforce_limits:
        return q, np.zeros_like(velocity)
    model = config.model
    moved = clip(q + braking_step(velocity, model.deceleration_limits, config.period)
                 * config.period, model.lower, model.upper)
    return moved, (moved - q) / config.period


def path_end_message(plan: TrackResult, names) -> str:
    """Say why a path ended off its last pose, from its last sample; '' if it ended on it."""
    if plan.converged[-1]:
        return ''
    cases = plan.cases[-1].tolist()
    held = [name for name, case in zip(names, cases) if case in (Case.VELOCITY, Case.BOTH)]
    stopped = [name for name, case in zip(names, cases) if case in (Case.POSITION, Case.BOTH)]
    if held:
        reason = f'the velocity limits of {", ".join(held)} held the arm back'
    elif stopped:
        reason = f'the position limits of {", ".join(stopped)} keep the arm from it'
    else:
        reason = 'it is out of reach; the arm is at the closest point found'
    return (f'path ended {plan.position_error[-1]:.4g} m, {plan.orientation_error[-1]:.4g} rad '
            f'from its last pose: {reason}')


class GoalTracker:
    """The state ik_node runs on, shared by its threads (see the module docstring)."""

    def __init__(self, config: NodeConfig):
        check_state(config, config.initial_positions, 'initial_positions')
        self._lock = threading.Lock()
        self._config = config
        self._q = config.initial_positions.copy()
        self._velocity = np.zeros_like(self._q)     # rad/s of the last period
        self._goal = IDLE
        self._path_index = 0
        self._errors = (0.0, 0.0, False)     # position, orientation error, converged
        self._message = ''
        self._closed = False
        self._ik, self._ik_config = config.make_solver(), config
        self._service_ik, self._service_config = config.make_solver(), config

    @property
    def config(self) -> NodeConfig:
        """Return the configuration in force."""
        return self._config

    @property
    def goal(self) -> Goal:
        """Return the goal being followed."""
        return self._goal

    @property
    def q(self) -> Array:
        """Return the joint state (not to be modified)."""
        return self._q

    @property
    def velocity(self) -> Array:
        """Return the joint velocity of the last period (not to be modified)."""
        return self._velocity

    @property
    def message(self) -> str:
        """Return why the last target was rejected or not reached, if it was."""
        return self._message

    def reconfigure(self, config: NodeConfig) -> None:
        """Run with ``config`` from the next cycle on; ConfigError if it excludes the state."""
        with self._lock:
            check_state(config, self._q, 'the current joint state (move it first)')
            check_motion(config, self._q, self._velocity)
            self._config = config
            if self._goal.mode == Mode.PATH and self._goal.plan is not None:
                self._goal = IDLE
                self._message = ('path stopped: it was solved with the previous parameters; '
                                 'send it again')

    def follow(self, goal: Goal) -> None:
        """Follow ``goal`` (a point, a pose, a path to be solved, or IDLE) from now on."""
        with self._lock:
            if not self._closed:
                self._goal, self._path_index, self._message = goal, 0, ''

    def close(self) -> None:
        """Hold from now on: a path being solved stops, newer goals are ignored."""
        with self._lock:
            self._goal, self._closed = IDLE, True

    def reject(self, message: str) -> None:
        """Record why an input was refused, for ik_status.message."""
        with self._lock:
            self._message = message

    def plan_path(self, goal: Goal, targets: Array, rotations: Array | None) -> TrackResult | None:
        """
        Solve the path of ``goal`` (followed with :meth:`follow`) and play it from the next cycle.

        Returns the plan, or None as soon as a newer goal replaces ``goal``. A configuration
        that changes while the path is solved restarts the solve with it.
        """
        while True:
            with self._lock:
                config, q0, v0 = self._config, self._q, self._velocity
            plan = self._solve_path(goal, config, q0, v0, targets, rotations)
            with self._lock:
                if self._goal is not goal:
                    return None
                if plan is None or self._config is not config or self._q is not q0:
                    continue
                self._goal = Goal(Mode.PATH, plan=plan, path_length=len(plan.q))
                self._path_index = 0
                return plan

    def cycle(self) -> CycleReport:
        """Run one control period: step towards the goal, or play the path's next sample."""
        with self._lock:
            config, goal, q, index = self._config, self._goal, self._q, self._path_index
            previous = self._velocity
        if self._ik_config is not config:
            self._ik, self._ik_config = config.make_solver(), config
        report = {}
        stalled = False
        if goal.mode in (Mode.POINT, Mode.POSE):
            assert goal.position is not None
            result = self._ik.step_period(q, goal.position, config.period, goal.rotation,
                                          compute_budget=config.cycle_budget,
                                          velocity=previous)
            moved, velocity = result.q, result.velocity
            errors = (result.position_error, result.orientation_error, result.converged)
            report = {'iterations': int(result.iterations),
                      'backtracked': bool(result.backtracked),
                      'compute_time': float(result.compute_time),
                      'cases': tuple(result.cases.tolist())}
            stalled = (not result.converged
                       and np.max(np.abs(result.q - q), initial=0.0) < STALLED_STEP)
        elif goal.plan is not None:
            plan = goal.plan
            moved, velocity = plan.q[index], plan.velocity[index]
            errors = (float(plan.position_error[index]), float(plan.orientation_error[index]),
                      bool(plan.converged[index]))
            report = {'iterations': int(plan.iterations[index]),
                      'backtracked': bool(plan.backtracked[index]),
                      'compute_time': float(plan.compute_time[index]),
                      'cases': tuple(plan.cases[index].tolist()), 'path_index': index}
        else:     # idle, or a path being solved: brake to rest
            (moved, velocity), errors = braked(config, q, previous), self._errors
        with self._lock:
            current = self._goal
            if self._config is not config or (current is not goal and current.mode == Mode.PATH):
                (moved, velocity), errors = braked(self._config, q, previous), self._errors
                self._q, self._velocity = moved, velocity
            else:
                self._q, self._velocity, self._errors = moved, velocity, errors
                if current is goal and goal.plan is not None:
                    self._path_index = index + 1
                    if self._path_index == len(goal.plan.q):
                        self._goal = IDLE
                        self._message = path_end_message(goal.plan, config.model.joint_names)
                if current is goal and stalled:
                    self._message = (f'target not reached: {errors[0]:.4g} m away at the closest '
                                     'point found')
            message = self._message
        return CycleReport(moved, velocity, float(errors[0]), float(errors[1]), bool(errors[2]),
                           goal.mode, path_length=goal.path_length, message=message, **report)

    def solve_ik(self, position: Array, rotation: Array | None, seed: Array | None,
                 time_budget: float | None, use_orientation: bool,
                 should_stop: ShouldStop | None = None) -> SolveOutcome:
        """
        Answer one solve_ik request, from ``seed`` (None: the joint state); never moves the arm.

        ``should_stop()`` true ends the search early (the node is stopping).

        ``time_budget`` None: the configured service_time_budget. Trusts nothing: the answer
        is checked by forward kinematics and against the limits before it is a success.
        """
        with self._lock:
            config, current = self._config, self._q
        if self._service_config is not config:
            self._service_ik, self._service_config = config.make_solver(), config
        ik = self._service_ik
        settings = config.settings
        if not use_orientation:
            rotation = None
        elif settings.orientation_weight == 0:
            settings = replace(settings, orientation_weight=SERVICE_ORIENTATION_WEIGHT)
        ik.settings = settings
        result = ik.solve(position, current if seed is None else seed, rotation,
                          time_budget=config.service_time_budget if time_budget is None
                          else time_budget, should_stop=should_stop)
        position_error, orientation_error = pose_errors(ik.model, result.q, position, rotation)
        reached = position_error <= settings.position_tolerance and (
            rotation is None or orientation_error <= settings.orientation_tolerance)
        outside = outside_limits(config.model, result.q)
        success = bool(reached and not outside)
        if success:
            message = f'reached in {result.iterations} iterations'
        elif outside:
            message = f'solution outside the limits: {outside}'
        else:
            message = (f'not reached ({result.status} after {result.iterations} iterations): '
                       f'closest point found is {position_error:.4g} m'
                       + (f', {orientation_error:.4g} rad' if rotation is not None else '')
                       + ' away')
        if result.seed_clamped:
            message += '; the seed was outside the limits and was clamped'
        return SolveOutcome(success, message, result.q, position_error, orientation_error,
                            int(result.iterations))

    def _solve_path(self, goal: Goal, config: NodeConfig, q0: Array, v0: Array, targets: Array,
                    rotations: Array | None) -> TrackResult | None:
        """
        Run the solver's track() from (q0, v0) in chunks, ending at rest.

        None as soon as ``goal`` is superseded or the arm has moved from q0.
        """
        ik, chunks = config.make_solver(), []

        def superseded() -> bool:
            return self._goal is not goal

        for start in range(0, len(targets), PATH_CHUNK):
            if superseded() or self._q is not q0:
                return None
            part = slice(start, start + PATH_CHUNK)
            chunks.append(ik.track(targets[part], config.period,
                                   chunks[-1].q[-1] if chunks else q0,
                                   None if rotations is None else rotations[part],
                                   velocity0=chunks[-1].velocity[-1] if chunks else v0,
                                   come_to_rest=start + PATH_CHUNK >= len(targets),
                                   should_stop=superseded))
        if superseded():
            return None
        return TrackResult(*(np.concatenate([getattr(chunk, field.name) for chunk in chunks])
                             for field in fields(TrackResult)))

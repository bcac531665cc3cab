# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
What ik_node follows and where the arm is, without ROS: the goal tracker.

The node's threads share it; its rules are doc/design.md, "The goal tracker: one state under
one lock".
"""

from dataclasses import dataclass
from enum import IntEnum
import math
import threading
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from .answers import answer, SolveOutcome, SolveRequest, STOPPING
from .config import NodeConfig
from .feedback import ArmFeedback, beyond_limits, CommandInterface, Feedback, FeedbackStep
from .path_plan import PathJob, PathOutcome, PathPlan, PathSolver
from .velocity_commands import VelocityCommands
from ..exceptions import ConfigError, RequestError
from ..ik.bounds import containing
from ..ik.loop import PeriodBudget, ShouldStop
from ..ik.motion_limits import braking_step, JointLimits, Leash, unbrakeable
from ..ik.numerics import clip
from ..ik.results import Period
from ..ik.solver import ActiveSetIK

Array = NDArray[np.float64]
STALLED_STEP = 1e-9         # rad; a period moving less than this has stopped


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
    plan: PathPlan | None = None       # Mode.PATH
    path_length: int = 0


IDLE = Goal(Mode.IDLE)


class _Step(NamedTuple):
    """A control period computed and not yet written: the state, errors and report fields."""

    q: Array
    velocity: Array
    errors: tuple[float, float, bool]   # position, orientation error, converged
    report: dict                        # the solver's fields of the period's CycleReport
    stalled: bool = False               # a point not reached that no longer moves
    path_index: int = 0                 # the path sample the next period plays


@dataclass(frozen=True, kw_only=True)
class CycleReport(Period):
    """One control period as joint_states and ik_status publish it: the period and the node's."""

    mode: Mode
    path_index: int = 0
    path_length: int = 0
    message: str = ''
    command: bool = True          # false: nothing to command (waiting for a measured state)
    command_velocity: Array | None = None     # a velocity command (None: ``velocity``)
    feedback: Feedback = Feedback.OFF
    measured_age: float = math.nan      # s since the newest measured state arrived
    measured_stamp: float = math.nan    # s: that state's header stamp
    measured_gap: float = math.nan      # rad: largest |command - measured| before the period
    resyncs: int = 0
    resync_joints: tuple[str, ...] = ()
    measured_rejected: int = 0


# The solver's fields of a period without a solve (braking, holding, waiting).
NOT_SOLVED = {'iterations': 0, 'backtracked': False, 'compute_time': 0.0,
              'cases': np.zeros(0, np.int8)}


def check_state(config: NodeConfig, q: Array, what: str,
                current: NodeConfig | None = None) -> None:
    """
    Refuse limits that exclude the state the arm is in: it would have to jump.

    A change at run time (``current``, the configuration in force) is refused only where it
    excludes the state farther than ``current`` does: an arm measured beyond a limit blocks
    no other change.
    """
    outside = config.settings.enforce_limits and config.outside_limits(q)
    if outside and current is not None and current.settings.enforce_limits and not np.any(
            beyond_limits(q, config.model) > beyond_limits(q, current.model)):
        return
    if outside:
        raise ConfigError(f'{what}: {outside}')


def check_motion(config: NodeConfig, q: Array, velocity: Array,
                 current: NodeConfig | None = None) -> None:
    """
    Refuse limits under which the moving arm is too fast or cannot brake before a limit.

    With ``current``, only for joints that can under the configuration in force (as
    :func:`check_state`).
    """
    model = config.model
    if not config.settings.enforce_limits:
        return
    refused = unbrakeable(q, velocity, config.period, model.limits)
    if current is not None and current.settings.enforce_limits:
        refused &= ~unbrakeable(q, velocity, current.period, current.model.limits)
    joints = np.flatnonzero(refused)
    if len(joints):
        i = joints[0]
        raise ConfigError(f'{model.joint_names[i]} moves at {velocity[i]:.6g} rad/s: beyond '
                          'the new max_velocity, or unable to stop before its position limit '
                          'with the new max_deceleration; change them when it is slower')


def _errors(result) -> tuple[float, float, bool]:
    """Return (position error, orientation error, converged) of a period or a sample."""
    return result.position_error, result.orientation_error, result.converged


def _solved(result) -> dict:
    """Return the solver's fields of a period's report, from a period or a sample."""
    return {'iterations': int(result.iterations), 'backtracked': bool(result.backtracked),
            'compute_time': float(result.compute_time), 'cases': result.cases.copy()}


def _reported(errors: tuple[float, float, bool]) -> dict:
    """Return the error fields of a period's report from (position, orientation, converged)."""
    return {'position_error': float(errors[0]), 'orientation_error': float(errors[1]),
            'converged': bool(errors[2])}


def followed_rotation(config: NodeConfig, rotation: Array | None,
                      use_orientation: bool | None = None) -> Array | None:
    """
    Return the target orientation(s) the solver is given: ``rotation``, or None to ignore it.

    ``use_orientation`` None (target_pose, target_path): it counts while orientation_weight
    is > 0; True: it counts, weighted by the core's DEFAULT_ORIENTATION_WEIGHT while
    orientation_weight is 0 (solve_ik, follow_path); False: it is ignored.
    """
    if use_orientation or (use_orientation is None and config.settings.orientation_weight):
        return rotation
    return None


def command_limits(config: NodeConfig) -> JointLimits:
    """Return the limits velocity commands keep: none where ``config`` enforces none."""
    if config.settings.enforce_limits:
        return config.model.limits
    none = np.full(config.model.n, math.inf)
    return JointLimits(-none, none, none, none, none)


def braked(config: NodeConfig, q: Array, velocity: Array) -> tuple[Array, Array]:
    """Return the state after one period braking as hard as allowed (q itself at rest)."""
    if not np.any(velocity):
        return q, velocity
    if not config.settings.enforce_limits:
        return q, np.zeros_like(velocity)
    model = config.model
    moved = clip(q + braking_step(velocity, model.deceleration_limits, config.period)
                 * config.period, *containing(model.lower, model.upper, q))
    return moved, (moved - q) / config.period


class GoalTracker:
    """
    The state ik_node runs on, shared by its threads.

    doc/design.md, "The goal tracker: one state under one lock".
    """

    def __init__(self, config: NodeConfig):
        check_state(config, config.initial_positions, 'initial_positions')
        self.paths: PathSolver | None = None     # solves paths (None: each plan's own thread)
        self._lock = threading.Lock()
        # Notified when a cycle has written the state it computed (``_computing`` false).
        self._written = threading.Condition(self._lock)
        self._computing = False
        self._cycled = IDLE         # the goal of the cycle computed last
        self._config = config
        self._q = config.initial_positions.copy()
        self._velocity = np.zeros_like(self._q)     # rad/s of the last period
        self._goal = IDLE
        self._path_index = 0
        self._errors = (0.0, 0.0, False)     # position, orientation error, converged
        self._message = ''
        self._closed = False
        self._feedback = (None if config.feedback is None
                          else ArmFeedback(config.feedback, config.model.joint_names))
        self._limit_feedback(config)
        # Velocity commands correct the drift of the arm that integrates them.
        self._velocity_commands = (VelocityCommands(self._q, config.period)
                                   if config.feedback is not None
                                   and config.feedback.command_interface
                                   is CommandInterface.VELOCITY else None)
        self._ik: ActiveSetIK = config.make_solver()
        self._ik_config: NodeConfig | None = config     # None: make the solver anew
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
    def at_rest(self) -> bool:
        """
        Return whether the arm is at rest: so is the state, and a velocity command sent.

        A velocity command counts as at rest within one period's deceleration of zero: a zero
        after it keeps the acceleration window.
        """
        if self._velocity.any():
            return False
        commands, config = self._velocity_commands, self._config
        return commands is None or bool(np.all(
            np.abs(commands.sent) <= config.model.deceleration_limits * config.period))

    @property
    def measured(self):
        """Return the newest measured state (:class:`.feedback.Measured`), None if none."""
        return None if self._feedback is None else self._feedback.newest

    @property
    def message(self) -> str:
        """Return why the last target was rejected or not reached, if it was."""
        return self._message

    def reconfigure(self, config: NodeConfig) -> None:
        """Run with ``config`` from the next cycle on; ConfigError if it excludes the state."""
        with self._lock:
            check_state(config, self._q, 'the current joint state (move it first)',
                        self._config)
            check_motion(config, self._q, self._velocity, self._config)
            if self._velocity_commands is not None:     # the arm those commands have moved
                for reach in self._velocity_commands.extent:
                    check_motion(config, reach, self._velocity_commands.sent, self._config)
            self._config = config
            if self._feedback is not None and config.feedback is not None:
                self._feedback.config = config.feedback
            self._limit_feedback(config)
            if self._goal.plan is not None:
                self._end_path(self._goal.plan, 'path stopped: it was solved with the previous '
                               'parameters; send it again')

    def _limit_feedback(self, config: NodeConfig) -> None:
        """Check measured states against the position limits ``config`` enforces."""
        if self._feedback is not None:
            self._feedback.set_limits((config.model.lower, config.model.upper)
                                      if config.settings.enforce_limits else None)

    def follow(self, goal: Goal) -> None:
        """Follow ``goal`` (a point, a pose, or IDLE) from now on."""
        with self._lock:
            if not self._closed:
                self._replace(goal)

    def close(self) -> None:
        """Hold from now on: a path being solved stops, newer goals are ignored."""
        with self._lock:
            if self._goal.plan is not None:
                self._goal.plan.end(PathOutcome.ABORTED, STOPPING)
            self._goal, self._closed = IDLE, True

    def follow_path(self, targets: Array, rotations: Array | None,
                    use_orientation: bool | None = None) -> Goal:
        """
        Follow a path of one target per control period, solved from the state it starts in.

        ``use_orientation`` None: the orientation counts as ``orientation_weight`` says; True
        with a zero weight weighs it as solve_ik does; False ignores ``rotations``.
        """
        if self._feedback is not None and not self._feedback.started:
            raise RequestError('no period has started from a measured joint state yet: a path '
                               'starts from one')
        if self._feedback is not None and self._feedback.hold_reason:
            raise RequestError(f'the arm is held: {self._feedback.hold_reason}')
        if self._closed:
            raise RequestError(STOPPING)

        def plan_from(ik: ActiveSetIK, config: NodeConfig, q: Array, velocity: Array):
            job = PathJob(targets, followed_rotation(config, rotations, use_orientation),
                          config.period, q, velocity)
            return PathPlan(ik, job, self.paths)

        with self._lock:
            config, q0, v0 = self._config, self._q, self._velocity
        ik = config.make_solver()       # outside the lock: copies the model
        plan = plan_from(ik, config, q0, v0)
        plan.solve_first()         # ready for the first period after acceptance
        with self._lock:
            # A cycle being computed would move the arm from the state the plan starts from.
            self._written.wait_for(lambda: not self._computing)
            if self._config is not config:
                ik = self._config.make_solver()
            # Sample 0 holds if the arm is where it was (typically at rest on its last goal);
            # otherwise the plan's thread solves it from the state the path starts from.
            moved = not (np.array_equal(self._q, q0) and np.array_equal(self._velocity, v0))
            if self._config is not config or moved:
                plan = plan_from(ik, self._config, self._q, self._velocity)
            if self._closed:        # since the path was checked: nothing would end it
                raise RequestError(STOPPING)
            goal = Goal(Mode.PATH, plan=plan, path_length=len(targets))
            self._replace(goal)
        plan.start()
        return goal

    def cancel(self, goal: Goal) -> bool:
        """Stop the path of ``goal`` if it is still followed; the arm comes to rest."""
        with self._lock:
            if self._goal is not goal or goal.plan is None:
                return False
            goal.plan.end(PathOutcome.CANCELED, 'canceled')
            self._goal, self._path_index = IDLE, 0
            return True

    def fault(self, error: Exception) -> CycleReport:
        """
        Run the control period in which :meth:`cycle` raised ``error``: brake and drop the goal.

        The goal is dropped (a path is aborted) and the solver is made anew for the next
        cycle, whose state it may have left behind; ``message`` says what happened.
        """
        with self._lock:
            self._computing = False
            self._written.notify_all()
            failed = self._cycled
            self._message = (f'control cycle failed ({type(error).__name__}: {error}); the '
                             f'{failed.mode.name.lower()} goal is dropped and the arm brakes '
                             'to rest')
            if self._goal is failed:        # not a newer goal that arrived meanwhile
                if failed.plan is not None:
                    self._end_path(failed.plan, self._message)
                self._goal = IDLE
            self._ik_config = None
            config, start, previous = self._config, self._q, self._velocity
            self._q, self._velocity = braked(config, start, previous)
            # Velocity commands brake from the one sent last, without a correction.
            command_velocity = None if self._velocity_commands is None else \
                self._velocity_commands.command(self._velocity, start, None, config.period,
                                                command_limits(config))
            return CycleReport(q=self._q, velocity=self._velocity,
                               acceleration=(self._velocity - previous) / config.period,
                               mode=Mode.IDLE, message=self._message,
                               command_velocity=command_velocity, **_reported(self._errors),
                               **NOT_SOLVED)

    def measure(self, names, positions, velocities, stamp: float, received: float) -> bool:
        """Take a measured joint state (:meth:`.feedback.ArmFeedback.measure`; feedback on)."""
        assert self._feedback is not None
        return self._feedback.measure(names, positions, velocities, stamp, received)

    def reject(self, message: str) -> None:
        """Record why an input was refused, for ik_status.message."""
        with self._lock:
            self._message = message

    def cycle(self, now: float = 0.0) -> CycleReport:
        """
        Run one control period: step towards the goal, or play the path's next sample.

        ``now`` (s, the node's clock) ages the measured state when feedback is on.
        """
        with self._lock:
            config, goal, q, index = self._config, self._goal, self._q, self._path_index
            previous = self._velocity
            self._computing, self._cycled = True, goal
        if self._ik_config is not config:
            self._ik, self._ik_config = config.make_solver(), config
        measured = None if self._feedback is None else self._feedback.step(
            now, config.period, q, previous, config.model, config.settings.enforce_limits)
        if measured is not None and measured.status is Feedback.WAITING:
            return self._wait(goal, measured)
        if measured is not None:
            q, previous = measured.q, measured.velocity
        held = measured is not None and (measured.status is Feedback.STALE
                                         or (measured.resynced and goal.plan is not None))
        step = self._step(config, IDLE if held else goal, q, previous, index,
                          None if measured is None else measured.leash)
        with self._lock:
            moved, velocity, errors, message, written = self._write(
                config, goal, (q, previous), step, held, measured)
        command_velocity = None
        if measured is not None and self._velocity_commands is not None:
            if measured.resynced:
                self._velocity_commands.restart(previous)
            # No correction while the state is stale: an error that no measurement updates
            # would keep the arm moving while the commands brake and hold.
            command_velocity = self._velocity_commands.command(
                velocity, q, None if measured.status is Feedback.STALE else measured.measured,
                written.period, command_limits(written), measured.distrusted)
        return CycleReport(q=moved, velocity=velocity,
                           acceleration=(velocity - previous) / config.period, mode=goal.mode,
                           message=message, path_length=goal.path_length
                           if goal.plan is None else goal.plan.length,
                           command_velocity=command_velocity, **_reported(errors),
                           **{**NOT_SOLVED, **step.report}, **self._measured_report(measured))

    def _write(self, config: NodeConfig, goal: Goal, start: tuple[Array, Array],
               step: '_Step', held: bool, measured: FeedbackStep | None) -> tuple:
        """
        Write a computed period back (the lock held).

        Return (q, velocity, errors, message, the configuration they keep). A configuration
        that arrived meanwhile drops the period: the arm brakes from ``start`` (q, velocity)
        instead, within the new one's limits.
        """
        self._computing = False
        self._written.notify_all()
        current = self._goal
        if measured is not None and measured.message:
            self._message = measured.message
        if held and current is goal and goal.plan is not None:
            self._end_path(goal.plan, f'path stopped: {self._message}')
        if self._config is not config:
            self._q, self._velocity = braked(self._config, *start)
            return self._q, self._velocity, self._errors, self._message, self._config
        self._q, self._velocity, self._errors = step.q, step.velocity, step.errors
        if current is goal and goal.plan is not None and not held:
            self._path_index = step.path_index
            self._end_if_played(goal.plan)
        if current is goal and step.stalled:
            self._message = (f'target not reached: {step.errors[0]:.4g} m away at the closest '
                             'point found')
        return step.q, step.velocity, step.errors, self._message, config

    def _step(self, config: NodeConfig, goal: Goal, q: Array, previous: Array, index: int,
              leash: Leash | None) -> '_Step':
        """
        Return this period's step towards ``goal``, from the state (``q``, ``previous``).

        A streamed target keeps to ``leash``; a path plays sample ``index``.
        """
        if goal.mode in (Mode.POINT, Mode.POSE):
            assert goal.position is not None
            result = self._ik.step_period(q, goal.position, config.period,
                                          followed_rotation(config, goal.rotation), previous,
                                          PeriodBudget(config.cycle_budget), leash)
            stalled = (not result.converged
                       and np.max(np.abs(result.q - q), initial=0.0) < STALLED_STEP)
            return _Step(result.q, result.velocity, _errors(result), _solved(result), stalled)
        if goal.plan is None:       # idle: brake to rest
            return _Step(*braked(config, q, previous), self._errors, {})
        sample = goal.plan.take(index, config.cycle_budget)
        if sample is None:     # the plan is over
            return _Step(*braked(config, q, previous), self._errors, {'path_index': index},
                         path_index=index)
        return _Step(sample.q, sample.velocity, _errors(sample),
                     {**_solved(sample), 'path_index': index}, path_index=index + 1)

    def _wait(self, goal: Goal, measured: FeedbackStep) -> CycleReport:
        """End a period that commands nothing: no complete measured state yet."""
        with self._lock:
            self._computing = False
            self._written.notify_all()
            self._message = measured.message
            return CycleReport(q=self._q, velocity=self._velocity,
                               acceleration=np.zeros_like(self._velocity), mode=goal.mode,
                               message=self._message, command=False, **_reported(self._errors),
                               **NOT_SOLVED, **self._measured_report(measured))

    def _measured_report(self, measured: FeedbackStep | None) -> dict:
        """Return the feedback fields of a period's report."""
        feedback = self._feedback
        if measured is None or feedback is None:
            return {}
        return {'feedback': measured.status, 'measured_age': measured.age,
                'measured_stamp': measured.stamp, 'measured_gap': measured.gap,
                'resyncs': feedback.resyncs,
                'resync_joints': feedback.resync_joints,
                'measured_rejected': feedback.rejected}

    def solve_request(self, position: Array, rotation: Array | None, seed: Array | None,
                      time_budget: float | None, use_orientation: bool) -> SolveRequest:
        """
        Return the request a solver answers for solve_ik (:func:`.answers.answer`).

        ``seed`` None: the newest measured joint state (feedback on; RequestError before the
        first), else the joint state; ``time_budget`` None: service_time_budget; the
        orientation as ``use_orientation`` says.
        """
        with self._lock:
            config, current = self._config, self._q
        measured = None if self._feedback is None else self._feedback.newest
        if measured is not None:
            current = measured.q
        elif self._feedback is not None and seed is None:
            raise RequestError('no measured joint state yet: a call without a seed starts '
                               "from the arm's; give a seed")
        return SolveRequest(position, followed_rotation(config, rotation, use_orientation),
                            current if seed is None else seed,
                            config.service_time_budget if time_budget is None else time_budget)

    def solve_ik(self, position: Array, rotation: Array | None, seed: Array | None,
                 time_budget: float | None, use_orientation: bool,
                 should_stop: ShouldStop | None = None) -> SolveOutcome:
        """
        Answer one solve_ik request here (a worker's job in the node); never moves the arm.

        The request of :meth:`solve_request`; ``should_stop()`` ends the search early.
        """
        request = self.solve_request(position, rotation, seed, time_budget, use_orientation)
        config = self._config
        if self._service_config is not config:
            self._service_ik, self._service_config = config.make_solver(), config
        return answer(config, self._service_ik, request, should_stop)

    def _end_if_played(self, plan: PathPlan) -> None:
        """
        End the path (the lock held) after its last sample, or at once if its solver failed.

        The arm then brakes to rest; the path succeeded if it ended on its last pose.
        """
        if plan.error is not None:
            self._end_path(plan, f'path stopped: the solver failed ({plan.error})')
        elif plan.finished and self._path_index >= plan.solved:
            self._message = plan.end_message
            plan.end(PathOutcome.ABORTED if self._message else PathOutcome.SUCCEEDED,
                     self._message, played=True)
            self._goal = IDLE

    def _end_path(self, plan: PathPlan, message: str) -> None:
        """Abort the path followed (the lock held): the arm brakes to rest; say why."""
        self._message = message
        plan.end(PathOutcome.ABORTED, message)
        self._goal, self._path_index = IDLE, 0

    def _replace(self, goal: Goal) -> None:
        """Make ``goal`` the one followed (the lock held); a path it replaces is preempted."""
        if self._goal.plan is not None and goal is not self._goal:
            self._goal.plan.end(PathOutcome.PREEMPTED,
                                f'preempted by a newer {goal.mode.name.lower()} goal')
        held = '' if self._feedback is None else self._feedback.hold_reason
        self._goal, self._path_index, self._message = goal, 0, held

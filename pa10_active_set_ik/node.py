# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
ik_node: the ROS 2 interface of the active-set IK solver.

A thin adapter: it unpacks messages, hands them to :class:`ActiveSetIK` and packs the results.
Parameter rules live in :mod:`config`, path timing and solution checks in :mod:`goals`.

Threads: the control loop has one of its own; it starts a cycle at the start of every control
period (an rclpy timer does not hold 1 kHz: the executor's Python keeps the GIL) and publishes
joint_states and ik_status itself. A SingleThreadedExecutor in the main thread takes the
targets, paths, solve_ik calls and parameter changes (a MultiThreadedExecutor measured worse:
its per-callback Python takes the GIL from the control loop); a solve_ik call delays the intake
of newer targets, never the control loop. A path is solved in a thread of its own, so that a
newer goal can stop it at once. Only the control loop moves the joint state. The others
exchange data with it under one lock that is never held while solving. A period whose result
would follow a path or parameters that arrived while it was being computed is dropped (the arm
holds for that period): those were checked against, or solved from, the state as it was when
they arrived.
"""

from dataclasses import dataclass, fields, replace
import math
import os
import sys
import threading
import time

from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import Path
import numpy as np
from pa10_active_set_ik_interfaces.msg import IKStatus
from pa10_active_set_ik_interfaces.srv import SolveIK
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from .config import build_config, ConfigError, joint_specs, load_model, ROBOT_SPECS, \
    SETTINGS_SPECS
from .goals import path_times, resample, solution_errors
from .kinematics import quaternion_to_rotation
from .solver import TrackResult

STREAMING_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
GOAL_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
THROTTLE = 1.0              # s between two warnings about rejected input
SERVICE_ORIENTATION_WEIGHT = 1.0   # m^2/rad^2 for use_orientation while orientation_weight = 0
STALLED_STEP = 1e-9         # rad; a period moving less than this has stopped
PATH_CHUNK = 10             # path samples solved between two checks for a newer goal
WAKE_PERIOD = 0.1           # s between two overrun checks on the executor
SWITCH_INTERVAL = 2e-4      # s a thread waits for the GIL before it asks for it (Python: 5 ms)


@dataclass(frozen=True)
class _Goal:
    """What the control loop follows; replaced whole, never mutated."""

    mode: int                          # IKStatus.MODE_*
    position: np.ndarray | None = None
    rotation: np.ndarray | None = None
    plan: TrackResult | None = None    # MODE_PATH; None while the path is being solved
    path_length: int = 0


_IDLE = _Goal(IKStatus.MODE_IDLE)


def _check_state(config, q, what: str):
    """Refuse limits that exclude the state the arm starts from: it would have to jump."""
    outside = config.settings.enforce_limits and config.outside_limits(q)
    if outside:
        raise ConfigError(f'{what}: {outside}')


class IKNode(Node):
    """Streams JointState towards the newest target, tracks paths and answers solve_ik."""

    def __init__(self):
        super().__init__('pa10_ik')
        try:
            self._urdf, self._values, self._config = self._declare_parameters()
        except ConfigError as error:
            self.get_logger().fatal(f'invalid parameters: {error}')
            self.destroy_node()
            raise
        config = self._config
        self._names = list(config.model.joint_names)
        self._lock = threading.Lock()
        self._stopping = threading.Event()
        self._control_thread = threading.Thread(target=self._control_loop, name='control')
        self._planner = None         # the thread solving the newest path
        self.failed = False          # the control loop stopped on an exception
        self._overruns = 0           # control periods skipped because the loop was late
        self._reported_overruns = 0
        self._q = config.initial_positions.copy()
        self._goal = _IDLE
        self._path_index = 0
        self._errors = (0.0, 0.0, False)     # position, orientation error, converged
        self._message = ''
        self._ik, self._ik_config = config.make_solver(), config
        self._service_ik, self._service_config = config.make_solver(), config

        self._joint_states = self.create_publisher(JointState, 'joint_states', 10)
        self._status = self.create_publisher(IKStatus, 'ik_status', 10)
        self._trajectory = self.create_publisher(JointTrajectory, 'joint_trajectory', 10)
        self.create_subscription(Point, 'target_point', self._on_point, STREAMING_QOS)
        self.create_subscription(PoseStamped, 'target_pose', self._on_pose, STREAMING_QOS)
        self.create_subscription(Path, 'target_path', self._on_path, GOAL_QOS)
        self.create_service(SolveIK, 'solve_ik', self._on_solve_ik)
        self.add_pre_set_parameters_callback(self._accept_integers_as_doubles)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.create_timer(WAKE_PERIOD, self._report_overruns)
        self.get_logger().info(
            f'{len(self._names)} joints {config.model.base_frame} -> {config.model.tip_frame}, '
            f'{config.control_rate:g} Hz, method {config.settings.method}, '
            f'limits {"enforced" if config.settings.enforce_limits else "NOT enforced"}')

    # Parameters -------------------------------------------------------------------------

    def _declare_parameters(self):
        robot = self._declare(ROBOT_SPECS)
        urdf = load_model(robot)
        values = {**robot, **self._declare(joint_specs(urdf) + SETTINGS_SPECS)}
        config = build_config(values, urdf)
        _check_state(config, config.initial_positions, 'initial_positions')
        return urdf, values, config

    def _declare(self, specs) -> dict:
        values = {}
        for spec in specs:
            descriptor = ParameterDescriptor(description=spec.description,
                                             read_only=spec.read_only,
                                             additional_constraints=spec.constraints)
            if spec.bounds and isinstance(spec.bounds[0], int):
                descriptor.integer_range = [IntegerRange(
                    from_value=spec.bounds[0], to_value=spec.bounds[1], step=1)]
            elif spec.bounds:
                descriptor.floating_point_range = [FloatingPointRange(
                    from_value=spec.bounds[0], to_value=spec.bounds[1], step=0.0)]
            try:
                values[spec.name] = self.declare_parameter(
                    spec.name, spec.default, descriptor).value
            except (InvalidParameterTypeException, InvalidParameterValueException) as error:
                raise ConfigError(f'{spec.name}: {error.args[0]}') from error
        return values

    def _accept_integers_as_doubles(self, parameters):
        """Let `ros2 param set ... learning_rate 1` set a double parameter to 1.0."""
        coerced = []
        for parameter in parameters:
            declared = (Parameter.Type(self.describe_parameter(parameter.name).type)
                        if self.has_parameter(parameter.name) else None)
            if declared == Parameter.Type.DOUBLE and parameter.type_ == Parameter.Type.INTEGER:
                parameter = Parameter(parameter.name, declared, float(parameter.value))
            elif (declared == Parameter.Type.DOUBLE_ARRAY
                  and parameter.type_ == Parameter.Type.INTEGER_ARRAY):
                parameter = Parameter(parameter.name, declared,
                                      [float(v) for v in parameter.value])
            coerced.append(parameter)
        return coerced

    def _on_set_parameters(self, parameters) -> SetParametersResult:
        """Validate a run-time change as a whole; the next control cycle runs with it."""
        changes = {p.name: p.value for p in parameters if p.name in self._values}
        if not changes:
            return SetParametersResult(successful=True)
        values = {**self._values, **changes}
        with self._lock:
            try:
                config = build_config(values, self._urdf)
                _check_state(config, self._q, 'the current joint state (move it first)')
            except ConfigError as error:
                return SetParametersResult(successful=False, reason=str(error))
            self._values, self._config = values, config
            if self._goal.mode == IKStatus.MODE_PATH and self._goal.plan is not None:
                self._goal = _IDLE
                self._message = ('path stopped: it was solved with the previous parameters; '
                                 'send it again')
        self.get_logger().info(f'parameters changed: {changes}')
        return SetParametersResult(successful=True)

    # Control loop -----------------------------------------------------------------------

    def start(self):
        """Start the control loop in a thread of its own."""
        self._control_thread.start()

    def stop(self):
        """Drop the goal, stop a path being solved and the control loop after its cycle."""
        self._set_goal(_IDLE)
        self._stopping.set()
        for thread in (self._control_thread, self._planner):
            if thread is not None and thread.is_alive():
                thread.join()

    def _control_loop(self):
        """
        Run one control cycle per period, each started at its period's absolute start time.

        A cycle starts within its own period or not at all: when the loop is late (a cycle
        or the machine overran), the periods already past are skipped, never made up in a
        burst; ``ik_status.overruns`` counts them and :meth:`_report_overruns` logs them.
        """
        period = self._config.period          # control_rate is read-only
        try:
            self._raise_priority(self._config.thread_priority)
            start = time.monotonic()
            index = 0                         # the next period to run
            while not self._stopping.wait(start + index * period - time.monotonic()):
                current = max(index, int((time.monotonic() - start) / period))
                self._overruns += current - index
                self._control_cycle()
                index = current + 1
        except Exception:
            if not self.context.ok():
                return        # SIGTERM shut ROS down during this cycle: main() is stopping
            self.failed = True
            self.context.try_shutdown()     # a bug: stop the node rather than fall silent
            raise

    def _raise_priority(self, priority: int):
        """
        Run the calling thread (the control loop) under SCHED_FIFO at ``priority``, if not 0.

        Then other processes of a busy machine no longer preempt a cycle; the GIL still can
        delay one (the executor thread, at normal priority, hands it over within
        SWITCH_INTERVAL when it runs, later when it is itself preempted while holding it).
        """
        if not priority:
            return
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        except (OSError, AttributeError) as error:    # no permission, or not Linux
            self.get_logger().warning(f'thread_priority {priority}: SCHED_FIFO refused '
                                      f'({error}); the control loop keeps normal scheduling')
        else:
            self.get_logger().info(f'control loop thread: SCHED_FIFO priority {priority}')

    def _report_overruns(self):
        """
        Warn, at most once per THROTTLE, when the control loop has skipped periods.

        An executor timer: Python takes Ctrl-C in the main thread between two bytecodes, so its
        period also bounds how long the executor may wait when no message arrives.
        """
        if self._overruns > self._reported_overruns:
            self._reported_overruns = self._overruns
            self.get_logger().warning(f'control loop late: {self._overruns} periods skipped '
                                      'since start-up', throttle_duration_sec=THROTTLE)

    def _control_cycle(self):
        with self._lock:
            config, goal, q, index = self._config, self._goal, self._q, self._path_index
        if self._ik_config is not config:
            self._ik, self._ik_config = config.make_solver(), config
        status = IKStatus(mode=goal.mode, path_length=goal.path_length, overruns=self._overruns)
        velocity = np.zeros_like(q)
        if goal.mode in (IKStatus.MODE_POINT, IKStatus.MODE_POSE):
            result = self._ik.step_period(q, goal.position, config.period, goal.rotation,
                                          compute_budget=config.cycle_budget)
            moved = result.q
            velocity = result.velocity
            errors = (result.position_error, result.orientation_error, result.converged)
            status.iterations = int(result.iterations)
            status.backtracked = bool(result.backtracked)
            status.compute_time = float(result.compute_time)
            status.active_set = result.cases.tolist()
            stalled = (not result.converged
                       and np.max(np.abs(result.q - q), initial=0.0) < STALLED_STEP)
        elif goal.plan is not None:
            plan = goal.plan
            moved, velocity = plan.q[index], plan.velocity[index]
            errors = (float(plan.position_error[index]), float(plan.orientation_error[index]),
                      bool(plan.converged[index]))
            status.iterations = int(plan.iterations[index])
            status.backtracked = bool(plan.backtracked[index])
            status.active_set = plan.cases[index].tolist()
            status.compute_time = float(plan.compute_time[index])   # when it was solved
            status.path_index = index
            stalled = False
        else:     # idle, or a path being solved: hold
            moved, errors, stalled = q, self._errors, False
        with self._lock:
            current = self._goal
            if self._config is not config or (
                    current is not goal and current.mode == IKStatus.MODE_PATH):
                # New parameters or a new path were checked against the state as it was when
                # they arrived (a new streaming target may follow this period's motion).
                moved, velocity, errors = q, np.zeros_like(q), self._errors
            else:
                self._q, self._errors = moved, errors
                if current is goal and goal.plan is not None:
                    self._path_index = index + 1
                    if self._path_index == len(goal.plan.q):
                        self._goal = _IDLE
                if current is goal and stalled:
                    self._message = (f'target not reached: {errors[0]:.4g} m away at the closest '
                                     'point found')
            status.message = self._message
        stamp = self.get_clock().now().to_msg()
        self._joint_states.publish(JointState(
            header=Header(stamp=stamp), name=self._names,
            position=moved.tolist(), velocity=velocity.tolist()))
        status.header.stamp = stamp
        status.position_error, status.orientation_error = float(errors[0]), float(errors[1])
        status.converged = bool(errors[2])
        status.joint_names = self._names
        self._status.publish(status)

    def _set_goal(self, goal: _Goal):
        with self._lock:
            self._goal, self._path_index, self._message = goal, 0, ''

    def _reject(self, source: str, reason: str):
        message = f'{source} rejected: {reason}'
        with self._lock:
            self._message = message
        self.get_logger().warning(message, throttle_duration_sec=THROTTLE)

    # Streaming targets and paths ----------------------------------------------------------

    def _on_point(self, msg: Point):
        position = np.array([msg.x, msg.y, msg.z])
        if np.all(np.isfinite(position)):
            self._set_goal(_Goal(IKStatus.MODE_POINT, position))
        else:
            self._reject('target_point', f'not finite: {position.tolist()}')

    def _on_pose(self, msg: PoseStamped):
        try:
            position, rotation = self._unpack_pose(msg)
            self._set_goal(_Goal(IKStatus.MODE_POSE, position, rotation))
        except ValueError as error:
            self._reject('target_pose', str(error))

    def _on_path(self, msg: Path):
        config = self._config
        try:
            if not msg.poses:
                raise ValueError('the path has no poses')
            self._check_frame(msg.header.frame_id)
            poses = [self._unpack_pose(pose) for pose in msg.poses]
            stamps = [pose.header.stamp.sec + 1e-9 * pose.header.stamp.nanosec
                      for pose in msg.poses]
            times = path_times(stamps, config.path_default_period)
            targets, rotations = resample(times, [p for p, _ in poses],
                                          np.array([r for _, r in poses]), config.period)
        except ValueError as error:
            self._reject('target_path', str(error))
            return
        goal = _Goal(IKStatus.MODE_PATH, path_length=len(targets))
        self._set_goal(goal)
        self._planner = threading.Thread(target=self._plan_path, name='path',
                                         args=(goal, targets, rotations, len(msg.poses)))
        self._planner.start()

    def _plan_path(self, goal: _Goal, targets, rotations, poses: int):
        """Solve an accepted path beside the executor, so that a newer goal can stop it."""
        while True:
            with self._lock:
                config, q0 = self._config, self._q
            plan = self._solve_path(goal, config, q0, targets, rotations)
            with self._lock:
                if self._goal is not goal or plan is None:
                    return        # superseded by a newer goal
                if self._config is not config:
                    continue      # parameters changed while solving: solve again with them
                self._goal = _Goal(IKStatus.MODE_PATH, plan=plan, path_length=len(targets))
                self._path_index = 0
            break
        self._publish_trajectory(plan, config.period)
        self.get_logger().info(f'path accepted: {poses} poses, {len(targets)} periods, '
                               f'final error {plan.position_error[-1]:.3g} m')

    def _solve_path(self, goal, config, q0, targets, rotations) -> TrackResult | None:
        """Run the solver's track() in chunks; None as soon as ``goal`` is superseded."""
        ik, chunks = config.make_solver(), []
        for start in range(0, len(targets), PATH_CHUNK):
            if self._goal is not goal:
                return None
            part = slice(start, start + PATH_CHUNK)
            chunks.append(ik.track(targets[part], config.period,
                                   chunks[-1].q[-1] if chunks else q0, rotations[part]))
        return TrackResult(*(np.concatenate([getattr(chunk, field.name) for chunk in chunks])
                             for field in fields(TrackResult)))

    def _publish_trajectory(self, plan: TrackResult, period: float):
        """Send the solved path as ros2_control's joint_trajectory_controller takes it."""
        trajectory = JointTrajectory(joint_names=self._names)
        trajectory.header.stamp = self.get_clock().now().to_msg()
        for k, (q, velocity) in enumerate(zip(plan.q, plan.velocity)):
            nanoseconds = round((k + 1) * period * 1e9)     # sample k ends period k + 1
            trajectory.points.append(JointTrajectoryPoint(
                positions=q.tolist(), velocities=velocity.tolist(),
                time_from_start=Duration(sec=nanoseconds // 10**9,
                                         nanosec=nanoseconds % 10**9)))
        self._trajectory.publish(trajectory)

    # solve_ik ---------------------------------------------------------------------------

    def _on_solve_ik(self, request, response):
        with self._lock:
            config, current = self._config, self._q
        if self._service_config is not config:
            self._service_ik, self._service_config = config.make_solver(), config
        ik = self._service_ik
        response.solution.name = self._names
        try:
            position, rotation = self._unpack_pose(request.target)
            seed = self._seed(request.seed, current)
            budget = self._time_budget(request.timeout, config.service_time_budget)
        except ValueError as error:
            response.message = f'invalid request: {error}'
            response.position_error = response.orientation_error = math.nan
            return response
        settings = config.settings
        if not request.use_orientation:
            rotation = None
        elif settings.orientation_weight == 0:
            settings = replace(settings, orientation_weight=SERVICE_ORIENTATION_WEIGHT)
        ik.settings = settings
        result = ik.solve(position, seed, rotation, time_budget=budget)
        # Trust nothing: check the answer by forward kinematics and against the limits.
        position_error, orientation_error = solution_errors(ik.model, result.q, position,
                                                            rotation)
        reached = position_error <= settings.position_tolerance and (
            rotation is None or orientation_error <= settings.orientation_tolerance)
        outside = config.outside_limits(result.q)
        response.success = bool(reached and not outside)
        if response.success:
            response.message = f'reached in {result.iterations} iterations'
        elif outside:
            response.message = f'solution outside the limits: {outside}'
        else:
            response.message = (f'not reached ({result.status} after {result.iterations} '
                                f'iterations): closest point found is {position_error:.4g} m'
                                + (f', {orientation_error:.4g} rad' if rotation is not None
                                   else '') + ' away')
        if result.seed_clamped:
            response.message += '; the seed was outside the limits and was clamped'
        response.solution.header.stamp = self.get_clock().now().to_msg()
        response.solution.position = result.q.tolist()
        response.position_error, response.orientation_error = position_error, orientation_error
        response.iterations = int(result.iterations)
        return response

    def _seed(self, seed: JointState, current: np.ndarray) -> np.ndarray:
        """Joint positions of a seed JointState, matched by name; empty = ``current``."""
        if not seed.name and not seed.position:
            return current
        if len(seed.name) != len(seed.position):
            raise ValueError(f'seed has {len(seed.name)} names but {len(seed.position)} '
                             'positions; name every position')
        by_name = dict(zip(seed.name, seed.position))
        if len(by_name) != len(seed.name):
            raise ValueError(f'seed names a joint more than once: {list(seed.name)}')
        unknown = sorted(set(by_name) - set(self._names))
        missing = [name for name in self._names if name not in by_name]
        if unknown or missing:
            raise ValueError(f'seed joint names must be {self._names}; unknown {unknown}, '
                             f'missing {missing}')
        values = np.array([by_name[name] for name in self._names])
        if not np.all(np.isfinite(values)):
            raise ValueError(f'seed positions must be finite, got {values.tolist()}')
        return values

    @staticmethod
    def _time_budget(timeout: Duration, default: float) -> float:
        """Seconds of a Duration, fractions included; zero means ``default``."""
        if timeout.sec < 0 or timeout.nanosec >= 1_000_000_000:
            raise ValueError(f'timeout must be a non-negative Duration, got sec={timeout.sec} '
                             f'nanosec={timeout.nanosec}')
        seconds = timeout.sec + 1e-9 * timeout.nanosec
        return seconds if seconds > 0 else default

    # Message unpacking ------------------------------------------------------------------

    def _check_frame(self, frame_id: str):
        base = self._config.model.base_frame
        if frame_id not in ('', base):
            raise ValueError(f'frame_id {frame_id!r} is not {base!r} (nor empty); this node '
                             'does not transform between frames')

    def _unpack_pose(self, msg: PoseStamped):
        """Position (3,) and rotation (3, 3) of a PoseStamped in the base frame."""
        self._check_frame(msg.header.frame_id)
        p, o = msg.pose.position, msg.pose.orientation
        position = np.array([p.x, p.y, p.z])
        if not np.all(np.isfinite(position)):
            raise ValueError(f'position not finite: {position.tolist()}')
        return position, quaternion_to_rotation([o.x, o.y, o.z, o.w])


def main(args=None):
    """Run ik_node until Ctrl-C (exit 0); invalid parameters or a failed control loop exit 1."""
    # Ctrl-C raises KeyboardInterrupt here instead of shutting the context down under the
    # callbacks that are still running; SIGTERM keeps rclpy's handler.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.SIGTERM)
    # A thread waiting for the GIL gets it within SWITCH_INTERVAL: the control loop starts on
    # time while a solve_ik call computes.
    sys.setswitchinterval(SWITCH_INTERVAL)
    try:
        node = IKNode()
    except ConfigError:
        rclpy.try_shutdown()
        return 1
    executor = SingleThreadedExecutor()
    try:
        executor.add_node(node)
        node.start()
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.stop()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 1 if node.failed else 0

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
ik_node: the ROS 2 interface of the active-set IK solver, a thin adapter over the tracker.

It declares the parameters (:mod:`.parameters`, rules in :mod:`.config`), converts messages
(:mod:`.conversions`) and runs the control loop's thread (doc/design.md, "The node's
threads").
"""

import math
import os
import queue
import threading
import time
import traceback

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import Path
from pa10_active_set_ik_interfaces.msg import IKStatus
from pa10_active_set_ik_interfaces.srv import SolveIK
from rcl_interfaces.msg import SetParametersResult
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory

from . import conversions
from .answers import STOPPING
from .config import build_config, NODE_NAME, NodeConfig
from .follow_path import FollowPathServer
from .health import LoopHealth
from .joint_state_bytes import JointStateReader
from .parameters import declare_parameters, integers_as_doubles, plain_value
from .path_bytes import PathFields, read_path
from .paths import path_times, resample
from .polled import in_arrival_order, PolledService, PolledSubscription
from .schedule import PeriodSchedule
from .target_bytes import read_point, read_pose
from .throttle import LaterLog, Throttle
from .tracker import Goal, GoalTracker, Mode
from .trajectory_bytes import joint_trajectory_bytes
from .workers import close_all, PathWorker, ServicePool
from ..exceptions import ConfigError, IKError, RequestError

STREAMING_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
GOAL_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
# Matches reliable and best-effort joint_states publishers; the newest state is what counts.
# Deep enough for the arm's state behind a period of other drivers' (a gripper's at 1 kHz).
MEASURED_QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.BEST_EFFORT)
# Requests and responses queue this deep: at the default 10, a burst of concurrent calls drops
# some unanswered (benchmarks/service_bench.py). Otherwise the services' default profile.
SERVICE_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
# No incompatible-QoS or incompatible-type handler on the node's topics: each is one more entity
# in every wait of the executor, whose Python cost grows with their number; the other end of a
# mismatch reports it (doc/design.md, "The executor's load").
QUIET = {'use_default_callbacks': False}
THROTTLE = 1.0              # s between two warnings of one kind
REPORT_PERIOD = 1.0         # s between two /diagnostics reports and looks at the warnings
CALL_POLL = 1e-3            # s between two takes of the solve_ik calls while the loop waits
CALL_MARGIN = 6e-4          # s before the next period in which the loop serves no more calls,
CALL_MARGIN_SHARE = 0.2     # ... or this share of the period if less
SHUTDOWN_WAIT = 0.3         # s the executor and a path solve get to finish when the node stops
BRAKE_WAIT = 1.0            # s the arm gets to brake to rest within its limits when it stops
SIM_TIME_FIXED = ("use_sim_time is read only at start-up (the commands' stamps and the measured "
                  "states' ages keep to one clock): set it in the launch file or --params-file")


class IKNode(Node):
    """Streams JointState towards the newest target, tracks paths and answers solve_ik."""

    def __init__(self):
        # rclpy declares what a --params-file or -p gave: their names are checked against ours.
        super().__init__(NODE_NAME, automatically_declare_parameters_from_overrides=True)
        try:
            self._urdf, self._values, config = declare_parameters(self)
            self._tracker = GoalTracker(config)
        except ConfigError as error:
            self.get_logger().fatal(f'invalid parameters: {error}')
            self.destroy_node()
            raise
        self._names = list(config.model.joint_names)
        self._sim_time = self.get_parameter('use_sim_time').value
        self._stopping = threading.Event()
        self._publishing = threading.Lock()     # the final command is the last one sent
        # The loop's take of the streamed targets, and a path's acceptance, which drains them:
        # a target that arrived before a path is older than it, whenever the loop takes it.
        self._intake = threading.Lock()
        self._paths_accepted = 0
        self._control_thread = self.thread(self._control_loop, 'control')
        self._planner = None         # the thread waiting to publish the newest trajectory
        self.failed = False          # a thread of the node ended on an exception
        self._faults: set[str] = set()   # where the cycle errors logged with a traceback arose
        self._overruns = 0           # control periods skipped because the loop was late
        self._reported_overruns = 0
        # One throttle per kind of warning; those of the loop's input are logged later.
        self._faults_throttle, self._overruns_throttle = Throttle(THROTTLE), Throttle(THROTTLE)
        self._rejected_throttle = Throttle(THROTTLE)
        self._refused_targets = LaterLog(self.get_logger().warning, Throttle(THROTTLE))
        self._ignored_measured = LaterLog(self.get_logger().warning, Throttle(THROTTLE))
        self._open_interfaces(config)
        self.get_logger().info(
            f'{len(self._names)} joints {config.model.base_frame} -> {config.model.tip_frame}, '
            f'{config.control_rate:g} Hz, method {config.settings.method}, '
            f'limits {"enforced" if config.settings.enforce_limits else "NOT enforced"}, '
            f'solver_workers {config.solver_workers}; ' + (
                'publishing joint_states (no feedback)' if self._feedback is None else
                'feedback from joint_states, commands on joint_command as '
                f'{self._feedback.command_interface}'))

    def create_publisher(self, *args, **kwargs):
        """Create a publisher, by default without QoS event handlers (see :data:`QUIET`)."""
        if kwargs.get('event_callbacks') is None:     # rclpy's default for None has them
            kwargs['event_callbacks'] = PublisherEventCallbacks(**QUIET)
        return super().create_publisher(*args, **kwargs)

    def create_subscription(self, *args, **kwargs):
        """Create a subscription, by default without QoS event handlers (see :data:`QUIET`)."""
        if kwargs.get('event_callbacks') is None:
            kwargs['event_callbacks'] = SubscriptionEventCallbacks(**QUIET)
        return super().create_subscription(*args, **kwargs)

    def _open_interfaces(self, config: NodeConfig):
        """Create the topics, the service, the action, the timers and the solver workers."""
        self._feedback = config.feedback
        if self._feedback is None:
            self._joint_states = self.create_publisher(JointState, 'joint_states', 10)
        else:    # the robot publishes joint_states; commands go to joint_command
            self._commands = self.create_publisher(
                conversions.command_type(self._feedback.command_interface), 'joint_command', 10)
            self._measured = PolledSubscription(self, JointState, 'joint_states', MEASURED_QOS,
                                                raw=True)
            self._reader = JointStateReader()
        self._status = self.create_publisher(IKStatus, 'ik_status', 10)
        self._trajectory = self.create_publisher(JointTrajectory, 'joint_trajectory', 10)
        self._points = PolledSubscription(self, Point, 'target_point', STREAMING_QOS, raw=True)
        self._poses = PolledSubscription(self, PoseStamped, 'target_pose', STREAMING_QOS,
                                         raw=True)
        self._target_sources = (('target_point', self._point_goal),      # in the takes' order
                                ('target_pose', self._pose_goal))
        self.create_subscription(Path, 'target_path', self._on_path, GOAL_QOS, raw=True)
        self._paths = self._tracker.paths = PathWorker(self._values)
        self._solvers = ServicePool(self._values, config.solver_workers)
        self._calls = PolledService(self, SolveIK, 'solve_ik', SERVICE_QOS)
        self._answers: queue.SimpleQueue = queue.SimpleQueue()   # for the loop to send
        self._answering = threading.Lock()
        self._loop_answers = True           # until the node stops: then where they come
        self._health = LoopHealth(config.period)
        # s before a period in which the loop starts no answer or call (control_rate: read-only)
        self._call_margin = min(CALL_MARGIN, CALL_MARGIN_SHARE * config.period)
        self._diagnostics = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._follow_path = FollowPathServer(self, self._tracker, self._reject)
        self.add_pre_set_parameters_callback(lambda changes: integers_as_doubles(self, changes))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        # One executor wake a second: each costs the loop's interpreter 0.3-0.5 ms.
        self.create_timer(REPORT_PERIOD, self._report)

    # Parameters -------------------------------------------------------------------------

    def _on_set_parameters(self, parameters) -> SetParametersResult:
        """Validate a run-time change as a whole; the next control cycle runs with it."""
        if any(p.name == 'use_sim_time' and p.value != self._sim_time for p in parameters):
            return SetParametersResult(successful=False, reason=SIM_TIME_FIXED)
        changes = {p.name: plain_value(p) for p in parameters if p.name in self._values}
        if not changes:
            return SetParametersResult(successful=True)
        values = {**self._values, **changes}
        try:
            self._tracker.reconfigure(build_config(values, self._urdf))
        except ConfigError as error:
            return SetParametersResult(successful=False, reason=str(error))
        self._values = values
        for workers in (self._solvers, self._paths):    # before any later request
            workers.reconfigure(values)
        self.get_logger().info(f'parameters changed: {changes}')
        return SetParametersResult(successful=True)

    # Control loop -----------------------------------------------------------------------

    def start(self):
        """Start the control loop in a thread of its own."""
        self._control_thread.start()

    def stop(self) -> bool:
        """
        Hold from now on; stop the control loop after its cycle, and the solver workers.

        A follow_path goal being played is aborted, its result sent ("the node is stopping").
        The arm first brakes to rest within its limits (for BRAKE_WAIT at most); a velocity
        controller is then told to stop (:func:`.conversions.final_command`).

        Returns whether the threads ended within SHUTDOWN_WAIT.
        """
        self._tracker.close()
        deadline = time.monotonic() + BRAKE_WAIT
        while (self._control_thread.is_alive() and not self._tracker.at_rest
               and time.monotonic() < deadline):
            time.sleep(0.001)
        self._halt()
        for later in (self._refused_targets, self._ignored_measured):
            later.flush(force=True)      # what the loop noted last
        self._follow_path.close(SHUTDOWN_WAIT)       # a goal being played is aborted
        threads = [t for t in (self._control_thread, self._planner) if t is not None]
        for thread in threads:
            thread.join(SHUTDOWN_WAIT)
        if not self._control_thread.is_alive():     # its reads are over
            self._read_answers(0.0)                 # the answers given since its last
        close_all([self._solvers, self._paths])
        self._answer_calls_left()
        return not any(thread.is_alive() for thread in threads)

    def _halt(self) -> None:
        """Hold; let the control loop end its cycle, then send the final command."""
        self._tracker.close()
        self._stopping.set()
        control = self._control_thread
        if control.is_alive() and control is not threading.current_thread():
            control.join(SHUTDOWN_WAIT)
        final = None if self._feedback is None else conversions.final_command(
            self._feedback.command_interface, len(self._names))
        with self._publishing:
            if final is not None and self.context.ok():
                try:
                    self._commands.publish(final)
                except Exception as error:       # the publisher may be what failed
                    self.get_logger().error(f'the final command could not be sent: {error}')

    def thread(self, target, name: str) -> threading.Thread:
        """Return a thread running ``target`` whose unexpected end stops the node (exit 1)."""
        def run():
            try:
                target()
            except Exception as error:
                if self._stopping.is_set() or not self.context.ok():
                    return        # SIGTERM shut ROS down meanwhile: main() is stopping
                self.fail(f'thread {name!r} ended on an exception', error)
        return threading.Thread(target=run, name=name)

    def fail(self, what: str, error: BaseException) -> None:
        """Log ``what`` happened with the traceback (FATAL) and stop the node: exit code 1."""
        self.failed = True
        trace = ''.join(traceback.format_exception(error)).rstrip()
        self.get_logger().fatal(f'{what}; ik_node stops:\n{trace}')
        self._halt()          # a velocity controller is left at rest, as at a signal
        self.context.try_shutdown()

    def _control_loop(self):
        """
        Run one control cycle per period; ``ik_status.overruns`` counts skipped periods.

        The periods count from the end of the first cycle, whose one-off costs (the first
        publications, the executor starting beside it) are not the loop being late.
        """
        self._raise_priority(self._tracker.config.thread_priority)
        period = self._tracker.config.period             # control_rate: read-only
        report = self._cycle(period)
        schedule = PeriodSchedule(period)
        epoch = self.get_clock().now().nanoseconds - round(
            (schedule.clock() - schedule.start) * 1e9)
        schedule.begin()                    # the cycle just run is period 0
        self._publish(report, self._stamp(epoch, period, schedule.current), period)
        while self._wait(schedule):
            skipped = schedule.begin()
            self._overruns += skipped
            start = schedule.clock()
            self._publish(self._cycle(period), self._stamp(epoch, period, schedule.current),
                          period)
            self._health.record(start, start - schedule.due(), schedule.clock() - start,
                                skipped)

    def _wait(self, schedule: PeriodSchedule) -> bool:
        """
        Wait for the next period, serving the solve_ik calls meanwhile; False once stopping.

        An answer is sent as it comes, a call taken every CALL_POLL, until the margin before
        the period: the loop's own thread reads the workers' pipes and sends the answers, so no
        other thread holds the GIL for them. Answers read as the stop comes, the stop sends.
        """
        self._read_answers(0.0)             # those given during the cycle
        self._serve_calls(schedule, first=True)
        margin = self._call_margin
        while (delay := schedule.delay()) > margin:
            self._read_answers(min(delay - margin, CALL_POLL))
            if self._stopping.is_set():
                return False
            self._serve_calls(schedule)
        return not self._stopping.wait(max(schedule.delay(), 0.0))

    def _read_answers(self, timeout: float) -> None:
        """Wait up to ``timeout`` s for the workers' answers and exits; queue the answers."""
        try:
            self._solvers.read(timeout)
        except Exception as error:
            self._log_fault("reading the solve_ik workers' answers failed", error)

    def _cycle(self, period: float):
        """
        Run one control cycle; one that raises brakes instead, and its goal is dropped.

        The cycle first takes the streamed targets that arrived (where that fails, the period
        runs without them); with feedback, then the measured states, aged on the node's clock
        (sim time too).
        """
        try:
            self._take_targets()
        except Exception as error:          # the middleware's take
            self._log_fault('taking the streamed targets failed', error)
        try:
            if self._feedback is None:
                return self._tracker.cycle()
            now = self.get_clock().now().nanoseconds * 1e-9
            self._take_measured(now)
            return self._tracker.cycle(now)
        except Exception as error:
            report = self._tracker.fault(error)
            self._log_fault(report.message, error)
            return report

    def _log_fault(self, message: str, error: Exception) -> None:
        """Log ``message``: with the traceback the first time ``error`` is seen, one line after."""
        innermost = error.__traceback__
        while innermost.tb_next is not None:     # not extract_tb: it reads the source files
            innermost = innermost.tb_next
        key = (f'{type(error).__name__} at {innermost.tb_frame.f_code.co_filename}:'
               f'{innermost.tb_lineno}')
        if key in self._faults:
            if self._faults_throttle():
                self.get_logger().error(message)
        else:
            self._faults.add(key)
            trace = ''.join(traceback.format_exception(error)).rstrip()
            self.get_logger().error(f'{message}\n{trace}')

    def _stamp(self, epoch: int, period: float, index: int) -> Time:
        """
        Return period ``index``'s stamp: its nominal end, or on sim time the simulator's now.

        The loop paces on the host's clock, which a simulator's /clock need not keep to (it
        starts after the node, pauses, runs slower or faster): on sim time a period is stamped
        by that clock as it ends, so that TF and RViz see the simulator's time.
        """
        clock = self.get_clock()
        if clock.ros_time_is_active:
            return clock.now().to_msg()
        return conversions.period_stamp(epoch, period, index)

    def _publish(self, report, stamp, period: float):
        """Publish one control period's joint_states or command, and ik_status, at its end."""
        self._follow_path.cycled(report)
        header = Header(stamp=stamp)
        with self._publishing:
            if self._stopping.is_set():       # a cycle that outlasted the stop's wait
                return
            if self._feedback is None:
                self._joint_states.publish(conversions.joint_state(report, self._names, header))
            elif report.command:
                self._commands.publish(conversions.command(
                    self._feedback.command_interface, report, self._names, header, period))
            self._status.publish(conversions.ik_status(report, self._names, header,
                                                       self._overruns))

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

    def _report(self):
        """Log the control loop's warnings, then publish /diagnostics (an executor timer)."""
        self._log_warnings()
        self._report_health()

    def _log_warnings(self):
        """
        Log the control loop's warnings: skipped periods, refused inputs, ignored states.

        In the executor, so that the logger's cost is the executor's, not the loop's.
        """
        if self._overruns > self._reported_overruns and self._overruns_throttle():
            self._reported_overruns = self._overruns
            self.get_logger().warning(f'control loop late: periods skipped since start-up: '
                                      f'{self._overruns}')
        for later in (self._refused_targets, self._ignored_measured):
            later.flush()

    def _reject(self, source: str, reason: str):
        """Refuse an input the executor took (a path, a follow_path goal): warn now."""
        message = f'{source} rejected: {reason}'
        self._tracker.reject(message)
        if self._rejected_throttle():
            self.get_logger().warning(message)

    def _refuse_target(self, source: str, reason: str):
        """Refuse a streamed target (the loop took it): the executor warns (:class:`LaterLog`)."""
        message = f'{source} rejected: {reason}'
        self._tracker.reject(message)
        self._refused_targets.note(message)

    # The measured state ------------------------------------------------------------------

    def _take_measured(self, now: float):
        """
        Take the newest good one of the robot's joint states that arrived since the last period.

        Read newest first: the older ones behind a good one are superseded, and not read. A bad
        one is ignored, counted and warned about; one of other joints only (a gripper's) is
        passed over. A state arrived at the middleware's receive stamp, on the node's clock
        unless that is a simulator's (then, or with no stamp, ``now``).
        On sim time none is taken before the first /clock: it would age from 0, not its arrival.
        """
        sim_time = self.get_clock().ros_time_is_active
        if sim_time and now <= 0.0:
            return
        taken = self._measured.take()
        for raw, arrival in reversed(taken):
            received = now if sim_time or arrival <= 0 else min(arrival * 1e-9, now)
            try:
                if self._tracker.measure(*self._reader.read(raw), received):
                    return
            except IKError as error:
                self._ignored_measured.note(f'joint_states ignored: {error}')

    # Streaming targets and paths ----------------------------------------------------------

    def _take_targets(self):
        """
        Follow the streamed targets that arrived since the last period, in their order.

        Each topic keeps its newest message, so a period reads two at most; a bad one is
        refused and the goal kept. Where the middleware stamps the take, not the arrival
        (rmw_cyclonedds_cpp), a point and a pose of one period are followed in that order.
        """
        with self._intake:
            accepted = self._paths_accepted
            taken = in_arrival_order(self._points.take(), self._poses.take())
        for _, index, raw in taken:
            source, goal_of = self._target_sources[index]
            try:
                goal = goal_of(raw)
            except IKError as error:
                self._refuse_target(source, str(error))
                continue
            with self._intake:
                if self._paths_accepted == accepted:        # else a newer path won
                    self._tracker.follow(goal)

    def _point_goal(self, raw: bytes) -> Goal:
        position = conversions.point_target(read_point(raw), self._tracker.config.model)
        return Goal(Mode.POINT, position)

    def _pose_goal(self, raw: bytes) -> Goal:
        position, rotation = conversions.pose_target(*read_pose(raw), self._tracker.config.model)
        return Goal(Mode.POSE, position, rotation)

    def _on_path(self, raw: bytes):
        try:
            path = read_path(raw)
            targets, rotations = self.path_targets(path)
            self.start_path(targets, rotations, len(path.values))
        except IKError as error:
            self._reject('target_path', str(error))

    def path_targets(self, path: PathFields):
        """Check a path and resample it to one target per control period (RequestError)."""
        config = self._tracker.config
        if not len(path.values):
            raise RequestError('the path has no poses')
        conversions.check_frame(path.frame_id, config.model.base_frame)
        stamps, positions, rotations = conversions.unpack_poses(path.frames, path.values,
                                                                config.model)
        return resample(path_times(stamps, config.path_default_period), positions, rotations,
                        config.period)

    def start_path(self, targets, rotations, poses: int, use_orientation: bool | None = None):
        """
        Follow a checked path from the next period; joint_trajectory once it is solved.

        RequestError while feedback waits for a measured state, which a path starts from.
        The streamed targets that arrived before it are dropped, as it is newer (also when it is
        then refused: a stream's next target is followed).
        """
        with self._intake:
            self._points.take()
            self._poses.take()
            self._paths_accepted += 1
        goal = self._tracker.follow_path(targets, rotations, use_orientation)
        self.get_logger().info(f'path accepted: {poses} poses, {len(targets)} periods')
        planner = self.thread(lambda: self._publish_trajectory(goal), 'trajectory')
        planner.start()
        self._planner = planner         # started: a stop meanwhile may join it
        return goal

    def _publish_trajectory(self, goal: Goal):
        """Publish a path as a trajectory once the solver has finished all of it."""
        plan = goal.plan
        plan.join()
        if not plan.complete:
            return        # failed, or stopped before it was solved
        stamp = self.get_clock().now().seconds_nanoseconds()
        result = plan.result()
        trajectory = joint_trajectory_bytes(result, self._names, self._tracker.config.period,
                                            stamp)
        # Checked once the message is built: a path preempted, canceled or stopped meanwhile
        # is not published.
        if plan.outcome is not None and not plan.played_to_end:
            return
        self._trajectory.publish(trajectory)
        self.get_logger().info(f'path solved: {plan.length} periods, '
                               f'final error {result.position_error[-1]:.3g} m, '
                               f'solver lead at least {plan.min_lead} samples')
        if plan.catch_ups:
            self.get_logger().warning(f'path playback caught up with the solver: waited for '
                                      f'{plan.catch_ups} samples')

    # solve_ik ---------------------------------------------------------------------------

    def _serve_calls(self, schedule: PeriodSchedule, first: bool = False):
        """
        Send the answers the workers gave and hand them the calls waiting.

        While the margin is left before the next period, and the ``first`` time a period
        (after its publication) one of each at least: a burst of calls or answers never makes
        the loop late, nor starves. Where the middleware fails, the rest wait.
        """
        try:
            for serve in (self._send_answer, self._take_call):
                once = first
                while (once or schedule.delay() > self._call_margin) and serve():
                    once = False
        except Exception as error:
            self._log_fault('serving the solve_ik calls failed', error)

    def _send_answer(self) -> bool:
        """Send the oldest answer waiting; return whether there was one."""
        try:
            ready = self._answers.get_nowait()
        except queue.Empty:
            return False
        self._answer(*ready)
        return True

    def _answer_calls_left(self) -> None:
        """At the stop, send the answers given and refuse the calls waiting; later ones at once."""
        try:
            with self._answering:
                self._loop_answers = False
                while self._send_answer():
                    pass
            while (call := self._calls.take()) is not None:
                self._refuse_call(call[1], STOPPING)
        except Exception as error:         # rclpy shut down already (a thread failed)
            self.get_logger().error(f'solve_ik calls could not be answered: {error}')

    def _deliver(self, ready: tuple) -> None:
        """Queue a worker's answer for the loop (a pool thread); once the node stops, send it."""
        with self._answering:
            if self._loop_answers:
                self._answers.put(ready)
                return
        try:
            self._answer(*ready)
        except Exception as error:
            self.get_logger().error(f'a solve_ik answer could not be sent: {error}')

    def _take_call(self) -> bool:
        """Hand the oldest call waiting to the workers; return whether there was one."""
        call = self._calls.take()
        if call is not None:
            self._submit(*call)
        return call is not None

    def _submit(self, request, header):
        """Send one solve_ik request to the workers, whose answer is sent when it comes."""
        try:
            position, rotation = conversions.unpack_pose(request.target,
                                                         self._tracker.config.model,
                                                         request.use_orientation)
            seed = conversions.seed_positions(request.seed, self._names)
            budget = conversions.time_budget(request.timeout)
            solve = self._tracker.solve_request(position, rotation, seed, budget,
                                                request.use_orientation)
        except IKError as error:
            self._refuse_call(header, f'invalid request: {error}')
            return
        except Exception as error:          # the node's fault: answered, and logged
            self._log_fault('a solve_ik request could not be checked', error)
            self._refuse_call(header, 'the request could not be checked: '
                              f'{type(error).__name__}: {error}')
            return
        response = SolveIK.Response()
        response.solution.name = self._names
        self._solvers.submit(solve).add_done_callback(
            lambda future: self._deliver((response, header, future.result())))

    def _refuse_call(self, header, message: str):
        """Answer a solve_ik call that is not solved, saying why."""
        response = SolveIK.Response(message=message, position_error=math.nan,
                                    orientation_error=math.nan)
        response.solution.name = self._names
        self._calls.answer(response, header)

    def _answer(self, response, header, outcome):
        """Fill in a solve_ik response from its worker's outcome and send it."""
        response.success, response.message = outcome.success, outcome.message
        response.solution.header.stamp = self.get_clock().now().to_msg()
        response.solution.position = outcome.q.tolist()
        response.position_error = outcome.position_error
        response.orientation_error = outcome.orientation_error
        response.iterations = outcome.iterations
        self._calls.answer(response, header)

    def _report_health(self):
        """Publish the node's health on /diagnostics."""
        pool, paths = self._solvers, self._paths
        measured = self._tracker.measured
        report = self._health.report(
            time.monotonic(), (pool.alive + paths.alive, pool.size + 1),
            pool.replaced + paths.replaced, pool.served, paths.solving,
            None if self._feedback is None else math.nan if measured is None else
            self.get_clock().now().nanoseconds * 1e-9 - measured.received)
        self._diagnostics.publish(conversions.diagnostics(
            report, f'{self.get_fully_qualified_name()}: control loop and solvers',
            self.get_clock().now().to_msg()))

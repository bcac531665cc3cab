# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The follow_path action of ik_node: accept or reject, feedback, cancel, result.

Why a goal is followed before its acceptance is sent: doc/design.md, "follow_path: played
from the period after its acceptance".
"""

from dataclasses import dataclass
import threading
import time

from pa10_active_set_ik_interfaces.action import FollowPath
from rclpy.action import ActionServer, CancelResponse, GoalResponse

from .conversions import duration
from .path_bytes import path_fields
from .path_plan import PathOutcome
from .tracker import CycleReport, Goal, GoalTracker, Mode
from ..exceptions import IKError

FEEDBACK_PERIOD = 0.1       # s between two feedback messages of a running goal (10 Hz)


@dataclass
class Run:
    """One accepted goal: its action handle and the tracker goal that carries its plan."""

    handle: object
    goal: Goal
    canceled_at: int = -1       # control cycle of the cancel; -1: not canceled
    woken: bool = False         # the control loop has reported the end


class FollowPathServer:
    """The action server beside the node's topics; runs in the node's executor."""

    def __init__(self, node, tracker: GoalTracker, reject):
        self._node, self._tracker, self._reject = node, tracker, reject
        self._runs: dict[bytes, Run] = {}
        self._ended: dict[bytes, Run] = {}
        self._followed: Goal | None = None      # the goal the goal callback started last
        self._current: Run | None = None
        self._last: CycleReport | None = None    # the control loop's latest period
        self._cycles = 0
        self._closing = False
        self._wake = node.create_guard_condition(self._update)
        self._sent = threading.Event()
        self._after_sends = node.create_guard_condition(self._sent.set)
        # Runs only while a goal does: an executor wake costs the control loop's interpreter.
        self._timer = node.create_timer(FEEDBACK_PERIOD, self._update)
        self._timer.cancel()
        ActionServer(node, FollowPath, 'follow_path', self._finish,
                     goal_callback=self._on_goal, handle_accepted_callback=self._on_accepted,
                     cancel_callback=self._on_cancel)

    def close(self, timeout: float) -> None:
        """Send the results of the goals the node's stop ended; wait up to ``timeout`` s."""
        if not (self._runs or self._ended) or not self._node.context.ok():
            return
        self._closing = True        # a canceled goal's arm is no longer brought to rest
        self._wake.trigger()        # the executor sends them (_update), while it still runs
        deadline = time.monotonic() + timeout
        while (self._runs or self._ended) and time.monotonic() < deadline:
            time.sleep(0.005)
        # rclpy sends each result in a task of its own after _finish, and the executor runs
        # the tasks it has before it waits for a guard condition.
        self._after_sends.trigger()
        self._sent.wait(max(0.0, deadline - time.monotonic()))

    def cycled(self, report: CycleReport) -> None:
        """Take the period the control loop just ran (its thread): wake the executor at an end."""
        self._last, self._cycles = report, self._cycles + 1
        run = self._current
        if run is not None and not run.woken and run.goal.plan.outcome is not None:
            run.woken = True
            self._wake.trigger()

    def _on_goal(self, request) -> GoalResponse:
        # rclpy runs the goal callback, the response and the accepted callback in one go, so
        # one slot suffices; if the client vanished before the response, the path plays on as
        # a target_path would, and the slot is reused by the next goal.
        try:
            targets, rotations = self._node.path_targets(path_fields(request.path))
            self._followed = self._node.start_path(
                targets, rotations, len(request.path.poses), request.use_orientation)
        except IKError as error:
            self._reject('follow_path', str(error))
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _on_accepted(self, handle) -> None:
        run, self._followed = Run(handle, self._followed), None
        self._runs[bytes(handle.goal_id.uuid)] = self._current = run
        if self._timer.is_canceled():
            self._timer.reset()
        self._update()       # a path short enough to have ended already gets its result

    def _on_cancel(self, handle) -> CancelResponse:
        run = self._runs.get(bytes(handle.goal_id.uuid))
        if run is None or not self._tracker.cancel(run.goal):
            return CancelResponse.REJECT
        run.canceled_at = self._cycles
        return CancelResponse.ACCEPT

    def _update(self) -> None:
        """Publish the running goal's feedback; send the results of the goals that ended."""
        for uuid, run in list(self._runs.items()):
            plan = run.goal.plan
            if plan.outcome is None:
                self._feedback(run)
            elif plan.outcome != PathOutcome.CANCELED or self._closing or self._braked(run):
                self._ended[uuid] = run        # before it leaves _runs: close() reads both
                del self._runs[uuid]
                if run is self._current:
                    self._current = None
                run.handle.execute()      # rclpy calls _finish for the result
        if not self._runs:
            self._timer.cancel()

    def _braked(self, run: Run) -> bool:
        """Return whether the canceled ``run`` is over: the arm at rest, or on a newer goal."""
        if self._tracker.goal.mode != Mode.IDLE:
            return True
        last = self._last
        return self._cycles > run.canceled_at and last is not None and not last.velocity.any()

    def _feedback(self, run: Run) -> None:
        """Publish the sample played last; none before the first is played."""
        plan = run.goal.plan
        sample = plan.last
        if sample is None:
            return
        run.handle.publish_feedback(FollowPath.Feedback(
            sample=sample.index, samples=plan.length, solved=plan.solved,
            time_from_start=duration((sample.index + 1) * plan.period),
            position_error=float(sample.position_error),
            orientation_error=float(sample.orientation_error),
            velocity_limited=sample.velocity_limited, position_limited=sample.position_limited))

    def _finish(self, handle) -> FollowPath.Result:
        """Execute callback: the path has ended; set the goal's state and return its result."""
        run = self._ended.pop(bytes(handle.goal_id.uuid))
        plan = run.goal.plan
        summary = plan.summary()
        outcome = plan.outcome
        message = plan.reason or outcome.name.lower()
        if plan.catch_ups:
            message += f'; playback waited for the solver in {plan.catch_ups} periods'
        result = FollowPath.Result(
            outcome=int(outcome), message=message, samples_played=summary.played,
            samples=plan.length, max_position_error=summary.max_position_error,
            rms_position_error=summary.rms_position_error,
            max_orientation_error=summary.max_orientation_error,
            rms_orientation_error=summary.rms_orientation_error,
            periods_out_of_tolerance=summary.out_of_tolerance)
        if outcome == PathOutcome.SUCCEEDED:
            handle.succeed()
        elif outcome == PathOutcome.CANCELED:
            handle.canceled()
        else:
            handle.abort()
        self._node.get_logger().info(
            f'follow_path {outcome.name.lower()}: {message}; {summary.played} of {plan.length} '
            f'samples, max error {summary.max_position_error:.3g} m, solver lead at least '
            f'{plan.min_lead} samples')
        return result

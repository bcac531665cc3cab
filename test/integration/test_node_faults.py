# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Faults inside ik_node: a control cycle that raises is survived; a thread that dies stops it.

ik_node's main() runs in this process (its real threads, rclpy and DDS), so that a fault can be
put into the solver or the node's code; a client in a context of its own talks to it.
"""

import math
import os
import signal
import threading
import time

from builtin_interfaces.msg import Duration
from fake_arm import FakeArm
from geometry_msgs.msg import Point
import node_harness
from node_harness import assert_stream_within_limits, packaged_model, packaged_parameters, \
    PARAMS_FILE, point, pose, stream_until_reached, wait_until
import numpy as np
from pa10_active_set_ik import ActiveSetIK
from pa10_active_set_ik.ros import conversions, main as ik_main
from pa10_active_set_ik.ros.node import IKNode
from pa10_active_set_ik.ros.tracker import GoalTracker
from pa10_active_set_ik_interfaces.msg import IKStatus
from pa10_active_set_ik_interfaces.srv import SolveIK
import pytest
from sensor_msgs.msg import JointState

MODEL = packaged_model()
PARAMETERS = packaged_parameters()
PERIOD = 1.0 / PARAMETERS['control_rate']
TARGET = np.array([0.45, 0.15, 0.75])
FAULT_TIMEOUT = 20.0      # s a scenario waits for an injected fault to stop the node


@pytest.fixture
def run_node(monkeypatch):
    """Return run(scenario): main() here, scenario(client) beside it; main's exit code."""
    saved = {signum: signal.getsignal(signum) for signum in (signal.SIGINT, signal.SIGTERM)}
    failures = []

    def run(scenario, stop: bool = True, command_interface: str | None = None) -> int:
        """Run ``scenario``; with ``command_interface``, its client is a fake arm so driven."""
        arguments = ['ik_node', '--ros-args', '--params-file', str(PARAMS_FILE)]
        if command_interface is not None:
            arguments += ['-p', 'feedback:=true', '-p', f'command_interface:={command_interface}']

        def beside():
            if command_interface is None:
                client = node_harness.Client('fault_client')
                client.joint_states = client.subscribe(JointState, 'joint_states')
            else:
                client = FakeArm(PARAMETERS['joint_names'], PARAMETERS['initial_positions'],
                                 command_interface)
            client.status = client.subscribe(IKStatus, 'ik_status')
            client.points = client.publisher(Point, 'target_point')
            try:
                client.status.wait_for(timeout=node_harness.STARTUP_TIMEOUT)
                client.wait_for_subscriber(client.points)
                scenario(client)
            except BaseException as error:      # reported by the test, not by the thread
                failures.append(error)
            finally:
                client.close()
                if stop:
                    os.kill(os.getpid(), signal.SIGINT)
        thread = threading.Thread(target=beside)
        thread.start()
        code = ik_main.main(arguments)
        thread.join(60.0)
        if failures:
            raise failures[0]
        return code

    yield run
    for signum, handler in saved.items():
        signal.signal(signum, handler)


def test_a_cycle_that_raises_brakes_drops_its_goal_and_the_loop_goes_on(
        run_node, monkeypatch, capfd):
    step_period = ActiveSetIK.step_period
    calls = []

    def failing_once(self, *args, **kwargs):
        calls.append(1)
        if len(calls) == 40:         # moving towards the first target by then
            raise FloatingPointError('injected fault')
        return step_period(self, *args, **kwargs)
    monkeypatch.setattr(ActiveSetIK, 'step_period', failing_once)

    def scenario(client):
        client.points.publish(point(TARGET))
        failed = client.status.wait_for(
            lambda s: s.message.startswith('control cycle failed (FloatingPointError: '
                                           'injected fault); the point goal is dropped'))
        assert failed.mode == IKStatus.MODE_IDLE
        # It keeps streaming, brakes to rest, and follows the next goal.
        client.joint_states.wait_for(lambda s: not np.any(s.velocity))
        stream_until_reached(client, MODEL, TARGET + [0.0, 0.05, 0.0],
                             PARAMETERS['position_tolerance'])
        gaps = assert_stream_within_limits(MODEL, client.joint_states.messages(), PERIOD)
        assert gaps <= 5
    assert run_node(scenario) == 0
    log = capfd.readouterr().err
    assert log.count('Traceback') == 1 and 'FloatingPointError: injected fault' in log
    assert 'FATAL' not in log


def test_targets_are_followed_while_the_executor_is_stuck(run_node, monkeypatch, capfd):
    """The loop takes the streamed targets itself; a refused one is logged once it is free."""
    stuck, free = threading.Event(), threading.Event()

    def stuck_once(self):
        stuck.set()
        free.wait(FAULT_TIMEOUT)
    monkeypatch.setattr(IKNode, '_report_health', stuck_once)      # an executor timer's

    def scenario(client):
        wait_until(stuck.is_set, FAULT_TIMEOUT, 'the executor stuck')

        def published_until(target, condition):      # best effort: one may be lost
            def sent():
                client.points.publish(point(target))
                return condition(client.status.last())
            wait_until(sent, 2.0, f'ik_status after {target}')
        try:
            published_until(TARGET, lambda s: s.mode == IKStatus.MODE_POINT and any(
                np.any(m.velocity) for m in client.joint_states.messages()[-3:]))
            published_until([math.nan, 0.0, 0.0], lambda s: 'target_point rejected' in s.message)
            assert client.status.last().mode == IKStatus.MODE_POINT       # the goal kept
        finally:
            free.set()
        time.sleep(0.5)          # the executor's timer logs the refusal
    assert run_node(scenario) == 0
    log = capfd.readouterr().err
    assert 'target_point rejected: target position must be finite' in log


def test_solve_ik_is_answered_while_the_executor_is_stuck(run_node, monkeypatch):
    """The loop takes the calls itself and sends their answers."""
    stuck, free = threading.Event(), threading.Event()

    def stuck_once(self):
        stuck.set()
        free.wait(FAULT_TIMEOUT)
    monkeypatch.setattr(IKNode, '_report_health', stuck_once)
    target = TARGET + np.array([0.0, -0.05, 0.05])
    answers = []

    def scenario(client):
        wait_until(stuck.is_set, FAULT_TIMEOUT, 'the executor stuck')
        try:
            request = SolveIK.Request(target=pose(target), timeout=Duration(sec=1))
            answers.append(client.call(SolveIK, 'solve_ik', request))
            answers.append(client.call(SolveIK, 'solve_ik', SolveIK.Request(
                target=pose([math.nan, 0.0, 1.0]))))
            assert not free.is_set()          # both answered while the executor was stuck
        finally:
            free.set()
    assert run_node(scenario) == 0
    solved, refused = answers
    assert solved.success, solved.message
    q = np.array(solved.solution.position)
    assert np.linalg.norm(MODEL.position(q) - target) <= solved.position_error + 1e-12 <= 1e-4
    assert MODEL.within_limits(q)
    assert not refused.success and 'finite' in refused.message


def test_a_call_sent_while_the_node_stops_is_answered_that_it_stops(run_node, monkeypatch):
    """The loop no longer takes calls once halted: the stop answers those left waiting."""
    halted, halt = threading.Event(), IKNode._halt

    def halting(self):
        halt(self)
        halted.set()
    monkeypatch.setattr(IKNode, '_halt', halting)
    answers = []

    def scenario(client):
        assert client.set_parameters('pa10_ik', {'max_iterations': 1_000_000}).successful
        solver = client.node.create_client(SolveIK, 'solve_ik')
        assert solver.wait_for_service(10.0)
        busy = solver.call_async(SolveIK.Request(target=pose([3.0, 3.0, 3.0]),
                                                 timeout=Duration(sec=20)))
        time.sleep(0.5)            # its worker searches: the stop waits for it to exit
        os.kill(os.getpid(), signal.SIGINT)
        wait_until(halted.is_set, FAULT_TIMEOUT, 'the loop halted')
        late = solver.call_async(SolveIK.Request(target=pose(TARGET)))
        wait_until(lambda: busy.done() and late.done(), 5.0, 'both answers')
        answers.extend([busy.result(), late.result()])
    assert run_node(scenario, stop=False) == 0
    assert [answer.message for answer in answers] == ['the node is stopping'] * 2
    assert not any(answer.success for answer in answers)


def test_a_call_whose_check_fails_unexpectedly_is_answered_and_logged(run_node, monkeypatch,
                                                                      capfd):
    solve_request, raised = GoalTracker.solve_request, []

    def failing_once(self, *args):
        if not raised:
            raised.append(1)
            raise RuntimeError('injected check fault')
        return solve_request(self, *args)
    monkeypatch.setattr(GoalTracker, 'solve_request', failing_once)
    answers = []

    def scenario(client):
        for _ in range(2):
            answers.append(client.call(SolveIK, 'solve_ik', SolveIK.Request(
                target=pose(TARGET), timeout=Duration(sec=1))))
    assert run_node(scenario) == 0
    failed, solved = answers
    assert not failed.success and failed.message == (
        'the request could not be checked: RuntimeError: injected check fault')
    assert solved.success, solved.message
    log = capfd.readouterr().err
    assert 'a solve_ik request could not be checked' in log
    assert log.count('RuntimeError: injected check fault') == 1        # its traceback


def test_a_control_thread_that_dies_stops_the_node_with_a_fatal_line_and_code_1(
        run_node, monkeypatch, capfd):
    joint_state = conversions.joint_state
    published, armed = [], threading.Event()

    def failing(*args):
        if armed.is_set():          # once the client has seen the node: discovery takes a while
            published.append(1)
            if len(published) > 30:
                raise RuntimeError('injected publishing fault')
        return joint_state(*args)
    monkeypatch.setattr(conversions, 'joint_state', failing)

    def scenario(client):
        armed.set()
        wait_until(lambda: len(published) > 30)
    assert run_node(scenario, stop=False) == 1
    log = capfd.readouterr().err
    assert '[FATAL]' in log and "thread 'control' ended on an exception; ik_node stops" in log
    assert 'RuntimeError: injected publishing fault' in log


def test_a_node_that_fails_leaves_a_velocity_controller_at_rest(run_node, monkeypatch, capfd):
    """A velocity controller holds its last command (no timeout): the last one is zero."""
    command = conversions.command
    fault = threading.Event()

    def failing(*args):
        if fault.is_set():
            raise RuntimeError('injected publishing fault')
        return command(*args)
    monkeypatch.setattr(conversions, 'command', failing)
    moving = []

    def scenario(arm):
        def fast():
            arm.points.publish(point(TARGET))
            return bool(arm.commands) and np.abs(arm.commands[-1][0].data).max() > 0.3
        wait_until(fast, FAULT_TIMEOUT, 'a velocity command over 0.3 rad/s')
        moving.append(np.array(arm.commands[-1][0].data))
        fault.set()
        wait_until(lambda: not arm.points.get_subscription_count(), FAULT_TIMEOUT,
                   'ik_node gone')
        moving.append(np.array(arm.commands[-1][0].data))
    assert run_node(scenario, stop=False, command_interface='velocity') == 1
    assert np.any(moving[0]) and not np.any(moving[-1]), moving[-1]
    log = capfd.readouterr().err
    assert "thread 'control' ended on an exception; ik_node stops" in log
    assert 'the final command could not be sent' not in log


def test_an_executor_thread_that_dies_stops_the_node_with_a_fatal_line_and_code_1(
        run_node, monkeypatch, capfd):
    def broken(self):
        raise RuntimeError('injected callback fault')
    monkeypatch.setattr(IKNode, '_report_health', broken)      # an executor timer's

    def wait_until_the_node_is_gone(client):
        # A node that never fails is stopped, and its exit code 0 fails the test.
        deadline = time.monotonic() + FAULT_TIMEOUT
        while client.points.get_subscription_count() and time.monotonic() < deadline:
            time.sleep(0.05)
        if client.points.get_subscription_count():
            os.kill(os.getpid(), signal.SIGINT)
    assert run_node(wait_until_the_node_is_gone, stop=False) == 1
    log = capfd.readouterr().err
    assert '[FATAL]' in log and 'the executor thread ended on an exception; ik_node stops' in log
    assert 'RuntimeError: injected callback fault' in log

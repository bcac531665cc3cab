# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""ik_node's solver workers: the executor never waits, changes reach them, faults are survived."""

import os
import signal
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Path as PathMsg
import node_harness
from node_harness import assert_stream_within_limits, IKNodeProcess, packaged_model, \
    packaged_parameters, point, pose, result_of, wait_until, write_parameters
import numpy as np
from pa10_active_set_ik_interfaces.msg import IKStatus
from pa10_active_set_ik_interfaces.srv import SolveIK
from processes import alive, children, stat
import pytest
from rclpy.qos import QoSProfile

MODEL = packaged_model()
PARAMETERS = packaged_parameters()
PERIOD = 1.0 / PARAMETERS['control_rate']
HOME = np.array(PARAMETERS['initial_positions'])
TARGET = np.array([0.45, 0.15, 0.75])


@pytest.fixture(scope='module')
def node(tmp_path_factory):
    """One ik_node whose searches run their whole budget (max_iterations 10^6), and a client."""
    directory = tmp_path_factory.mktemp('workers')
    parameters = {**PARAMETERS, 'max_iterations': 1_000_000}
    process = IKNodeProcess(directory / 'ik_node.log',
                            params_file=write_parameters(directory / 'p.yaml', parameters))
    client = node_harness.ik_client(process)
    client.solver = client.node.create_client(SolveIK, 'solve_ik',
                                              qos_profile=QoSProfile(depth=1000))
    client.diagnostics = client.subscribe(DiagnosticArray, '/diagnostics')
    assert client.solver.wait_for_service(10.0)
    wait_until(lambda: len(children(process.process.pid)) == 2, 30.0, 'two workers')
    yield process, client
    client.close()
    process.stop()


def solve(client, target, seconds: float = 0.05):
    request = SolveIK.Request()
    request.target = pose(target)
    request.timeout.sec, request.timeout.nanosec = int(seconds), int(seconds % 1 * 1e9)
    return client.solver.call_async(request)


def test_a_target_is_followed_from_the_next_period_while_a_long_solve_runs(node):
    process, client = node
    node_harness.stream_until_reached(client, MODEL, MODEL.position(HOME), 1e-3)
    long = solve(client, [3.0, 3.0, 3.0], seconds=3.0)        # unreachable: the whole budget
    time.sleep(0.2)
    client.joint_states.clear()
    sent = time.monotonic()
    client.points.publish(point(TARGET))
    moving = client.joint_states.wait_for(lambda s: np.any(s.velocity), timeout=2.0)
    assert time.monotonic() - sent < 5 * PERIOD + 0.1, 'the target waited for the search'
    assert moving is not None and not long.done()
    assert not result_of(long).success


def test_a_parameter_change_reaches_the_workers_before_the_next_call(node):
    process, client = node
    node_harness.stream_until_reached(client, MODEL, MODEL.position(HOME), 1e-3)
    limit = {'joint_limits.joint1.has_position_limits': True,
             'joint_limits.joint1.min_position': -0.1, 'joint_limits.joint1.max_position': 0.1}
    assert client.set_parameters('/pa10_ik', limit).successful
    turned = MODEL.position(HOME + np.array([1.0, 0, 0, 0, 0, 0, 0]))
    answers = [result_of(solve(client, turned)) for _ in range(4)]     # each worker, in turn
    assert all(abs(answer.solution.position[0]) <= 0.1 + 1e-12 for answer in answers)
    assert client.set_parameters('/pa10_ik', {
        'joint_limits.joint1.has_position_limits': False}).successful


def test_a_killed_worker_fails_its_call_at_once_and_the_next_call_succeeds(node):
    process, client = node
    before = client.status.last().overruns
    client.joint_states.clear()
    workers = children(process.process.pid)
    client.diagnostics.clear()
    long = solve(client, [3.0, 3.0, 3.0], seconds=20.0)
    time.sleep(0.5)
    for pid in workers:            # whichever took it, and the path worker
        os.kill(pid, signal.SIGKILL)
    killed = time.monotonic()
    answer = result_of(long, 5.0)
    assert time.monotonic() - killed < 1.0
    assert not answer.success and answer.message.startswith('the solver worker died')
    assert result_of(solve(client, TARGET), 30.0).success
    wait_until(lambda: len(children(process.process.pid)) == 2, 30.0, 'replacements')
    wait_until(lambda: any(d.status[0].level == DiagnosticStatus.WARN
                           and 'died and were replaced' in d.status[0].message
                           for d in client.diagnostics.messages()), 5.0, 'the warning')
    assert client.status.last().overruns - before <= 2        # the loop ran on
    assert_stream_within_limits(MODEL, client.joint_states.messages(), PERIOD)


def test_a_path_whose_solver_dies_is_aborted_and_the_arm_brakes_within_its_limits(node):
    process, client = node
    node_harness.stream_until_reached(client, MODEL, MODEL.position(HOME), 1e-3)
    client.joint_states.clear()
    line = PathMsg(poses=[pose(MODEL.position(HOME) + s * np.array([0.0, 0.3, 0.0]))
                          for s in np.linspace(0, 1, 60000)])       # 10 min of samples
    client.paths.publish(line)
    client.status.wait_for(lambda s: s.mode == IKStatus.MODE_PATH and s.path_index > 20)
    for pid in children(process.process.pid):       # the path's worker among them
        os.kill(pid, signal.SIGKILL)
    aborted = client.status.wait_for(
        lambda s: s.message.startswith('path stopped: the solver failed'), timeout=5.0)
    assert 'the path solver died' in aborted.message
    client.joint_states.wait_for(lambda s: not np.any(s.velocity), timeout=5.0)
    assert_stream_within_limits(MODEL, client.joint_states.messages(), PERIOD)
    wait_until(lambda: len(children(process.process.pid)) == 2, 30.0, 'replacements')


def test_diagnostics_say_how_the_loop_and_the_workers_are(node):
    process, client = node
    report = client.diagnostics.wait_for(
        lambda d: d.status[0].level == DiagnosticStatus.OK, timeout=10.0)
    status = report.status[0]
    values = {pair.key: pair.value for pair in status.values}
    assert status.name.endswith('pa10_ik: control loop and solvers')
    assert status.message.startswith('control loop at')
    assert 0.8 / PERIOD <= float(values['rate (Hz)']) <= 1.05 / PERIOD
    assert values['workers alive'] == values['workers'] == '2'
    for key in ('lateness p50 (ms)', 'lateness p99 (ms)', 'lateness max (ms)',
                'compute p99 (ms)', 'skipped periods', 'solve_ik calls served',
                'paths being solved'):
        assert key in values
    assert 'measured state age (s)' not in values          # no feedback, no measured state


def test_the_loop_runs_on_while_the_fork_server_and_the_workers_are_replaced(node):
    """The loop hands the calls over: a replacement being started must not hold it up."""
    process, client = node
    result_of(solve(client, TARGET), 30.0)
    before = client.status.last().overruns
    workers = children(process.process.pid)
    server = int(stat(workers[0])[1])
    for pid in [server, *workers]:
        os.kill(pid, signal.SIGKILL)
    calls, end = [], time.monotonic() + 2.0
    while time.monotonic() < end:       # 200 calls a second while they are replaced
        calls.append(solve(client, TARGET))
        time.sleep(0.005)
    answers = [result_of(call, 30.0) for call in calls]
    assert all(answer.success or answer.message.startswith((
        'the solver worker died', 'no solver worker could be started'))   # the server's restart
        for answer in answers)
    assert answers[-1].success
    assert client.status.last().overruns - before <= 5    # the loop ran on (it waited 30)
    # The path worker may not be back: a start the old server refused waits for the next path.


def test_no_worker_outlives_a_node_killed_with_sigkill(tmp_path):
    process = IKNodeProcess(tmp_path / 'ik_node.log')
    try:
        wait_until(lambda: len(children(process.process.pid)) == 2, 30.0, 'two workers')
        workers = children(process.process.pid)
    finally:
        process.stop()           # SIGKILL
    deadline = time.monotonic() + 2.0
    while time.monotonic() < deadline and any(alive(pid) for pid in workers):
        time.sleep(0.05)
    assert not any(alive(pid) for pid in workers)

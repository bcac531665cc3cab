# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
SIGINT and SIGTERM stop ik_node with exit 0 and no traceback, whatever it is doing.

Each test starts its own ik_node and signals it at one moment: idle, streaming, while a large
path is received, solved or played, while a long solve_ik computes, with SIGINT inherited as
ignored (as for ``ik_node &`` in a script), and with a second signal on the first. The bound
on the exit is ros2 launch's: it sends SIGKILL 5 s after SIGTERM (the latency itself is a
figure of benchmarks/service_bench.py, not a test).
"""

import os
import signal
import threading
import time

from action_msgs.msg import GoalStatus
from node_harness import ik_client, IKNodeProcess, line_path, packaged_parameters, point, \
    pose, result_of, SpunActionClient, wait_until, write_parameters
import numpy as np
from pa10_active_set_ik_interfaces.action import FollowPath
from pa10_active_set_ik_interfaces.msg import IKStatus
from pa10_active_set_ik_interfaces.srv import SolveIK
from processes import children, cpu_time
import pytest

LAUNCH_SIGKILL_AFTER = 5.0      # s; ros2 launch's sigterm_timeout
HOME = np.array([0.0, 0.5, 0.0, 1.2, 0.0, 0.5, 0.0])
WORKERS = packaged_parameters()['solver_workers'] + 1     # and the paths' worker
SEARCHING = 0.2                 # s of CPU time a solver worker spends only on a search


def start(tmp_path, ignore_sigint=False, new_session=False, **changes):
    """Start ik_node (packaged parameters with ``changes``) and connect a client to it."""
    parameters = {**packaged_parameters(), **changes}
    process = IKNodeProcess(tmp_path / 'ik_node.log',
                            params_file=write_parameters(tmp_path / 'p.yaml', parameters),
                            ignore_sigint=ignore_sigint, new_session=new_session)
    return process, ik_client(process)


def assert_clean_stop(process, *signals, gap: float = 0.05):
    """Send ``signals`` ``gap`` s apart; then exit 0 within LAUNCH_SIGKILL_AFTER, no traceback."""
    for k, signum in enumerate(signals):
        if k:
            time.sleep(gap)
        process.process.send_signal(signum)
    try:
        code = process.process.wait(LAUNCH_SIGKILL_AFTER)
    except Exception:
        process.stop()
        raise AssertionError(f'still running {LAUNCH_SIGKILL_AFTER} s after {signals}:\n'
                             f'{process.output()}')
    output = process.output()
    assert code == 0 and 'Traceback' not in output and 'Error' not in output, \
        f'exit {code}:\n{output}'


@pytest.fixture
def stopped(tmp_path):
    """Yield a list to which a test adds (process, client) pairs; close and kill them after."""
    started = []
    yield started
    for process, client in started:
        client.close()
        process.stop()


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM])
def test_idle(tmp_path, stopped, signum):
    process, client = start(tmp_path)
    stopped.append((process, client))
    assert_clean_stop(process, signum)


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM])
def test_streaming(tmp_path, stopped, signum):
    process, client = start(tmp_path)
    stopped.append((process, client))
    for k in range(20):
        client.points.publish(point([0.4, 0.2 + 0.01 * k, 0.6]))
        time.sleep(0.01)
    client.status.wait_for(lambda s: s.mode == IKStatus.MODE_POINT)
    running = threading.Event()

    def stream():
        while not running.is_set():
            client.points.publish(point([0.4, -0.2, 0.6]))
            time.sleep(0.005)

    streamer = threading.Thread(target=stream)
    streamer.start()
    try:
        assert_clean_stop(process, signum)
    finally:
        running.set()
        streamer.join()


@pytest.mark.parametrize('signum, delay', [
    (signal.SIGINT, 0.1), (signal.SIGTERM, 0.3), (signal.SIGINT, 0.6)])
def test_while_a_large_path_is_received(tmp_path, stopped, signum, delay):
    process, client = start(tmp_path)
    stopped.append((process, client))
    path = line_path(50_000)
    client.paths.publish(path)
    time.sleep(delay)        # the node deserialises, unpacks and resamples it meanwhile
    assert_clean_stop(process, signum)


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM])
def test_while_a_path_is_solved(tmp_path, stopped, signum):
    process, client = start(tmp_path, method='paper')
    stopped.append((process, client))
    client.paths.publish(line_path(20_000))
    client.status.wait_for(lambda s: s.mode == IKStatus.MODE_PATH, timeout=20.0)
    assert not client.trajectories.messages()        # still being solved
    assert_clean_stop(process, signum)


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM])
def test_while_a_path_is_played(tmp_path, stopped, signum):
    process, client = start(tmp_path)
    stopped.append((process, client))
    client.paths.publish(line_path(500))
    client.trajectories.wait_for(timeout=30.0)
    client.status.wait_for(lambda s: s.mode == IKStatus.MODE_PATH and s.path_index > 10)
    assert_clean_stop(process, signum)


@pytest.mark.parametrize('signum, canceled', [(signal.SIGINT, False), (signal.SIGTERM, False),
                                              (signal.SIGTERM, True)])
def test_a_follow_path_goal_being_played_gets_its_result(tmp_path, stopped, signum, canceled):
    """Aborted with the reason; one canceled and still braking: canceled."""
    process, client = start(tmp_path)
    stopped.append((process, client))
    action = SpunActionClient(client, FollowPath, 'follow_path')
    try:
        assert action.wait_for_server(10.0)
        handle = result_of(action.send_goal_async(FollowPath.Goal(path=line_path(2000))))
        assert handle.accepted
        result = handle.get_result_async()
        client.status.wait_for(lambda s: s.mode == IKStatus.MODE_PATH and s.path_index > 10)
        if canceled:
            result_of(handle.cancel_goal_async())
        assert_clean_stop(process, signum)
        answer = result_of(result, timeout=1.0)
        if canceled:
            assert answer.status == GoalStatus.STATUS_CANCELED
        else:
            assert answer.status == GoalStatus.STATUS_ABORTED
            assert answer.result.outcome == FollowPath.Result.ABORTED
            # (a loaded machine adds how long the playback waited for the solver)
            assert answer.result.message.split('; ')[0] == 'the node is stopping'
        assert 0 < answer.result.samples_played < answer.result.samples
    finally:
        action.destroy()


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM])
def test_goals_sent_while_the_node_stops_each_get_a_result_or_a_rejection(
        tmp_path, stopped, signum):
    """A client sending goals back to back (a behaviour tree retrying) at the signal."""
    process, client = start(tmp_path)
    stopped.append((process, client))
    action = SpunActionClient(client, FollowPath, 'follow_path')
    accepted, sending = [], threading.Event()

    def send_goals():
        while sending.is_set():
            sent = action.send_goal_async(FollowPath.Goal(path=line_path(200)))
            deadline = time.monotonic() + 1.0
            while not sent.done() and time.monotonic() < deadline:
                time.sleep(0.001)
            if sent.done() and sent.result().accepted:
                accepted.append(sent.result().get_result_async())
    try:
        assert action.wait_for_server(10.0)
        sending.set()
        sender = threading.Thread(target=send_goals, daemon=True)
        sender.start()
        wait_until(lambda: len(accepted) >= 20, timeout=30.0, what='20 goals accepted')
        assert_clean_stop(process, signum)
        sending.clear()
        sender.join(5.0)
        wait_until(lambda: all(result.done() for result in accepted), timeout=3.0,
                   what='a result for every accepted goal')
    finally:
        sending.clear()
        action.destroy()


def long_solve(process, client):
    """
    Start a solve_ik call that would compute for 30 s (unreachable, 10^6 iterations).

    Return it once a solver worker computes it: one of them has spent SEARCHING s of CPU
    time since the call was sent (an idle worker spends none).
    """
    wait_until(lambda: len(children(process.process.pid)) == WORKERS, what='the workers')
    workers = children(process.process.pid)
    before = [cpu_time(pid) for pid in workers]
    request = SolveIK.Request()
    request.target = pose([3.0, 3.0, 3.0])
    request.timeout.sec = 30
    service = client.node.create_client(SolveIK, 'solve_ik')
    assert service.wait_for_service(10.0)
    future = service.call_async(request)
    wait_until(lambda: any(cpu_time(pid) - spent >= SEARCHING
                           for pid, spent in zip(workers, before)), what='a worker computing')
    assert not future.done()
    return future


@pytest.mark.parametrize('signals', [
    (signal.SIGINT,), (signal.SIGTERM,), (signal.SIGINT, signal.SIGINT),
    (signal.SIGTERM, signal.SIGINT)])
def test_while_solve_ik_computes_the_solve_is_interrupted(tmp_path, stopped, signals):
    process, client = start(tmp_path, max_iterations=1_000_000)
    stopped.append((process, client))
    future = long_solve(process, client)
    assert_clean_stop(process, *signals)       # its worker stopped with it, at once
    if future.done():        # answered before the node left the graph
        assert not future.result().success
        assert future.result().message == 'the node is stopping'


@pytest.mark.parametrize('gap', [0.0, 0.2])
def test_a_second_signal_at_any_moment_of_the_stop(tmp_path, stopped, gap):
    process, client = start(tmp_path)
    stopped.append((process, client))
    client.paths.publish(line_path(5_000))
    assert_clean_stop(process, signal.SIGTERM, signal.SIGINT, gap=gap)


@pytest.mark.parametrize('signum', [signal.SIGTERM, signal.SIGINT])
def test_the_whole_process_group_signalled_at_once(tmp_path, stopped, signum):
    """The node, its fork server and workers at once: systemd's stop, `timeout`, a terminal."""
    process, client = start(tmp_path, new_session=True, max_iterations=1_000_000)
    stopped.append((process, client))
    long_solve(process, client)        # one worker busy; the others and the path worker idle
    os.killpg(process.process.pid, signum)
    assert_clean_stop(process)


def test_sigint_inherited_as_ignored(tmp_path, stopped):
    # A background job of a non-interactive shell (`ik_node &`) starts with SIGINT ignored;
    # ros2 launch still stops it with SIGINT.
    process, client = start(tmp_path, ignore_sigint=True)
    stopped.append((process, client))
    ignored = open(f'/proc/{process.process.pid}/status').read()
    assert 'SigIgn' in ignored
    assert_clean_stop(process, signal.SIGINT)

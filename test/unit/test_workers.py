# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The solver workers without ROS: real worker processes, answers against in-process ones."""

import os
import resource
import select
import signal
import subprocess
import sys
import threading
import time

import numpy as np
from pa10_active_set_ik.ik.model import packaged_urdf
from pa10_active_set_ik.ik.results import PERIOD_FIELDS
from pa10_active_set_ik.ros.answers import answer, SolveRequest
from pa10_active_set_ik.ros.files import load_config, load_values
from pa10_active_set_ik.ros.path_plan import PathJob, PathOutcome, PathPlan
from pa10_active_set_ik.ros.workers import (close_all, MAX_LEAD, PathWorker, readable,
                                            ServicePool, START_TRIES)
from processes import alive
import pytest

CONFIG = load_config()
MODEL = CONFIG.model
HOME = CONFIG.initial_positions
REACHABLE = MODEL.position(HOME + np.array([0.3, -0.2, 0.2, 0.3, 0.1, -0.2, 0.0]))
FAR = np.array([3.0, 3.0, 3.0])


def node_values(**changes) -> dict:
    """Return the parameter values ik_node would run with: the packaged file's, ``changes``."""
    return load_values(overrides=changes)


def request(target, budget: float = 0.05) -> SolveRequest:
    return SolveRequest(np.asarray(target, float), None, HOME, budget)


def read_pool(values: dict, count: int) -> ServicePool:
    """Return a pool whose workers a thread reads until it is closed, as the control loop does."""
    pool = ServicePool(values, count)

    def read():
        while not pool._closed:
            pool.read(0.01)
    threading.Thread(target=read, name='pool reader', daemon=True).start()
    return pool


@pytest.fixture
def pool():
    pool = read_pool(node_values(), 2)
    yield pool
    close_all([pool])


def test_answers_and_exits_are_taken_by_the_thread_that_reads_the_pool():
    """The node's control loop: no thread of the pool's reads, so none takes the GIL for it."""
    pool = ServicePool(node_values(), 1)
    try:
        future = pool.submit(request(REACHABLE))
        readers = []
        future.add_done_callback(lambda _: readers.append(threading.get_ident()))
        time.sleep(1.0)                 # solved meanwhile, but not read
        assert not future.done()
        deadline = time.monotonic() + 60.0
        while not future.done() and time.monotonic() < deadline:
            pool.read(0.05)
        assert future.result(0).success and readers == [threading.get_ident()]
        killed = pool._workers[0]
        os.kill(killed.process.pid, signal.SIGKILL)
        time.sleep(0.5)
        assert pool._workers == [killed]        # its exit not read yet
        pool.read(1.0)
        assert killed not in pool._workers      # read: a replacement is being started
        deadline = time.monotonic() + 10.0
        while pool.replaced != 1 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert pool.replaced == 1
        future = pool.submit(request(REACHABLE))
        while not future.done() and time.monotonic() < deadline + 50.0:
            pool.read(0.05)
        assert future.result(0).success
    finally:
        close_all([pool])


def test_readable_descriptors_are_found_past_fd_setsize_as_below_it():
    """select(2) refuses descriptors from 1024 on: poll(2) takes them, with the same answer."""
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    if hard != resource.RLIM_INFINITY and hard < 2048:
        pytest.skip(f'no descriptor past 1024 allowed here (hard limit {hard})')
    resource.setrlimit(resource.RLIMIT_NOFILE, (max(soft, 2048), hard))
    low, write = os.pipe()
    high = os.dup2(low, 1500)
    try:
        with pytest.raises(ValueError):         # so readable() polls
            select.select([high], [], [], 0.0)
        for fds in [(low,), (high,), (low, high)]:
            assert readable(fds, 0.0) == []
        os.write(write, b'x')
        for fds in [(low,), (high,), (low, high)]:
            assert readable(fds, 0.01) == list(fds)
        os.close(write)         # a closed pipe reads (its end): ready too
        os.read(low, 1)
        assert readable((low, high), 0.0) == [low, high]
    finally:
        for fd in (low, high):
            os.close(fd)
        resource.setrlimit(resource.RLIMIT_NOFILE, (soft, hard))


def test_workers_answer_as_the_node_would_and_two_at_once(pool):
    expected = answer(CONFIG, CONFIG.make_solver(), request(REACHABLE))
    futures = [pool.submit(request(REACHABLE)) for _ in range(4)]
    outcomes = [future.result(60.0) for future in futures]
    for outcome in outcomes:
        assert outcome.success and outcome.message == expected.message
        np.testing.assert_array_equal(outcome.q, expected.q)
    assert pool.served == 4 and pool.alive == 2


def test_a_parameter_change_reaches_every_worker_before_the_next_request(pool):
    pool.submit(request(REACHABLE)).result(60.0)            # both started
    narrow = node_values(**{'joint_limits.joint1.has_position_limits': True,
                            'joint_limits.joint1.min_position': -0.05,
                            'joint_limits.joint1.max_position': 0.05})
    pool.reconfigure(narrow)
    target = MODEL.position(HOME + np.array([1.0, 0, 0, 0, 0, 0, 0]))
    for future in [pool.submit(request(target, 0.02)) for _ in range(4)]:
        assert abs(future.result(60.0).q[0]) <= 0.05 + 1e-12      # every worker: the new limit


def test_a_worker_killed_mid_call_fails_that_call_at_once_and_is_replaced(pool):
    pool.reconfigure(node_values(max_iterations=1_000_000))     # a search of 30 s
    pool.submit(request(REACHABLE)).result(60.0)
    long = pool.submit(request(FAR, budget=30.0))
    time.sleep(0.5)
    busy = list(pool._busy)          # the one solving it
    os.kill(busy[0].process.pid, signal.SIGKILL)
    killed = time.monotonic()
    outcome = long.result(5.0)
    assert time.monotonic() - killed < 1.0
    assert not outcome.success and outcome.message.startswith('the solver worker died')
    assert pool.submit(request(REACHABLE)).result(60.0).success      # the next one
    replaced = time.monotonic() + 10.0      # by the pool's thread, meanwhile
    while pool.replaced != 1 and time.monotonic() < replaced:
        time.sleep(0.01)
    assert pool.replaced == 1 and pool.alive == pool.size


def test_a_large_message_to_a_busy_worker_does_not_wait_for_its_search():
    pool = read_pool(node_values(max_iterations=1_000_000), 1)
    try:
        pool.submit(request(REACHABLE)).result(60.0)
        search = pool.submit(request(FAR, budget=3.0))
        answered = []
        search.add_done_callback(lambda _: answered.append(time.monotonic()))
        time.sleep(0.3)                 # the worker is searching: it reads nothing until done
        urdf = packaged_urdf().read_text()
        padded = urdf.replace('</robot>', f'<!-- {"x" * 4_000_000} --></robot>')
        pool.reconfigure(node_values(max_iterations=1_000_000, robot_description=padded))
        returned = time.monotonic()
        assert not search.result(60.0).success
        assert answered[0] - returned > 1.0     # the change waited in the writer, not here
        assert pool.submit(request(REACHABLE)).result(60.0).success     # and it took the change
    finally:
        close_all([pool])


def test_a_path_worker_solves_the_samples_track_solves_and_a_killed_one_fails_the_path():
    paths = PathWorker(node_values())
    try:
        targets = np.linspace(MODEL.position(HOME), REACHABLE, 80)
        ik = CONFIG.make_solver()
        plan = PathPlan(ik, PathJob(targets, None, CONFIG.period, HOME), solver=paths)
        plan.solve_first()
        plan.start()
        plan.join(60.0)
        expected = CONFIG.make_solver().track(targets, CONFIG.period, HOME)
        for name in set(PERIOD_FIELDS) - {'compute_time'}:     # sent in batches, in order
            np.testing.assert_array_equal(getattr(plan.result(), name), getattr(expected, name))
        assert plan.complete and plan.end_message == ''
        long = PathPlan(CONFIG.make_solver(), PathJob(np.repeat(targets, 2000, axis=0), None,
                                                      CONFIG.period, HOME), solver=paths)
        long.start()
        long.take(5, budget=30.0)
        time.sleep(1.5)          # no sample is played: the solver stops MAX_LEAD ahead
        ahead = long.solved * CONFIG.period - (time.monotonic() - long.job.created)
        assert MAX_LEAD / 2 - 0.1 < ahead <= MAX_LEAD + 0.05, ahead
        solved = long.solved
        time.sleep(MAX_LEAD)     # and goes on when half of it would have been played
        assert long.solved > solved
        os.kill(paths._worker.process.pid, signal.SIGKILL)
        long.join(5.0)
        assert long.finished and str(long.error).startswith('the path solver died')
        assert paths.replaced == 1
        long.end(PathOutcome.ABORTED)
    finally:
        close_all([paths])


class NoForkServer:
    """Have a pool's workers fail to start, as when the fork server has gone, while set."""

    def __init__(self, monkeypatch, pool_type):
        self.refusing = True
        start = pool_type._start

        def refused(pool):
            if self.refusing:
                raise ConnectionRefusedError(111, 'Connection refused')
            return start(pool)
        monkeypatch.setattr(pool_type, '_start', refused)


def test_a_worker_that_cannot_be_replaced_fails_the_calls_until_one_can(monkeypatch):
    pool = read_pool(node_values(), 1)
    errors = []
    monkeypatch.setattr(threading, 'excepthook', errors.append)
    try:
        assert pool.submit(request(REACHABLE)).result(60.0).success
        server = NoForkServer(monkeypatch, ServicePool)
        os.kill(pool._workers[0].process.pid, signal.SIGKILL)
        wait = time.monotonic() + 5.0
        while pool._workers and time.monotonic() < wait:      # its exit seen
            time.sleep(0.01)
        outcome = pool.submit(request(REACHABLE)).result(5.0)
        assert not outcome.success and outcome.message == (
            'no solver worker could be started: ConnectionRefusedError: [Errno 111] Connection '
            'refused')
        assert pool.alive == 0 and pool.size == 1 and pool.replaced == 0
        server.refusing = False
        assert pool.submit(request(REACHABLE)).result(60.0).success     # started for it
        assert pool.alive == 1 and not errors       # no thread ended on the refusal
    finally:
        close_all([pool])


def test_submit_never_waits_for_a_worker_being_started(monkeypatch):
    """The control loop submits the calls: a replacement's start must not hold it up."""
    pool = read_pool(node_values(), 1)
    start, starting, release = ServicePool._start, threading.Event(), threading.Event()

    def slow_start(pool):
        starting.set()
        release.wait(60.0)
        return start(pool)
    try:
        monkeypatch.setattr(ServicePool, '_start', slow_start)
        os.kill(pool._workers[0].process.pid, signal.SIGKILL)
        assert starting.wait(10.0)              # its replacement is being started
        began = time.monotonic()
        queued = pool.submit(request(REACHABLE))
        assert time.monotonic() - began < 0.5 and not queued.done()
        release.set()
        assert queued.result(60.0).success      # answered by the replacement
        assert pool.replaced == 1
    finally:
        release.set()
        close_all([pool])


def test_a_replacement_asked_for_by_a_real_time_thread_starts_at_normal_scheduling(
        monkeypatch):
    """The control loop's submit may start the replacing thread: not at its SCHED_FIFO."""
    pool = read_pool(node_values(), 1)
    start, policies, started = ServicePool._start, [], threading.Event()

    def recording_start(pool):
        policies.append(os.sched_getscheduler(0))
        started.set()
        return start(pool)

    def replace_at_fifo(refused):
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
        except PermissionError:
            refused.set()
            return
        with pool._lock:
            pool._replace()
    try:
        monkeypatch.setattr(ServicePool, '_start', recording_start)
        pool._size = 2                  # one worker missing
        refused = threading.Event()
        asking = threading.Thread(target=replace_at_fifo, args=(refused,))
        asking.start()
        asking.join(10.0)
        if refused.is_set():
            pytest.skip('SCHED_FIFO not permitted here')
        assert started.wait(10.0) and policies == [os.SCHED_OTHER]
    finally:
        close_all([pool])


NARROW = {'joint_limits.joint1.has_position_limits': True,
          'joint_limits.joint1.min_position': -0.05, 'joint_limits.joint1.max_position': 0.05}


def test_a_replacement_started_across_a_parameter_change_answers_under_the_new_values(
        monkeypatch):
    pool = read_pool(node_values(), 1)
    start, starting, release = ServicePool._start, threading.Event(), threading.Event()

    def slow_start(pool):
        worker = start(pool)       # with the values of before the change
        starting.set()
        release.wait(60.0)
        return worker
    try:
        monkeypatch.setattr(ServicePool, '_start', slow_start)
        os.kill(pool._workers[0].process.pid, signal.SIGKILL)
        assert starting.wait(10.0)
        pool.reconfigure(node_values(**NARROW))
        release.set()
        target = MODEL.position(HOME + np.array([1.0, 0, 0, 0, 0, 0, 0]))
        assert abs(pool.submit(request(target, 0.02)).result(60.0).q[0]) <= 0.05 + 1e-12
    finally:
        release.set()
        close_all([pool])


@pytest.mark.parametrize('fault', ['raises', 'dies at once'])
def test_a_replacement_that_fails_unexpectedly_is_started_again(monkeypatch, fault):
    """A start that raises anything, or a worker dead before the pool took it in."""
    pool = read_pool(node_values(), 1)
    start, faults = ServicePool._start, []

    def faulty_start(pool):
        if faults:
            return start(pool)
        faults.append(fault)
        if fault == 'raises':
            raise RuntimeError("can't start new thread")
        worker = start(pool)
        os.kill(worker.process.pid, signal.SIGKILL)
        worker.process.join(10.0)          # dead before the pool takes it in
        return worker
    try:
        monkeypatch.setattr(ServicePool, '_start', faulty_start)
        killed = pool._workers[0]
        os.kill(killed.process.pid, signal.SIGKILL)
        deadline = time.monotonic() + 10.0
        while killed in pool._workers and time.monotonic() < deadline:     # its exit seen
            time.sleep(0.01)
        outcome = pool.submit(request(REACHABLE)).result(60.0)   # a worker started for it
        assert outcome.success and pool.alive == 1 and pool.replaced == 1 and faults
    finally:
        close_all([pool])


def test_workers_that_die_before_they_answer_are_not_started_without_end(monkeypatch):
    """A worker that dies as it loads: START_TRIES in a row, then calls fail; a call retries."""
    pool = read_pool(node_values(), 1)
    start, starts = ServicePool._start, []

    def dying_start(pool):
        worker = start(pool)
        starts.append(worker)
        os.kill(worker.process.pid, signal.SIGKILL)
        return worker
    try:
        monkeypatch.setattr(ServicePool, '_start', dying_start)
        first = pool._workers[0]
        deadline = time.monotonic() + 20.0
        while not first.ready and time.monotonic() < deadline:
            time.sleep(0.01)
        os.kill(first.process.pid, signal.SIGKILL)      # it was ready: not one of them
        while (len(starts) < START_TRIES or pool._workers or pool._starting) and \
                time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(1.0)
        assert len(starts) == START_TRIES and pool.alive == 0
        outcome = pool.submit(request(REACHABLE)).result(60.0)
        # Refused as its worker died before it took the call, or while it had it.
        assert not outcome.success and outcome.message.startswith(
            ('no solver worker could be started: ', 'the solver worker died (exit code -9) '
             'while it solved this call; no new one is started: '))
        assert outcome.message.endswith(f'{START_TRIES} died in a row before they were ready (the '
                                        f'last with exit code {-signal.SIGKILL})')
        assert len(starts) == START_TRIES + 1       # one more for the call, no more
    finally:
        close_all([pool])


def test_a_path_worker_that_cannot_be_replaced_fails_its_path_and_the_next(monkeypatch):
    paths = PathWorker(node_values())
    errors = []
    monkeypatch.setattr(threading, 'excepthook', errors.append)
    targets = np.linspace(MODEL.position(HOME), REACHABLE, 80)

    def plan(repeats=1):
        job = PathJob(np.repeat(targets, repeats, axis=0), None, CONFIG.period, HOME)
        return PathPlan(CONFIG.make_solver(), job, solver=paths)
    try:
        server = NoForkServer(monkeypatch, PathWorker)
        long = plan(100)
        long.start()
        long.take(5, budget=30.0)
        os.kill(paths._worker.process.pid, signal.SIGKILL)
        long.join(5.0)
        assert long.finished and str(long.error) == (
            'the path solver died (exit code -9); no new one could be started: '
            'ConnectionRefusedError: [Errno 111] Connection refused')
        assert paths.alive == 0 and paths.replaced == 0
        refused = plan()
        refused.start()
        refused.join(5.0)
        assert refused.finished and str(refused.error).startswith('no path solver could be')
        server.refusing = False
        solved = plan()
        solved.solve_first()
        solved.start()
        solved.join(60.0)
        assert solved.complete and paths.alive == 1 and not errors
        for each in (long, refused):
            each.end(PathOutcome.ABORTED)
    finally:
        close_all([paths])


def test_workers_run_the_package_of_their_node_not_another_copy(tmp_path):
    """Other copies in the working directory and on PYTHONPATH: the workers take the node's."""
    for place in ('cwd', 'pythonpath'):
        decoy = tmp_path / place / 'pa10_active_set_ik'
        (decoy / 'ros').mkdir(parents=True)
        for package in (decoy, decoy / 'ros'):
            (package / '__init__.py').write_text('')
        (decoy / 'ros' / 'workers.py').write_text(
            'import os\n\n\ndef serve(*args):\n    os._exit(7)\n')
    script = tmp_path / 'node.py'      # a script's own folder is its sys.path[0], not the cwd
    script.write_text('import sys\n'
                      'if __name__ == "__main__":\n'
                      '    sys.path[:0] = sys.argv[1:]\n'
                      '    from pa10_active_set_ik.ros.workers import close_all\n'
                      '    from test_workers import node_values, REACHABLE, read_pool, request\n'
                      '    pool = read_pool(node_values(), 1)\n'
                      '    print(pool.submit(request(REACHABLE)).result(60.0).success)\n'
                      '    close_all([pool])\n')
    path = os.pathsep.join([str(tmp_path / 'pythonpath'), os.environ.get('PYTHONPATH', '')])
    node = subprocess.run([sys.executable, str(script), os.path.dirname(__file__), os.getcwd()],
                          cwd=tmp_path / 'cwd', env={**os.environ, 'PYTHONPATH': path},
                          capture_output=True, text=True, timeout=120)
    assert node.stdout.split() == ['True'], node.stderr[-2000:]     # not exit code 7


def test_workers_die_with_a_node_that_is_killed():
    """A node's process SIGKILLed (no clean-up at all): its workers end within 2 s."""
    script = ('import sys, time; sys.path[:0] = sys.argv[1:]\n'
              'from pa10_active_set_ik.ros.workers import ServicePool\n'
              'from test_workers import node_values\n'
              'pool = ServicePool(node_values(), 2)\n'
              'print(*[w.process.pid for w in pool._workers], flush=True)\n'
              'time.sleep(60)\n')
    here = os.path.dirname(__file__)
    node = subprocess.Popen([sys.executable, '-c', script, here, os.getcwd()],
                            stdout=subprocess.PIPE, text=True)
    pids = [int(pid) for pid in node.stdout.readline().split()]
    time.sleep(1.0)
    node.kill()
    node.wait()
    deadline = time.monotonic() + 2.0
    while time.monotonic() < deadline and any(alive(pid) for pid in pids):
        time.sleep(0.05)
    assert not any(alive(pid) for pid in pids)


def test_stopping_a_path_never_waits_for_a_path_worker_being_started(monkeypatch):
    """stop() is the control loop's (a streamed target preempting a path): it must not block."""
    paths = PathWorker(node_values())
    start, starting, release = PathWorker._start, threading.Event(), threading.Event()

    def slow_start(pool):
        starting.set()
        release.wait(60.0)
        return start(pool)
    targets = np.linspace(MODEL.position(HOME), REACHABLE, 80)
    long = PathPlan(CONFIG.make_solver(),
                    PathJob(np.repeat(targets, 100, axis=0), None, CONFIG.period, HOME),
                    solver=paths)
    try:
        long.start()
        long.take(5, budget=30.0)
        monkeypatch.setattr(PathWorker, '_start', slow_start)
        os.kill(paths._worker.process.pid, signal.SIGKILL)
        assert starting.wait(10.0)              # its replacement is being started
        stopper = threading.Thread(target=long.end, args=(PathOutcome.PREEMPTED,))
        stopper.start()
        stopper.join(10.0)
        assert not stopper.is_alive() and not release.is_set()
    finally:
        release.set()
        long.join(30.0)
        close_all([paths])
    assert long.outcome == PathOutcome.PREEMPTED and paths.replaced == 1


def test_a_path_ended_while_its_worker_is_started_is_not_solved(monkeypatch):
    """A streamed target may preempt a path while solve() starts the worker it waits for."""
    paths = PathWorker(node_values())
    targets = np.linspace(MODEL.position(HOME), REACHABLE, 80)

    def plan():
        return PathPlan(CONFIG.make_solver(), PathJob(targets, None, CONFIG.period, HOME),
                        solver=paths)
    try:
        server = NoForkServer(monkeypatch, PathWorker)
        os.kill(paths._worker.process.pid, signal.SIGKILL)       # not replaced: none runs
        wait_until_gone = time.monotonic() + 10.0
        while paths._worker is not None and time.monotonic() < wait_until_gone:
            time.sleep(0.01)
        assert paths._worker is None
        server.refusing = False
        start, starting, release = PathWorker._start, threading.Event(), threading.Event()

        def slow_start(pool):
            starting.set()
            release.wait(60.0)
            return start(pool)
        monkeypatch.setattr(PathWorker, '_start', slow_start)
        preempted = plan()
        solver = threading.Thread(target=paths.solve, args=(preempted,))
        solver.start()
        assert starting.wait(10.0)
        preempted.end(PathOutcome.PREEMPTED)            # the control loop's call: at once
        release.set()
        solver.join(60.0)
        assert not solver.is_alive() and paths.alive == 1 and paths.solving == 0
        monkeypatch.setattr(PathWorker, '_start', start)
        solved = plan()
        solved.start()
        solved.join(60.0)
        assert solved.complete           # not queued behind the preempted one
    finally:
        release.set()
        close_all([paths])

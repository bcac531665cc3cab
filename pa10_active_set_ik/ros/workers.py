# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Worker processes with a model and solver each: solve_ik searches and path solving.

Messages are plain Python objects over a pipe, without ROS; why processes, and how they stay
consistent with the node: doc/design.md, "Solving in worker processes".
"""

from collections import deque
from collections.abc import Callable
from concurrent.futures import Future
import ctypes
import itertools
import multiprocessing
import multiprocessing.forkserver
import os
import queue
import select
import signal
import sys
import threading
import time

from .answers import answer, failed, SolveRequest, STOPPING
from .config import build_config, load_model, NodeConfig
from .path_plan import path_end_message, PathPlan
from ..ik.results import TrackResult

# A fork of the node's process would copy its threads and DDS participant half-way; the fork
# server is a fresh interpreter that imports this module once, and each worker is a fork of it.
CONTEXT = multiprocessing.get_context('forkserver')
CONTEXT.set_forkserver_preload([__name__])
_SERVER_LOCK = threading.Lock()
EXIT_WAIT = 0.3            # s a worker gets to exit when told to, before it is killed
START_TRIES = 3            # workers dead before they are ready, in a row, before calls fail
PR_SET_PDEATHSIG = 1       # prctl(2): the signal a process gets when its parent dies
BATCH_LEAD = 50            # periods a path's solver must be ahead before it batches samples
MAX_BATCH = 0.05           # s between two messages of samples at most (and one more solve)
MAX_LEAD = 1.0             # s of samples a path's solver solves ahead of playback at most


def config_of(values: dict) -> NodeConfig:
    """Return the configuration of the node's parameter values (as the node validated them)."""
    return build_config(values, load_model(values))


def serve(connection, values: dict, node: int) -> None:
    """
    Run a worker (its process's main): answer requests from ``connection`` until told to exit.

    Messages: first ('ready',) once its solver is made; then ('config', values), ('solve',
    call, SolveRequest) -> ('solved', call, SolveOutcome), ('path', plan, PathJob) ->
    ('samples', plan, first, TrackResult)... then ('end', plan, end_message, error), ('stop',
    plan), ('exit',).
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)       # the node stops its workers itself
    _die_with(node)
    config = config_of(values)
    solver = config.make_solver()
    try:
        _serve(connection, config, solver)
    except (EOFError, BrokenPipeError, ConnectionResetError):     # the node has gone
        return


def _serve(connection, config: NodeConfig, solver) -> None:
    """Say the worker is ready, then answer the node's messages until told to exit."""
    connection.send(('ready',))
    later: deque = deque()      # messages that arrived while a path was solved
    while True:
        message = later.popleft() if later else connection.recv()
        kind = message[0]
        if kind == 'exit':
            return
        if kind == 'config':
            config = config_of(message[1])
            solver = config.make_solver()
        elif kind == 'solve':
            connection.send(('solved', message[1], answer(config, solver, message[2])))
        elif kind == 'path':
            _solve_path(connection, config, message[1], message[2], later)


def _solve_path(connection, config: NodeConfig, plan: int, job, later: deque) -> None:
    """Solve one path's samples and send them; a 'stop' of it ends it, other messages wait."""
    ik = config.make_solver()
    periods: list = []
    sent, sent_at = 0, 0.0

    def send() -> None:
        nonlocal sent, sent_at
        if sent < len(periods):
            connection.send(('samples', plan, sent, TrackResult.of(periods[sent:])))
            sent, sent_at = len(periods), time.monotonic()
    try:
        for result in ik.periods(job.targets, job.period, job.q0, job.rotations,
                                 job.velocity0):
            periods.append(result)
            # s of samples ahead of playback, which has played at most one per period since
            # the job was made: those solved, and those the node has
            now = time.monotonic()
            elapsed = now - job.created
            solved, held = len(periods) * job.period - elapsed, sent * job.period - elapsed
            wait = solved - MAX_LEAD / 2 if solved > MAX_LEAD else 0.0
            if wait or held < BATCH_LEAD * job.period or (
                    now - sent_at >= min(held / 4, MAX_BATCH)):
                send()
            if _stop_asked(connection, plan, later, wait):
                return
        send()
        last = None if job.rotations is None else job.rotations[-1]
        connection.send(('end', plan, path_end_message(
            ik, TrackResult.of(periods), job.targets[-1], last), ''))
    except Exception as error:       # a solver bug: the path is aborted with it
        send()
        connection.send(('end', plan, '', f'{type(error).__name__}: {error}'))


def _stop_asked(connection, plan: int, later: deque, wait: float) -> bool:
    """
    Take the messages that came, for up to ``wait`` s; True on a 'stop' of ``plan`` or 'exit'.

    A path's solver that is MAX_LEAD ahead of playback waits until half of that is played:
    running on flat out, it would take the CPU that the node and the other workers need.
    """
    deadline = time.monotonic() + wait
    while connection.poll(max(deadline - time.monotonic(), 0.0)):
        message = connection.recv()
        if message == ('stop', plan):
            return True
        later.append(message)
        if message == ('exit',):       # it is served next
            return True
    return False


def _start_fork_server() -> None:
    """
    Start the fork server (again if it has gone) with this process's package and sys.path.

    The server is ``python -c``: its sys.path starts with the working directory (a source
    checkout there would be imported instead of this process's copy), and Python 3.11's
    server does not take the caller's sys.path. So it gets this process's sys.path as
    PYTHONPATH and PYTHONSAFEPATH; the environment is set once, before the first worker, and
    only this process's children read it.
    """
    environment = {'PYTHONSAFEPATH': '1',
                   'PYTHONPATH': os.pathsep.join(path for path in sys.path if path)}
    with _SERVER_LOCK:
        if any(os.environ.get(name) != value for name, value in environment.items()):
            os.environ.update(environment)
        multiprocessing.forkserver.ensure_running()


def _die_with(node: int) -> None:
    """
    Have the kernel kill this process when the node's dies (Linux), even mid-solve.

    The parent is the fork server, which exits when the node's process does (its pipe from the
    node closes), so this worker's death follows.
    """
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    except (OSError, AttributeError):     # not Linux: a worker ends at its next message
        pass
    try:
        os.kill(node, 0)
    except ProcessLookupError:            # the node died before prctl
        os._exit(0)


class Worker:
    """
    One worker process, the node's thread that writes to it, and one that reads (or none).

    Only the writer waits on the pipe, holding no lock: a caller's send never blocks on a
    worker busy with a search (doc/design.md, "Solving in worker processes"). Without
    ``on_message``, its owner reads (:meth:`receive`), waiting on :attr:`connection` and
    ``process.sentinel``.
    """

    def __init__(self, values: dict, name: str, on_message=None, on_exit=None):
        """Start it; ``on_message(worker, message)``, ``on_exit(worker, exit code)``."""
        _start_fork_server()
        self.values = values             # the parameter values it solves with
        self.ready = False               # it has made its solver (said 'ready')
        self.connection, child = CONTEXT.Pipe()
        self.process = CONTEXT.Process(target=serve, args=(child, values, os.getpid()),
                                       name=name, daemon=True)
        self.process.start()
        child.close()
        self._outbox: queue.SimpleQueue = queue.SimpleQueue()    # None ends the writer
        self._wire = threading.Lock()       # one message on the pipe at a time
        self._counting = threading.Lock()
        self._queued = 0                    # messages put in the outbox, not sent yet
        roles = [('writer', self._write, ())]
        if on_message is not None:
            roles.append(('reader', self._read, (on_message, on_exit)))
        for role, target, args in roles:
            threading.Thread(target=target, args=args, name=f'{name} {role}',
                             daemon=True).start()

    def send(self, message) -> None:
        """Queue a message, in order; never waits (one that finds the worker gone is lost)."""
        with self._counting:
            self._queued += 1
        self._outbox.put(message)

    def send_now(self, message) -> None:
        """
        Send a small message to a worker that waits for one, from the calling thread.

        Queued behind the messages queued before it instead, and while the writer sends one:
        the order is kept, and the caller never waits for a worker that is not reading.
        """
        if self._wire.acquire(blocking=False):
            try:
                with self._counting:
                    clear = self._queued == 0
                if clear:
                    self._put(message)
                    return
            finally:
                self._wire.release()
        self.send(message)

    def configure(self, values: dict) -> None:
        """Have the worker solve with ``values`` from its next message on (if it has not)."""
        if values is not self.values:
            self.values = values
            self.send(('config', values))

    def receive(self):
        """Return the next message the worker sent, None once its pipe has closed (it died)."""
        try:
            return self.connection.recv()
        except (EOFError, OSError):
            return None

    def ended(self) -> None:
        """Stop the writer: the worker has exited."""
        self._outbox.put(None)

    def _put(self, message) -> None:
        try:
            self.connection.send(message)
        except OSError:       # the worker has gone: its exit is reported where it is read
            pass

    def _write(self) -> None:
        while (message := self._outbox.get()) is not None:
            with self._wire:
                self._put(message)
            with self._counting:
                self._queued -= 1

    def join(self) -> None:
        """Wait EXIT_WAIT for the worker to exit (it was told to); kill it if it has not."""
        self.process.join(EXIT_WAIT)
        if self.process.is_alive():
            self.process.kill()
            self.process.join(EXIT_WAIT)

    def _read(self, on_message, on_exit) -> None:
        while (message := self.receive()) is not None:
            on_message(self, message)
        self.ended()
        self.process.join(EXIT_WAIT)
        on_exit(self, self.process.exitcode)


def readable(fds: tuple[int, ...], timeout: float) -> list[int]:
    """
    Return those of ``fds`` ready to read within ``timeout`` s, or at once (none: the timeout).

    select(2) waits to the microsecond; poll(2), which takes the descriptors past FD_SETSIZE
    that select refuses, to the millisecond, rounded down so that it never waits past a
    deadline (Python's poll rounds up).
    """
    timeout = max(timeout, 0.0)
    try:
        return select.select(fds, (), (), timeout)[0]
    except ValueError:          # a descriptor past FD_SETSIZE
        poller = select.poll()
        for fd in fds:
            poller.register(fd, select.POLLIN)
        ready = [fd for fd, _ in poller.poll(int(timeout * 1e3))]
        if not ready and timeout < 1e-3:
            time.sleep(timeout)         # under poll's unit: not a loop of poll(0)
        return ready


def started(start: Callable[[], Worker]) -> tuple[Worker | None, str]:
    """
    Return ``start()``'s worker and '', or None and why it could not start.

    Whatever the start raises (the fork server gone, as when a signal stops the node's whole
    process group at once; no thread or memory left) is reported, never raised in a thread.
    """
    try:
        return start(), ''
    except Exception as error:
        return None, f'{type(error).__name__}: {error}'


def close_all(pools) -> None:
    """Stop the workers of several pools (ServicePool, PathWorker) together."""
    workers = [worker for pool in pools for worker in pool.closing()]
    for worker in workers:
        worker.send(('exit',))
    for worker in workers:
        worker.join()
        worker.ended()


class ServicePool:
    """
    ``count`` workers answering solve_ik requests, as many at once; the others queue.

    :meth:`submit` never waits, neither for a search nor for a worker to start: it returns a
    future of the SolveOutcome. The owner's thread takes the workers' answers and exits with
    :meth:`read` (the control loop: no other thread of its interpreter wakes for a call).
    Workers that died are replaced by a thread of the pool's own, and the requests queued
    meanwhile wait for them (or fail, with the reason, if none runs).
    """

    def __init__(self, values: dict, count: int):
        self._values = values
        self._lock = threading.Lock()
        self._closed = False
        self._pending: deque = deque()          # (call, request, future) not sent yet
        self._busy: dict = {}                   # worker -> (call, request, future)
        self._calls = itertools.count()
        self._starting = False                  # the replacing thread runs
        self._unproven = 0       # workers in a row that died before they were ready
        self._watched: tuple[int, ...] = ()     # what read() takes: pipes and sentinels
        self._of: dict[int, Worker] = {}        # the worker of each
        self.served = 0          # answers sent back
        self.replaced = 0        # workers that died and were replaced
        self._size = count
        self._workers = [self._start() for _ in range(count)]
        self._idle = deque(self._workers)
        for worker in self._workers:
            self._watch(worker)

    @property
    def alive(self) -> int:
        """Return how many workers are running."""
        with self._lock:
            return sum(worker.process.is_alive() for worker in self._workers)

    @property
    def size(self) -> int:
        """Return how many workers the pool keeps."""
        return self._size

    def read(self, timeout: float) -> None:
        """Wait up to ``timeout`` s for the workers' answers and exits; take those that came."""
        for fd in readable(self._watched, timeout):
            with self._lock:
                worker = self._of.get(fd)
            if worker is None:          # taken already: a pipe that closed, an exit
                continue
            if fd == worker.connection.fileno():
                self._read_pipe(worker)
            else:
                self._read_exit(worker)

    def submit(self, request: SolveRequest) -> Future:
        """Queue ``request``; the future's result is its SolveOutcome."""
        future: Future = Future()
        with self._lock:
            if not self._closed:
                self._pending.append((next(self._calls), request, future))
                self._dispatch()
                # Workers that died before they were ready: one more start for a new call.
                self._unproven = min(self._unproven, START_TRIES - 1)
                self._replace()
                return future
        future.set_result(failed(request, STOPPING))
        return future

    def reconfigure(self, values: dict) -> None:
        """Use ``values`` for every request from now on (each worker takes them in order)."""
        with self._lock:
            self._values = values
            for worker in self._workers:
                worker.configure(values)

    def closing(self) -> list[Worker]:
        """Stop taking requests (queued and running ones fail); return the workers to stop."""
        with self._lock:
            self._closed = True
            stranded = list(self._pending) + list(self._busy.values())
            self._pending.clear()
            self._busy.clear()
        for _, request, future in stranded:
            future.set_result(failed(request, STOPPING))
        return list(self._workers)

    def _start(self) -> Worker:
        return Worker(self._values, 'solve_ik worker')

    def _read_pipe(self, worker: Worker) -> None:
        message = worker.receive()
        if message is not None and message[0] == 'ready':
            with self._lock:
                worker.ready, self._unproven = True, 0
                self._replace()         # those held back by workers that died as they loaded
            return
        if message is not None:
            self._on_message(worker, message)
            return
        with self._lock:
            self._unwatch(worker.connection.fileno())      # closed: its exit comes next

    def _read_exit(self, worker: Worker) -> None:
        pipe = worker.connection
        with self._lock:
            unread = pipe.fileno() in self._of
        # Its pipe first, to its end: the answers it sent before it died.
        if worker.process.exitcode is None or (unread and pipe.poll()):
            return
        with self._lock:
            self._unwatch(pipe.fileno(), worker.process.sentinel)
        worker.ended()
        self._on_exit(worker, worker.process.exitcode)

    def _watch(self, worker: Worker) -> None:
        """Have read() take ``worker``'s answers and exit (the lock held)."""
        for fd in (worker.connection.fileno(), worker.process.sentinel):
            self._of[fd] = worker
        self._watched = tuple(self._of)

    def _unwatch(self, *fds: int) -> None:
        """Take no more of ``fds``: a pipe that closed, a process that exited (the lock held)."""
        for fd in fds:
            self._of.pop(fd, None)
        self._watched = tuple(self._of)

    def _replace(self) -> None:
        """
        Start the replacing thread (the lock held) if workers are missing and it is not on.

        Not after START_TRIES workers in a row died before they were ready (a worker that dies
        as it loads): the next submit tries once more.
        """
        if (not self._starting and not self._closed and len(self._workers) < self._size
                and self._unproven < START_TRIES):
            self._starting = True
            try:
                threading.Thread(target=self._refill, name='solve_ik worker start',
                                 daemon=True).start()
            except RuntimeError:        # no thread left: the next submit or exit tries again
                self._starting = False

    def _refill(self) -> None:
        """
        Start workers up to the pool's size; if none runs, fail the queue with the reason.

        At normal scheduling: the thread may be the control loop's child (a submit), and what
        it starts (the fork server, the workers and their pipe threads) would inherit its
        SCHED_FIFO.
        """
        try:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        except (OSError, AttributeError):     # not Linux
            pass
        while True:
            worker, problem = started(self._start)
            if worker is not None and worker.process.exitcode is not None:
                worker.ended()
                with self._lock:
                    self._unproven += 1
                    if self._unproven < START_TRIES:      # another is started
                        continue
                worker, problem = None, _unready(self._unproven, worker.process.exitcode)
            with self._lock:
                if worker is not None and self._closed:
                    worker.send(('exit',))     # started as the node stopped
                    worker.ended()
                elif worker is not None:
                    worker.configure(self._values)      # changed while it started
                if worker is None or self._closed:
                    self._starting = False
                    stranded = [] if self._workers else list(self._pending)
                    for entry in stranded:
                        self._pending.remove(entry)
                    break
                self._workers.append(worker)
                self._idle.append(worker)
                self._watch(worker)
                self.replaced += 1           # the first ones are started by __init__
                self._dispatch()
                if len(self._workers) >= self._size:
                    self._starting = False
                    return
        for _, request, future in stranded:
            future.set_result(failed(request, f'no solver worker could be started: {problem}'))

    def _dispatch(self) -> None:
        """Send queued requests to idle workers (the lock held)."""
        while self._pending and self._idle:
            worker = self._idle.popleft()
            call, request, future = entry = self._pending.popleft()
            self._busy[worker] = entry
            worker.send_now(('solve', call, request))

    def _on_message(self, worker: Worker, message) -> None:
        with self._lock:
            entry = self._busy.pop(worker, None)
            self.served += entry is not None
            self._idle.append(worker)
            self._dispatch()
        if entry is not None:
            entry[2].set_result(message[2])

    def _on_exit(self, worker: Worker, code) -> None:
        with self._lock:
            if self._closed or worker not in self._workers:
                return
            entry = self._busy.pop(worker, None)
            if worker in self._idle:
                self._idle.remove(worker)
            self._workers.remove(worker)
            self._unproven += not worker.ready
            self._replace()
            stranded, later = [], 'a new one takes the next'
            if not self._starting and not self._workers:      # none started: see _replace
                stranded, self._pending = list(self._pending), deque()
                later = 'no new one is started: ' + _unready(self._unproven, code)
        if entry is not None:
            entry[2].set_result(failed(entry[1], f'the solver worker died (exit code {code}) '
                                       f'while it solved this call; {later}'))
        for _, request, future in stranded:
            future.set_result(failed(request, 'no solver worker could be started: '
                                     + _unready(self._unproven, code)))


def _unready(count: int, code) -> str:
    """Say that ``count`` workers died in a row before they were ready, the last with ``code``."""
    return f'{count} died in a row before they were ready (the last with exit code {code})'


class PathWorker:
    """The worker that solves paths, one at a time (:class:`.path_plan.PathSolver`)."""

    def __init__(self, values: dict):
        self._values = values
        self._lock = threading.Lock()
        # Starts a worker, one at a time, outside _lock: stop() is the control loop's (a
        # streamed target preempting a path), and never waits for a process to start.
        self._starting = threading.Lock()
        self._closed = False
        self._plans: dict[int, PathPlan] = {}
        self._ids = itertools.count()
        self.replaced = 0
        self._worker: Worker | None = self._start()

    @property
    def alive(self) -> int:
        """Return 1 if the worker runs, else 0."""
        worker = self._worker
        return int(worker is not None and worker.process.is_alive())

    @property
    def solving(self) -> int:
        """Return the number of paths being solved (0 or 1)."""
        with self._lock:
            return len(self._plans)

    def solve(self, plan: PathPlan) -> None:
        """Solve ``plan``'s samples in the worker; they reach ``plan.feed`` as they come."""
        with self._starting:
            problem = ''
            if self._worker is None and not self._closed:
                why = self._start_worker()
                problem = why and f'no path solver could be started: {why}'
            with self._lock:
                if plan.outcome is not None:        # ended while a worker was started
                    return
                problem = STOPPING if self._closed else problem
                if self._worker is not None and not problem:
                    ident = next(self._ids)
                    self._plans[ident] = plan
                    self._worker.send(('path', ident, plan.job))
        if problem:
            plan.finish(error=problem)

    def stop(self, plan: PathPlan) -> None:
        """Stop solving ``plan``."""
        with self._lock:
            for ident, solving in list(self._plans.items()):
                if solving is plan:
                    del self._plans[ident]
                    self._worker.send(('stop', ident))

    def reconfigure(self, values: dict) -> None:
        """Use ``values`` for every path from now on."""
        with self._lock:
            self._values = values
            if self._worker is not None:
                self._worker.configure(values)

    def closing(self) -> list[Worker]:
        """Stop taking paths; return the worker to stop (one being started too)."""
        with self._starting, self._lock:
            self._closed = True
        return [] if self._worker is None else [self._worker]

    def _start(self) -> Worker:
        return Worker(self._values, 'path worker', self._on_message, self._on_exit)

    def _start_worker(self) -> str:
        """Start a worker (``_starting`` held, not ``_lock``); return why not, '' if it runs."""
        worker, why = started(self._start)
        with self._lock:
            self._worker = worker
            if worker is not None:
                worker.configure(self._values)      # changed while it started
        return why

    def _on_message(self, worker: Worker, message) -> None:
        if message[0] == 'ready':
            return
        with self._lock:
            plan = self._plans.get(message[1])
            if message[0] == 'end':
                self._plans.pop(message[1], None)
        if plan is None:        # stopped meanwhile
            return
        if message[0] == 'samples':
            plan.feed(message[2], message[3])
        else:
            plan.finish(message[2], message[3])

    def _on_exit(self, worker: Worker, code) -> None:
        with self._starting:
            with self._lock:
                if self._closed:
                    return
                stranded = list(self._plans.values())
                self._plans.clear()
                self._worker = None
            why = self._start_worker()          # none started: the next path tries again
            if not why:
                self.replaced += 1
            problem = why and f'; no new one could be started: {why}'
        for plan in stranded:
            plan.finish(error=f'the path solver died (exit code {code}){problem}')

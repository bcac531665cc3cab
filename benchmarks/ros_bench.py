# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
ROS-level benchmark: the installed ik_node under its loads together, against a bare loop.

One run per method and scenario, over loopback DDS in a domain of its own:

* the ``ik_node`` of a source tree (``--tree``, default this one: the executable ``ros2 run``
  starts, in the environment the tree's scripts/with_env.sh gives) with that tree's packaged
  YAML (acceleration limits on), and ``control_rate``, ``method`` and, when given,
  ``solver_workers`` and ``thread_priority`` set by ``-p``;
* a probe process, started before the node: it waits for ``solve_ik`` and calls it once (the
  node's start-up: process start to its first JointState, to ``solve_ik`` discovered and to
  its first answer);
* the load, from ``--warmup`` s before the window to its end. A streamer process (``--role
  stream``) publishes ``target_point`` at ``--stream-rate`` (best effort, keep last 1): the
  circle start for the warm-up, so the arm gets there; then, by scenario, ``stream``: the
  paper's circle sampled at that rate for ``--duration`` s, or ``path``: one ``target_path``
  of ``--path-poses`` poses one control period apart (the slow circle, 10 s a turn, from the
  same start), published at the window's start and solved by the node throughout the window.
  A newer target preempts a path, so a path is not streamed to; both scenarios carry the
  solve_ik load. ``--callers`` caller processes (``--role call``) call ``solve_ik`` back to
  back, from the home seed, by ``--calls``: ``reachable``, the shared random targets, position
  only, the node's default budget (the service's own costs); ``searching``, an unreachable
  target with a SEARCH_BUDGET timeout, so that every call searches that long (what the
  solver workers are for). A caller waits with ``Client.call`` beside an executor spinning in
  a thread: ``spin_until_future_complete`` (rclpy 7.1) adds about 6 ms to every call here;
* a baseline process (``--role baseline``, plain Python: it never initialises rclpy) with one
  thread on the node's control schedule: it waits for absolute deadlines ``start + k / rate``
  with the skip policy of the node's control loop (``PeriodSchedule``: a cycle starts within
  its own period or not at all) and does nothing in a cycle but note its time and lateness.
  It runs through the warm-up and the window (and BASELINE_MARGIN s beyond, as the window
  starts when the streamer's first window message goes out) under SCHED_FIFO at the priority
  the node's log says its loop thread got (``thread_priority``), so that both loops are
  scheduled alike;
* this process, taking ``joint_states``, ``ik_status``, ``/diagnostics`` and
  ``joint_trajectory`` serialized, in batches, with the DDS timestamps of each message (a
  Python executor here would cost a whole core at 2000 messages/s).

Measured over the ``--duration`` s window: JointState messages received against
``control_rate * duration`` (and those lost on the way, from the publication sequence
numbers); the largest gap between them; the periods the node skipped (``ik_status.overruns``,
cumulative: the last status of the window minus the first); the node's solver time per period
(``ik_status.compute_time``); solve_ik round trips (call to response, in the callers) and
throughput (calls answered within the window per second, all callers together); the resident
memory of the node and all its descendants (VmRSS and PSS summed over /proc, after start-up
and at the end of the window).

Against the baseline: the share of the window's periods that the bare loop ran, and ``node /
baseline``, the node's JointState share divided by it (on a virtual machine the hypervisor
takes the CPU away, so even the bare loop misses periods: its shortfall is the machine's).

Period-start lateness, derived alike for any version of the node from what every version
publishes: a JointState's stamp is the nominal end of its control period (``period_stamp``),
so the period began ``stamp - 1 / rate``; its DDS source timestamp is when the control loop
published it, after the period's own solve (``ik_status.compute_time`` of the same stamp; a
path sample's compute time is its solver's, elsewhere, and is not subtracted). Lateness =
source time - period start - own compute time: the start's lateness plus the cycle's
bookkeeping and the message's construction, an upper bound of the control loop's own
measure. The bare loop's is its own wake-up minus the deadline. Where the node publishes
``/diagnostics`` (lateness p50/p99/max and compute p99 over each second), their medians over
the window's reports are shown beside.

Target-to-JointState latency (``stream``): a JointState names the target it was computed from,
because the distance from its forward kinematics to that target equals the position error of
the ``ik_status`` with the same stamp (to 1e-9 m); latency is the time from the streamer's
publish call to the first JointState computed from that target, ``published`` by the node (DDS
source timestamp) and ``received`` here. All are system-clock times of one machine. A target
replaced by a newer one before a control period took it has no JointState; ``followed`` is the
share of targets that have one.

    scripts/with_env.sh python benchmarks/ros_bench.py [--rate HZ] [--scenarios S ...]
        [--calls reachable|searching] [--solver-workers N] [--tree PATH] [--json PATH]
"""

import argparse
from dataclasses import dataclass
from enum import StrEnum
import json
import os
from pathlib import Path
import re
import select
import subprocess
import sys
import tempfile
import threading
import time

from ament_index_python.packages import get_package_prefix, get_package_share_directory
from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import Path as PathMessage
import numpy as np
from pa10_active_set_ik import ArmModel
from pa10_active_set_ik import Method
from pa10_active_set_ik_demo.online import stop_process
from pa10_active_set_ik_demo.ros_domain import isolate
from pa10_active_set_ik_interfaces.msg import IKStatus
from pa10_active_set_ik_interfaces.srv import SolveIK
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

sys.path.insert(0, str(Path(__file__).resolve().parent))
from path_latency_bench import circle  # noqa: E402, I100  (benchmarks/ is not a package)
from stream_bench import load, path_targets  # noqa: E402
import targets as problem  # noqa: E402

PACKAGE = 'pa10_active_set_ik'
EXECUTABLE = Path(get_package_prefix(PACKAGE)) / 'lib' / PACKAGE / 'ik_node'
PARAMS_FILE = Path(get_package_share_directory(PACKAGE)) / 'config' / 'pa10.yaml'
STARTUP_TIMEOUT = 60.0     # s for a process to start and discover the node on a busy machine
POLL_PERIOD = 0.01         # s between two batches taken by the observer
MATCH_TOLERANCE = 1e-9     # m, FK distance against the reported position error
MATCH_WINDOW = 0.2         # s; older targets are not candidates for a JointState
TARGET_RATE = 0.99         # share of the bare loop's periods the node runs
TARGET_LATENESS_MS = 0.2   # lateness p99 beyond the bare loop's
BASELINE_MARGIN = 1.0      # s the baseline runs past warm-up + window (a late window start)
SEARCH_TARGET = (0.0, 0.0, 3.0)    # m: out of the PA-10's reach, so a search runs its budget
SEARCH_BUDGET = 0.01       # s, the timeout of a searching call
MEMORY_LEAD = 1.0          # s before the window's end that the node's memory is read
PATH_ALLOWANCE = 60.0      # s a path may take to reach a busy node and be taken
# The environment a tree's with_env.sh starts from: nothing of this process's ROS setup.
BASE_ENVIRONMENT = ('HOME', 'LANG', 'USER', 'TMPDIR', 'ROS_DOMAIN_ID',
                    'ROS_AUTOMATIC_DISCOVERY_RANGE')


class Scenario(StrEnum):
    """What the streamer sends in the window (solve_ik callers run beside either)."""

    STREAM = 'stream'      # target_point at the stream rate
    PATH = 'path'          # one long target_path, being solved through the window


class Calls(StrEnum):
    """What the solve_ik callers ask."""

    REACHABLE = 'reachable'    # the shared random targets, position only, default budget
    SEARCHING = 'searching'    # an unreachable target: every call searches SEARCH_BUDGET


@dataclass(frozen=True)
class Setup:
    """One run: which node, at which rate, under which load."""

    tree: Path | None             # None: the ik_node installed in this environment
    rate: float
    method: str
    scenario: Scenario
    calls: Calls
    solver_workers: int | None = None      # None: the YAML's (a tree without it has none)

    @property
    def label(self) -> str:
        """Return a short name of the run."""
        workers = '' if self.solver_workers is None else f' w{self.solver_workers}'
        return f'{self.scenario} {self.calls} {self.rate:g} Hz{workers}'


def use_domain(domain: int | None) -> str:
    """Keep ROS on loopback in ``domain``, or in one of this process's own; return it."""
    if domain is not None:
        os.environ['ROS_DOMAIN_ID'] = str(domain)
    return isolate()


def stats_ms(seconds) -> dict:
    """Median/p90/p99/max of ``seconds`` in milliseconds (None when empty)."""
    if not len(seconds):
        return None
    values = np.asarray(seconds) * 1e3
    return {**problem.percentiles(values), 'max': float(values.max())}


def ros_node(name: str):
    """Init rclpy in a context of its own; return (context, node)."""
    context = Context()
    rclpy.init(context=context)
    return context, Node(name, context=context)


def wait_until(condition, what: str, timeout: float = STARTUP_TIMEOUT):
    """Poll ``condition()`` until it holds; raise naming ``what`` after ``timeout``."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise RuntimeError(f'{what}: not within {timeout:g} s')
        time.sleep(0.01)


def handshake() -> float:
    """Tell the orchestrator this process is ready; return the start (CLOCK_MONOTONIC)."""
    print('ready', flush=True)
    return float(sys.stdin.readline())


class Deadline:
    """
    The end of a role's load (CLOCK_MONOTONIC): ``default``, or the orchestrator's next line.

    A path's window begins when the node has taken the path, which DDS delivers seconds after
    it is sent, so the orchestrator tells the roles when the window ends once it knows.
    """

    def __init__(self, default: float):
        self.end = default
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        line = sys.stdin.readline()
        if line.strip():
            self.end = float(line)

    def passed(self) -> bool:
        """Return whether the end has come."""
        return time.monotonic() >= self.end


def stamp_seconds(stamp) -> float:
    """Return a builtin_interfaces/Time in seconds."""
    return stamp.sec + 1e-9 * stamp.nanosec


# The streamer, the probe, the callers and the baseline: separate processes ----------------

def path_message(rate: float, poses: int) -> bytes:
    """Return ``poses`` poses of the slow circle, one control period apart: a Path, serialized."""
    period = 1.0 / rate
    message = PathMessage()
    message.header.frame_id = 'base_link'
    for k, (x, y, z) in enumerate(circle(poses, period).tolist()):
        nanoseconds = round(k * period * 1e9)
        pose = PoseStamped()
        pose.header.stamp = Time(sec=nanoseconds // 10**9, nanosec=nanoseconds % 10**9)
        pose.pose.position = Point(x=x, y=y, z=z)
        pose.pose.orientation.w = 1.0
        message.poses.append(pose)
    return serialize_message(message)


def stream(args) -> dict:
    """
    Publish the circle start during the warm-up, then the window's circle or path.

    The path goes out serialized beforehand (its serialization takes seconds in Python); the
    streamer stays until the window ends, so that DDS can resend what the node lacks.
    """
    context, node = ros_node('ros_bench_streamer')
    publisher = node.create_publisher(
        Point, 'target_point', QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
    wait_until(lambda: publisher.get_subscription_count() > 0, 'target_point subscriber')
    messages = [Point(x=p[0], y=p[1], z=p[2]) for p in
                path_targets('circle', args.stream_rate, args.duration).tolist()]
    if args.scenario == Scenario.PATH:
        paths = node.create_publisher(PathMessage, 'target_path', QoSProfile(
            depth=1, reliability=ReliabilityPolicy.RELIABLE))
        wait_until(lambda: paths.get_subscription_count() > 0, 'target_path subscriber')
        path, messages = path_message(args.rate, args.path_poses), messages[:1]
    start = handshake()
    deadline = Deadline(start + args.warmup + args.duration)
    warmup = int(round(args.warmup * args.stream_rate))
    window = len(messages) if args.scenario == Scenario.STREAM else 0
    published = []
    for k in range(warmup + window):
        delay = start + k / args.stream_rate - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        if k >= warmup:
            published.append(time.time())
        publisher.publish(messages[max(k - warmup, 0)])
    if args.scenario == Scenario.PATH:
        time.sleep(max(start + args.warmup - time.monotonic(), 0.0))
        published.append(time.time())
        paths.publish(path)
        while not deadline.passed():
            time.sleep(POLL_PERIOD)
    node.destroy_node()
    rclpy.try_shutdown(context=context)
    return {'published': published}


def solve_ik_requests(calls: Calls = Calls.REACHABLE) -> list:
    """Return the SolveIK requests a caller cycles through, from the home seed."""
    arm = ArmModel.from_urdf()
    positions = ([SEARCH_TARGET] if calls == Calls.SEARCHING
                 else problem.make_targets(arm).positions.tolist())
    requests = []
    for position in positions:
        request = SolveIK.Request()
        request.target.pose.position = Point(x=position[0], y=position[1], z=position[2])
        request.seed = JointState(name=list(arm.joint_names),
                                  position=problem.SEED_CONFIGURATION.tolist())
        if calls == Calls.SEARCHING:
            request.timeout = Duration(nanosec=round(SEARCH_BUDGET * 1e9))
        requests.append(request)
    return requests


class Spinner(threading.Thread):
    """The thread spinning a client's executor, between callbacks until close_client stops it."""

    def __init__(self, executor):
        super().__init__(daemon=True)
        self.executor, self.running = executor, True

    def run(self):
        while self.running:
            self.executor.spin_once(timeout_sec=POLL_PERIOD)


def client_node(name: str):
    """Return (context, node, executor, spinning thread, solve_ik client)."""
    context, node = ros_node(name)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinner = Spinner(executor)
    spinner.start()
    return context, node, executor, spinner, node.create_client(SolveIK, 'solve_ik')


def close_client(context, node, executor, spinner):
    """
    Stop a client_node: its thread first, then the executor.

    An executor shut down while another thread spins it can hang that thread (rclpy 7.1).
    """
    spinner.running = False
    spinner.join()
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def probe(args) -> dict:
    """Wait, from before the node starts, for solve_ik; call it once; return both times."""
    context, node, executor, spinner, client = client_node('ros_bench_probe')
    request = solve_ik_requests(Calls.REACHABLE)[0]
    print('ready', flush=True)
    wait_until(lambda: client.wait_for_service(timeout_sec=0.01), 'solve_ik service')
    available = time.time()
    response = None
    while response is None:          # a request lost in discovery is sent again
        response = client.call(request, timeout_sec=10.0)
    answered = time.time()
    close_client(context, node, executor, spinner)
    return {'available': available, 'answered': answered, 'success': bool(response.success)}


def call(args) -> dict:
    """Call solve_ik back to back until the window ends; return every call's times."""
    context, node, executor, spinner, client = client_node(f'ros_bench_caller_{os.getpid()}')
    wait_until(lambda: client.wait_for_service(timeout_sec=0.1), 'solve_ik service')
    requests = solve_ik_requests(args.calls)
    start = handshake()
    deadline = Deadline(start + args.warmup + args.duration)
    started, round_trips, successes = [], [], []
    while not deadline.passed():
        request = requests[len(started) % len(requests)]
        started.append(time.time())
        begin = time.perf_counter()
        response = client.call(request, timeout_sec=10.0)
        round_trips.append(time.perf_counter() - begin)
        successes.append(bool(response and response.success))
    close_client(context, node, executor, spinner)
    return {'started': started, 'round_trips': round_trips, 'successes': successes}


def baseline(args) -> dict:
    """
    Run a bare loop on the node's control schedule until past the window; return its cycles.

    One thread, as the node's control loop: it waits for each period's absolute start on a
    ``threading.Event`` and, when it wakes late, skips the periods already past (a cycle starts
    within its own period or not at all). A cycle only notes its system-clock time and how
    late it began.
    """
    start = handshake()
    deadline = Deadline(start + args.warmup + args.duration + BASELINE_MARGIN)
    period = 1.0 / args.rate
    cycles, lateness, priority = [], [], [0]
    never = threading.Event()      # the node waits on its stop event; this one is never set

    def loop():
        if args.priority:          # the node's loop thread got SCHED_FIFO: so does this one
            try:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(args.priority))
                priority[0] = args.priority
            except OSError:
                pass
        index = 0                  # the next period to run
        while not never.wait(start + index * period - time.monotonic()):
            now = time.monotonic()
            current = max(index, int((now - start) / period))
            if start + current * period >= deadline.end:
                return
            cycles.append(time.time())
            lateness.append(now - (start + current * period))
            index = current + 1

    thread = threading.Thread(target=loop, name='baseline')
    thread.start()
    thread.join()
    return {'cycles': cycles, 'lateness': lateness, 'priority': priority[0]}


# The orchestrator -------------------------------------------------------------------------

class Observer:
    """The node's topics, serialized, with the DDS source and reception timestamps."""

    TOPICS = {'joint_states': JointState, 'ik_status': IKStatus,
              '/diagnostics': DiagnosticArray, 'joint_trajectory': JointTrajectory}

    def __init__(self):
        self.context, self.node = ros_node('ros_bench_observer')
        self._subscriptions = {
            topic: self.node.create_subscription(msg_type, topic, lambda _: None,
                                                 QoSProfile(depth=10000), raw=True)
            for topic, msg_type in self.TOPICS.items()}
        self.taken = {topic: [] for topic in self.TOPICS}
        self._running = True
        self._thread = threading.Thread(target=self._take, daemon=True)
        self._thread.start()

    def _take(self):
        """Drain the subscriptions every POLL_PERIOD, as an executor would, without one."""
        while self._running:
            for topic, subscription in self._subscriptions.items():
                with subscription.handle:
                    while (taken := subscription.handle.take_message(
                            subscription.msg_type, True)) is not None:
                        self.taken[topic].append(taken)
            time.sleep(POLL_PERIOD)

    def messages(self, topic: str) -> list:
        """Return (message, source time s, reception time s, publication number) of a topic."""
        return [(deserialize_message(raw, self.TOPICS[topic]), info['source_timestamp'] * 1e-9,
                 info['received_timestamp'] * 1e-9, info['publication_sequence_number'])
                for raw, info in self.taken[topic]]

    def source_times(self, topic: str) -> list:
        """Return the DDS source times (s) of a topic's messages, without reading them."""
        return [info['source_timestamp'] * 1e-9 for _, info in self.taken[topic]]

    def close(self):
        self._running = False
        self._thread.join(5.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def start_role(role: str, args, output: Path, priority: int = 0) -> subprocess.Popen:
    """Start this script in ``role`` (``priority``: the baseline's); it reports 'ready'."""
    return subprocess.Popen(
        [sys.executable, __file__, '--role', role, '--output', str(output), '--rate',
         str(args.rate), '--duration', str(args.duration), '--warmup', str(args.warmup),
         '--stream-rate', str(args.stream_rate), '--scenarios', str(args.scenario),
         '--calls', str(args.calls), '--path-poses', str(args.path_poses),
         '--priority', str(priority)],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)


def node_priority(log: str) -> int:
    """Return the SCHED_FIFO priority the node's log says its loop thread got (0: none)."""
    granted = re.search(r'control loop thread: SCHED_FIFO priority (\d+)', log)
    return int(granted.group(1)) if granted else 0


def wait_ready(process: subprocess.Popen, role: str):
    """Wait for the 'ready' line of a started role."""
    ready, _, _ = select.select([process.stdout], [], [], STARTUP_TIMEOUT)
    if not ready or process.stdout.readline().strip() != 'ready':
        raise RuntimeError(f'the {role} process did not get ready (exit {process.poll()})')


def tree_environment(tree: Path) -> dict:
    """Return the environment ``tree``'s scripts/with_env.sh runs a command in."""
    base = {name: os.environ[name] for name in BASE_ENVIRONMENT if name in os.environ}
    output = subprocess.run([str(tree / 'scripts' / 'with_env.sh'), 'env', '-0'], check=True,
                            stdout=subprocess.PIPE, env={**base, 'PATH': os.defpath}).stdout
    return dict(item.split('=', 1) for item in output.decode().split('\0') if item)


def node_command(setup: Setup, thread_priority: int | None) -> tuple[list, dict]:
    """
    Return the command line and environment of ``setup``'s ik_node, with its packaged YAML.

    The installed one in this environment, or that built in the source tree ``setup.tree``.
    """
    executable, params_file, environment = EXECUTABLE, PARAMS_FILE, dict(os.environ)
    if setup.tree is not None:
        install = setup.tree / 'install' / PACKAGE
        executable = install / 'lib' / PACKAGE / 'ik_node'
        params_file = install / 'share' / PACKAGE / 'config' / 'pa10.yaml'
        environment = tree_environment(setup.tree)
    overrides = {'control_rate': repr(float(setup.rate)), 'method': setup.method,
                 'solver_workers': setup.solver_workers, 'thread_priority': thread_priority}
    return [str(executable), '--ros-args', '--params-file', str(params_file),
            *[item for name, value in overrides.items() if value is not None
              for item in ('-p', f'{name}:={value}')]], environment


def memory(pid: int) -> dict:
    """Sum VmRSS and PSS (MB) over process ``pid`` and all its descendants (/proc)."""
    parents = {}
    for entry in Path('/proc').iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / 'stat').read_text()
            except OSError:
                continue
            parents[int(entry.name)] = int(stat.rsplit(')', 1)[1].split()[1])
    family, grown = {pid}, True
    while grown:
        children = {p for p, parent in parents.items() if parent in family} - family
        family |= children
        grown = bool(children)
    rss = pss = 0
    for member in family:
        try:
            status = Path(f'/proc/{member}/status').read_text()
            rollup = Path(f'/proc/{member}/smaps_rollup').read_text()
        except OSError:
            continue
        rss += int(re.search(r'VmRSS:\s+(\d+)', status).group(1))
        pss += int(re.search(r'Pss:\s+(\d+)', rollup).group(1))
    return {'processes': len(family), 'rss_mb': rss / 1024, 'pss_mb': pss / 1024}


def run(setup: Setup, args, folder: Path) -> dict:
    """Start ``setup``'s node and its loads, measure; return the run's row."""
    args = argparse.Namespace(**{**vars(args), 'rate': setup.rate, 'scenario': setup.scenario,
                                 'calls': setup.calls})
    path = setup.scenario == Scenario.PATH
    # The roles run until told, at the latest PATH_ALLOWANCE s beyond a path's window.
    roles = argparse.Namespace(**{**vars(args), 'duration': args.duration
                                  + (PATH_ALLOWANCE if path else 0.0)})
    tree = 'installed' if setup.tree is None else setup.tree.name
    name = f"{tree}_{setup.label.replace(' ', '_')}_{setup.method}"
    log = folder / f'{name}_node.log'
    callers = [f'call{k}' for k in range(args.callers)]
    outputs = {role: folder / f'{name}_{role}.json'
               for role in ['probe', 'stream', *callers, 'baseline']}
    command, environment = node_command(setup, args.thread_priority)
    processes, observer = [], None
    try:
        observer = Observer()
        processes.append(start_role('probe', roles, outputs['probe']))
        wait_ready(processes[0], 'probe')
        with open(log, 'w') as output:
            launched = time.time()
            # In its own tree: a node whose fork server imports from its working directory
            # would run another tree's workers.
            node = subprocess.Popen(command, stdout=output, stderr=subprocess.STDOUT,
                                    env={**environment, 'RCUTILS_LOGGING_BUFFERED_STREAM': '0'},
                                    cwd=setup.tree)
        processes.insert(0, node)
        wait_until(lambda: observer.taken['joint_states'] or node.poll() is not None,
                   'first JointState')
        processes[1].wait(STARTUP_TIMEOUT)
        if node.poll() is not None or processes[1].returncode:
            raise RuntimeError(f'ik_node exited with {node.poll()}:\n{log.read_text()}')
        started = memory(node.pid)
        priority = node_priority(log.read_text())     # logged before the first JointState
        loads = ['stream', *callers, 'baseline']
        for role in loads:
            processes.append(start_role('call' if role in callers else role, roles,
                                        outputs[role], priority))
        for process, role in zip(processes[2:], loads):
            wait_ready(process, role)
        before = load()
        start = time.monotonic() + 0.1
        tell(processes[2:], start)
        end = start + args.warmup + args.duration
        if path:      # the window: from the first period that plays the path
            begin = first_path_period(observer, args.rate, start + args.warmup + PATH_ALLOWANCE)
            end = time.monotonic() + begin + args.duration - time.time()
            tell(processes[2:], end + BASELINE_MARGIN)
        time.sleep(max(end - MEMORY_LEAD - time.monotonic(), 0.0))
        loaded = memory(node.pid)
        for process in processes[2:]:
            process.wait(roles.warmup + roles.duration + BASELINE_MARGIN + STARTUP_TIMEOUT)
            if process.returncode:
                raise RuntimeError(f'a benchmark process exited with {process.returncode}')
        time.sleep(MATCH_WINDOW)     # the last targets' JointStates are on their way
        after = load()
    finally:
        for process in processes:
            stop_process(process)
        if observer:
            observer.close()
    results = {role: json.loads(output.read_text()) for role, output in outputs.items()}
    published, bare = results['stream']['published'], results['baseline']
    begin = begin if path else published[0]
    window = (begin, begin + args.duration)
    joint_states = observer.messages('joint_states')
    statuses = {(m.header.stamp.sec, m.header.stamp.nanosec): m
                for m, *_ in observer.messages('ik_status')}
    received = observer.taken['joint_states'][0][1]['received_timestamp'] * 1e-9
    startup = {'first_joint_state': first_joint_state(joint_states, statuses, args.rate),
               'first_joint_state_received': received,
               'solve_ik_available': results['probe']['available'],
               'solve_ik_answered': results['probe']['answered']}
    row = {'tree': setup.tree and str(setup.tree), 'label': setup.label, 'method': setup.method,
           'rate_hz': setup.rate, 'scenario': str(setup.scenario), 'calls': str(setup.calls),
           'solver_workers': setup.solver_workers, 'node_thread_priority': priority,
           'load': {'before': before, 'after': after},
           'startup_s': {key: value - launched for key, value in startup.items()},
           'memory': {'started': started, 'loaded': loaded},
           **loop_stats(args, window, joint_states, statuses, bare),
           **analyse(args, window, published, joint_states, statuses, observer),
           'solve_ik': solve_ik_stats([results[role] for role in callers], *window)}
    if path:    # from sending the path to its first period: DDS delivery, the node's intake
        row['path']['intake'] = loop_stats(args, (published[0], window[0]), joint_states,
                                           statuses, bare)
    return row


def tell(processes, seconds: float):
    """Send a time (CLOCK_MONOTONIC) to started roles: the start, then maybe the end."""
    for process in processes:
        process.stdin.write(f'{seconds!r}\n')
        process.stdin.flush()


def first_path_period(observer, rate: float, deadline: float) -> float:
    """Wait for the first ik_status of a path; return when its period began (system clock)."""
    seen = 0
    while time.monotonic() < deadline:
        taken = observer.taken['ik_status'][seen:]
        seen += len(taken)
        for raw, _ in taken:
            status = deserialize_message(raw, IKStatus)
            if status.mode == IKStatus.MODE_PATH:
                return stamp_seconds(status.header.stamp) - 1.0 / rate
        time.sleep(POLL_PERIOD)
    raise RuntimeError(f'the node took no path within {PATH_ALLOWANCE:g} s')


def first_joint_state(joint_states, statuses, rate: float) -> float:
    """
    Return when the node published its first JointState (s, system clock).

    Discovery may take longer than the node takes to publish, so the observer can miss the
    first ones; but the n-th JointState (publication number n) is of control period
    k = n - 1 + overruns (its ik_status's count of the periods skipped so far), stamped at
    the end of that period, epoch + (k + 1) / rate, and period 0 is published at the epoch.
    """
    for m, _, _, number in joint_states:
        status = statuses.get((m.header.stamp.sec, m.header.stamp.nanosec))
        if status is not None:
            return stamp_seconds(m.header.stamp) - (number + status.overruns) / rate
    raise RuntimeError('no JointState with its ik_status')


def loop_stats(args, window, joint_states, statuses, bare: dict) -> dict:
    """Return the control loop's figures within ``window`` (system-clock s) and the bare loop's."""
    begin, end = window
    period = 1.0 / args.rate
    inside = [(m, source, received, number) for m, source, received, number in joint_states
              if begin <= received < end]
    numbers = [number for *_, number in inside]
    arrivals = np.array([received for _, _, received, _ in inside])
    pairs = [(m, source, statuses.get((m.header.stamp.sec, m.header.stamp.nanosec)))
             for m, source, *_ in inside]
    pairs = [(m, source, s) for m, source, s in pairs if s is not None]
    if len(pairs) < 2:
        raise RuntimeError(f'{len(pairs)} JointStates with their ik_status in the window')
    overruns = [s.overruns for *_, s in pairs]
    expected = args.rate * (end - begin)
    lateness = [source - (stamp_seconds(m.header.stamp) - period)
                - (0.0 if s.mode == IKStatus.MODE_PATH else s.compute_time)
                for m, source, s in pairs]
    base = baseline_stats(args, bare, begin, end)
    return {'window_s': end - begin,
            'joint_states': {'expected': expected, 'received': len(inside),
                             'rate': len(inside) / expected,
                             'lost': int(numbers[-1] - numbers[0] + 1 - len(numbers)),
                             'largest_gap_ms': float(np.diff(arrivals).max() * 1e3),
                             'overruns': int(max(overruns) - min(overruns))},
            'lateness_ms': stats_ms(lateness), 'baseline': base,
            'node_vs_baseline': len(inside) / expected / base['rate']}


def analyse(args, window, published, joint_states, statuses, observer) -> dict:
    """Return the node's solver figures, and the stream's latencies or the path's progress."""
    begin, end = window
    period = 1.0 / args.rate
    in_window = [statuses.get((m.header.stamp.sec, m.header.stamp.nanosec))
                 for m, _, received, _ in joint_states if begin <= received < end]
    in_window = [s for s in in_window if s is not None]
    errors = np.array([s.position_error for s in in_window])
    played = [stamp_seconds(s.header.stamp) - period for s in statuses.values()
              if s.mode == IKStatus.MODE_PATH]
    trajectory = [t for t in observer.source_times('joint_trajectory') if t >= published[0]]
    return {
        'diagnostics': diagnostics_stats(observer, begin, end),
        'stream': {'published': len(published),
                   'publish_interval_ms': stats_ms(np.diff(published))},
        'node_compute_ms': stats_ms([s.compute_time for s in in_window]),
        'node_iterations': {**problem.percentiles([s.iterations for s in in_window]),
                            'max': int(max(s.iterations for s in in_window))},
        'node_error_m': {'max': float(errors.max()), 'rms': float(np.sqrt(np.mean(errors ** 2))),
                         'converged_rate': float(np.mean([s.converged for s in in_window]))},
        'path': {'first_period_s': min(played) - published[0],
                 'played_in_window': sum(begin <= t < end for t in played),
                 'length': max(s.path_length for s in in_window),
                 'solved_s': trajectory[0] - published[0] if trajectory else None}
        if args.scenario == Scenario.PATH else None,
        'latency': (latencies(np.array(published), joint_states, statuses, args)
                    if args.scenario == Scenario.STREAM else None)}


def diagnostics_stats(observer, begin: float, end: float) -> dict | None:
    """Return the medians of the window's /diagnostics figures (None: the node has none)."""
    reports = [m.status[0] for m, source, *_ in observer.messages('/diagnostics')
               if begin + 1.0 <= source < end and m.status]    # each covers the second before
    if not reports:
        return None
    values = [{v.key: float(v.value) for v in status.values} for status in reports]

    def median(key: str) -> float:
        return float(np.median([v[key] for v in values]))
    return {'reports': len(reports),
            'levels': {str(level): sum(s.level == bytes([level]) for s in reports)
                       for level in (0, 1, 2)},
            'messages': sorted({s.message for s in reports if s.level != bytes([0])}),
            'rate_hz': median('rate (Hz)'), 'lateness_p50_ms': median('lateness p50 (ms)'),
            'lateness_p99_ms': median('lateness p99 (ms)'),
            'lateness_max_ms': max(v['lateness max (ms)'] for v in values),
            'compute_p99_ms': median('compute p99 (ms)'),
            'skipped': int(sum(v['skipped periods'] for v in values)),
            'workers_alive_min': int(min(v['workers alive'] for v in values))}


def latencies(published, joint_states, statuses, args) -> dict:
    """Match every JointState to the target it was computed from; return the latencies."""
    arm = ArmModel.from_urdf()
    targets = path_targets('circle', args.stream_rate, args.duration)
    sent, received, ambiguous = {}, {}, 0
    for msg, source, arrival, _ in joint_states:
        status = statuses.get((msg.header.stamp.sec, msg.header.stamp.nanosec))
        if status is None:
            continue
        # Target 0 is also the warm-up target: only later ones identify their JointState.
        first = max(1, int(np.searchsorted(published, source - MATCH_WINDOW)))
        last = int(np.searchsorted(published, source))
        distances = np.linalg.norm(targets[first:last] - arm.position(np.array(msg.position)),
                                   axis=1)
        matches = first + np.flatnonzero(
            np.abs(distances - status.position_error) <= MATCH_TOLERANCE)
        ambiguous += len(matches) > 1
        if len(matches) == 1 and matches[0] not in sent:
            sent[matches[0]] = source - published[matches[0]]
            received[matches[0]] = arrival - published[matches[0]]
    return {'targets': len(published) - 1, 'followed': len(sent) / (len(published) - 1),
            'ambiguous': ambiguous, 'published_ms': stats_ms(list(sent.values())),
            'received_ms': stats_ms(list(received.values()))}


def baseline_stats(args, bare: dict, begin: float, end: float) -> dict:
    """Count the bare loop's cycles within a window; the share of the periods; lateness."""
    times, lateness = np.array(bare['cycles']), np.array(bare['lateness'])
    inside = (times >= begin) & (times < end)
    expected = args.rate * (end - begin)
    if inside.sum() < 2:
        raise RuntimeError(f'the baseline loop ran {inside.sum()} cycles in the window')
    return {'expected': expected, 'ran': int(inside.sum()), 'rate': inside.sum() / expected,
            'largest_gap_ms': float(np.diff(times[inside]).max() * 1e3),
            'lateness_ms': stats_ms(lateness[inside]), 'thread_priority': bare['priority']}


def solve_ik_stats(callers: list, begin: float, end: float) -> dict | None:
    """Return the callers' calls answered per second within the window, round trips, success."""
    if not callers:
        return None
    started = np.concatenate([c['started'] for c in callers])
    round_trips = np.concatenate([c['round_trips'] for c in callers])
    successes = np.concatenate([c['successes'] for c in callers]).astype(bool)
    calls = (started >= begin) & (started < end)
    answered = (started + round_trips >= begin) & (started + round_trips < end)
    return {'calls': int(calls.sum()), 'per_second': float(answered.sum() / (end - begin)),
            'success_rate': float(np.mean(successes[calls])),
            'round_trip_ms': stats_ms(round_trips[calls])}


def print_table(rows):
    """Print one line per run, then the node against the baseline and the targets."""
    print(f"{'run':28} {'method':8} {'rate':>7} {'base':>7} {'n/base':>6} {'ovr':>5} "
          f"{'lost':>4} {'gap ms':>6} {'late p50':>8} {'late p99':>8} {'bare p50':>8} "
          f"{'bare p99':>8} {'calls/s':>7} {'succ':>6} {'rt p50':>6} {'rt p99':>6} "
          f"{'cmp p99':>7} {'start s':>7} {'answer s':>8} {'RSS MB':>6} {'load':>4}")
    for row in rows:
        js, srv, base = row['joint_states'], row['solve_ik'], row['baseline']
        late, bare = row['lateness_ms'], base['lateness_ms']
        service = f"{'(no solve_ik calls)':>29}"
        if srv:
            rtt = srv['round_trip_ms']
            service = (f"{srv['per_second']:7.1f} {srv['success_rate']:6.1%} "
                       f"{rtt['median']:6.2f} {rtt['p99']:6.1f}")
        print(f"{row['label']:28} {row['method']:8} {js['rate']:7.2%} {base['rate']:7.2%} "
              f"{row['node_vs_baseline']:6.3f} {js['overruns']:5d} {js['lost']:4d} "
              f"{js['largest_gap_ms']:6.1f} {late['median']:8.3f} {late['p99']:8.3f} "
              f"{bare['median']:8.3f} {bare['p99']:8.3f} {service} "
              f"{row['node_compute_ms']['p99'] * 1e3:5.0f}us "
              f"{row['startup_s']['first_joint_state']:7.2f} "
              f"{row['startup_s']['solve_ik_answered']:8.2f} "
              f"{row['memory']['loaded']['rss_mb']:6.0f} "
              f"{row['load']['before']['load_average'][0]:4.1f}")
    print('base: periods a bare loop on the same schedule ran in the same window (a separate '
          'process); n/base: rate / base; ovr: periods the node skipped (ik_status.overruns); '
          "late: period-start lateness (ms) derived from the JointStates' DDS source "
          "timestamps, bare: the bare loop's; rt: solve_ik round trip (ms); cmp: "
          'ik_status.compute_time; start/answer: process start to the first JointState / to '
          'the first solve_ik answer; RSS: the node and its processes, end of the window')
    for row in rows:
        held = row['node_vs_baseline'] >= TARGET_RATE
        close = (row['lateness_ms']['p99'] - row['baseline']['lateness_ms']['p99']
                 <= TARGET_LATENESS_MS)
        print(f"{row['label']} {row['method']}: node / baseline >= {TARGET_RATE:g}: "
              f"{'met' if held else 'NOT met'}; lateness p99 within {TARGET_LATENESS_MS:g} ms "
              f"of the bare loop's: {'met' if close else 'NOT met'}")


ROLES = {'stream': stream, 'probe': probe, 'call': call, 'baseline': baseline}


def parser() -> argparse.ArgumentParser:
    """Return the command line of one set of runs (ros_rounds.py adds its own)."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--duration', type=float, default=10.0, help='s of measurement')
    parser.add_argument('--warmup', type=float, default=3.0, help='s before the window')
    parser.add_argument('--rate', type=float, default=1000.0, help='Hz, control rate')
    parser.add_argument('--stream-rate', type=float, default=1000.0,
                        help='Hz of the target stream (and of the warm-up targets)')
    parser.add_argument('--methods', nargs='+', choices=list(Method), default=list(Method))
    parser.add_argument('--scenarios', nargs='+', type=Scenario, choices=list(Scenario),
                        default=list(Scenario))
    parser.add_argument('--calls', type=Calls, choices=list(Calls), default=Calls.REACHABLE)
    parser.add_argument('--callers', type=int, default=2,
                        help='solve_ik caller processes (0: what the load without them costs)')
    parser.add_argument('--path-poses', type=int, default=100_000)
    parser.add_argument('--solver-workers', type=int,
                        help="the node's solver_workers (default: the YAML's)")
    parser.add_argument('--thread-priority', type=int,
                        help="the node's thread_priority (SCHED_FIFO control loop; 0 = off; "
                        "default: the YAML's)")
    parser.add_argument('--tree', type=Path,
                        help='a source tree whose built ik_node runs, in its environment '
                        '(default: the one installed in this environment)')
    parser.add_argument('--logs', type=Path, help='keep the node logs here (default: deleted)')
    parser.add_argument('--json', type=Path, default=Path('bench_output/ros_bench.json'))
    parser.add_argument('--domain-id', type=int,
                        help='ROS_DOMAIN_ID (default: one no other process here has claimed)')
    parser.add_argument('--role', choices=ROLES, help=argparse.SUPPRESS)
    parser.add_argument('--output', type=Path, help=argparse.SUPPRESS)
    parser.add_argument('--priority', type=int, default=0, help=argparse.SUPPRESS)
    return parser


def child(args) -> bool:
    """Run a child process's role if this is one (the orchestrator has set its ROS setup)."""
    if not args.role:
        return False
    args.scenario = args.scenarios[0]
    args.output.write_text(json.dumps(ROLES[args.role](args)))
    return True


def main(argv=None) -> dict:
    """Run every method and scenario; print a table, write JSON."""
    args = parser().parse_args(argv)
    if child(args):
        return {}
    domain = use_domain(args.domain_id)
    machine = problem.machine()
    print(f"machine: {machine['cpu']}, {machine['cores']} cores, {load()}; ik_node of "
          f"{args.tree or 'this environment'}, packaged YAML, control_rate {args.rate:g} Hz, "
          'thread_priority '
          f"{'from the YAML' if args.thread_priority is None else args.thread_priority}, "
          f'target_point at {args.stream_rate:g} Hz, {args.callers} {args.calls} solve_ik '
          f'callers, {args.warmup:g} s warm-up, {args.duration:g} s window; ROS_DOMAIN_ID '
          f'{domain}, loopback only')
    with tempfile.TemporaryDirectory(prefix='ros_bench_') as folder:
        logs = args.logs or Path(folder)
        logs.mkdir(parents=True, exist_ok=True)
        rows = [run(Setup(args.tree, args.rate, method, scenario, args.calls,
                          args.solver_workers), args, logs)
                for method in args.methods for scenario in args.scenarios]
    print_table(rows)
    payload = {'machine': machine, 'rate_hz': args.rate, 'thread_priority': args.thread_priority,
               'duration_s': args.duration, 'warmup_s': args.warmup, 'rows': rows}
    problem.write_json(args.json, payload)
    print(f'wrote {args.json}')
    return payload


if __name__ == '__main__':
    main()

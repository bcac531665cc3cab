# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
ROS-level benchmark: the installed ik_node at 1 kHz, streamed to and queried by other processes.

Per method, over loopback DDS in a domain of its own:

* the installed ``ik_node`` (the executable ``ros2 run`` starts) with the packaged YAML, and
  ``control_rate`` and ``method`` set by ``-p``;
* a streamer process (``--role stream``) publishing ``target_point`` at the control rate
  (best effort, keep last 1): the circle start for ``--warmup`` s, so the arm gets there, then
  the paper's circle sampled at that rate for ``--duration`` s;
* a caller process (``--role call``) calling ``solve_ik`` back to back on the shared random
  targets (benchmarks/targets.py) from the seed configuration, position only, the node's
  default time budget. It waits with ``Client.call`` beside an executor spinning in a thread:
  ``spin_until_future_complete`` (rclpy 7.1) adds about 6 ms to every call on this machine;
* a baseline process (``--role baseline``, plain Python: it never initialises rclpy) with one
  thread on the node's control schedule: it waits for absolute deadlines ``start + k / rate``
  with the skip policy of the node's control loop (``_control_loop`` in node.py: a cycle starts
  within its own period or not at all) and does nothing in a cycle but note its time. It runs
  through the warm-up and the window (and BASELINE_MARGIN s beyond, as the window starts when
  the streamer's first circle target goes out) and measures nothing else. It runs under
  SCHED_FIFO at the priority the node's log says its loop thread got (``thread_priority``), so
  that both loops are scheduled alike;
* this process, taking ``joint_states`` and ``ik_status`` serialized, in batches, with the
  DDS timestamps of each message (a Python executor here would cost a whole core at 2000
  messages/s, which the node then lacks on a 2-core machine).

Measured over the ``--duration`` s window of the circle: JointState messages received against
``control_rate * duration`` (and those lost on the way, from the publication sequence
numbers); the largest gap between them; the periods the node's control loop skipped because
it was late (``ik_status.overruns``, cumulative: the last status of the window minus the
first); the node's solver time per period (``ik_status.compute_time``); solve_ik round trips
(call to response, in the caller).

Against the baseline, per method: the share of the window's ``control_rate * duration``
periods that the bare loop ran (its cycles whose system-clock time falls in the same window),
and ``node / baseline``, the node's JointState share divided by it. On a virtual machine the
hypervisor takes the CPU away, for up to some 100 ms at a time, so even the bare loop misses
periods: its shortfall is the machine's, and ``node / baseline`` below 1 what the node loses
beyond it.

Target-to-JointState latency: a JointState names the target it was computed from, because the
distance from its forward kinematics to that target equals the position error of the
``ik_status`` with the same stamp (to 1e-9 m; neighbouring circle targets differ by 0.25 mm).
Latency is the time from the streamer's publish call to the first JointState computed from
that target: ``published`` by the node (DDS source timestamp) and ``received`` here (DDS
reception timestamp). All are system-clock times of one machine. A target replaced by a newer
one before a control period took it has no JointState (the node takes the newest target once
per period); ``followed`` is the share of targets that have one.

    scripts/with_env.sh python benchmarks/ros_bench.py [--duration S] [--rate HZ] [--json PATH]
"""

import argparse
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
from geometry_msgs.msg import Point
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
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

sys.path.insert(0, str(Path(__file__).resolve().parent))
from stream_bench import load, path_targets  # noqa: E402  (benchmarks/ is not a package)
import targets as problem  # noqa: E402

PACKAGE = 'pa10_active_set_ik'
EXECUTABLE = Path(get_package_prefix(PACKAGE)) / 'lib' / PACKAGE / 'ik_node'
PARAMS_FILE = Path(get_package_share_directory(PACKAGE)) / 'config' / 'pa10.yaml'
STARTUP_TIMEOUT = 60.0     # s for a process to start and discover the node on a busy machine
POLL_PERIOD = 0.01         # s between two batches taken by the observer
MATCH_TOLERANCE = 1e-9     # m, FK distance against the reported position error
MATCH_WINDOW = 0.2         # s; older targets are not candidates for a JointState
TARGET_RATE = 0.99         # target: share of the expected JointState messages
TARGET_ROUND_TRIP_MS = 1.0  # target: solve_ik round trip p50
BASELINE_MARGIN = 1.0      # s the baseline runs past warm-up + window (a late window start)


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


# The streamer, the caller and the baseline: separate processes ---------------------------

def stream(args) -> dict:
    """Publish the circle start during the warm-up, then the circle, one target per period."""
    context, node = ros_node('ros_bench_streamer')
    publisher = node.create_publisher(
        Point, 'target_point', QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
    wait_until(lambda: publisher.get_subscription_count() > 0, 'target_point subscriber')
    messages = [Point(x=p[0], y=p[1], z=p[2])
                for p in path_targets('circle', args.rate, args.duration).tolist()]
    start = handshake()
    warmup = int(round(args.warmup * args.rate))
    published = []
    for k in range(warmup + len(messages)):
        delay = start + k / args.rate - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        if k >= warmup:
            published.append(time.time())
        publisher.publish(messages[max(k - warmup, 0)])
    node.destroy_node()
    rclpy.try_shutdown(context=context)
    return {'published': published}


def solve_ik_requests() -> list:
    """Return one SolveIK request per benchmark target, position only, from the home seed."""
    arm = ArmModel.from_urdf()
    requests = []
    for position in problem.make_targets(arm).positions.tolist():
        request = SolveIK.Request()
        request.target.pose.position = Point(x=position[0], y=position[1], z=position[2])
        request.seed = JointState(name=list(arm.joint_names),
                                  position=problem.SEED_CONFIGURATION.tolist())
        requests.append(request)
    return requests


def call(args) -> dict:
    """Call solve_ik back to back until the window ends; return every call's times."""
    context, node = ros_node('ros_bench_caller')
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    client = node.create_client(SolveIK, 'solve_ik')
    wait_until(lambda: client.wait_for_service(timeout_sec=0.1), 'solve_ik service')
    requests = solve_ik_requests()
    end = handshake() + args.warmup + args.duration
    started, round_trips, successes = [], [], []
    while time.monotonic() < end:
        request = requests[len(started) % len(requests)]
        started.append(time.time())
        begin = time.perf_counter()
        response = client.call(request, timeout_sec=10.0)
        round_trips.append(time.perf_counter() - begin)
        successes.append(bool(response and response.success))
    executor.shutdown()
    spinner.join()
    node.destroy_node()
    rclpy.try_shutdown(context=context)
    return {'started': started, 'round_trips': round_trips, 'successes': successes}


def baseline(args) -> dict:
    """
    Run a bare loop on the node's control schedule until past the window; return its cycles.

    One thread, as the node's control loop: it waits for each period's absolute start on a
    ``threading.Event`` and, when it wakes late, skips the periods already past (a cycle starts
    within its own period or not at all). A cycle only notes its system-clock time.
    """
    start = handshake()
    end = start + args.warmup + args.duration + BASELINE_MARGIN
    period = 1.0 / args.rate
    cycles, priority = [], [0]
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
            current = max(index, int((time.monotonic() - start) / period))
            if start + current * period >= end:
                return
            cycles.append(time.time())
            index = current + 1

    thread = threading.Thread(target=loop, name='baseline')
    thread.start()
    thread.join()
    return {'cycles': cycles, 'priority': priority[0]}


# The orchestrator -------------------------------------------------------------------------

class Observer:
    """joint_states and ik_status, serialized, with the DDS source and reception timestamps."""

    TOPICS = {'joint_states': JointState, 'ik_status': IKStatus}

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
        """Drain both subscriptions every POLL_PERIOD, as an executor would, without one."""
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

    def close(self):
        self._running = False
        self._thread.join(5.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def start_role(role: str, args, output: Path, priority: int) -> subprocess.Popen:
    """Start this script in ``role`` (``priority``: the baseline's); it reports 'ready'."""
    return subprocess.Popen(
        [sys.executable, __file__, '--role', role, '--output', str(output), '--rate',
         str(args.rate), '--duration', str(args.duration), '--warmup', str(args.warmup),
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


def run_method(method: str, args, folder: Path) -> dict:
    """Run the node, the streamer, the caller and the baseline for one method; measure."""
    log = folder / f'{method}_node.log'
    roles = {role: folder / f'{method}_{role}.json'
             for role in ['stream'] + ([] if args.no_solve_ik else ['call']) + ['baseline']}
    processes, observer = [], None
    try:
        with open(log, 'w') as output:
            processes.append(subprocess.Popen(
                [str(args.executable), '--ros-args', '--params-file', str(PARAMS_FILE),
                 '-p', f'control_rate:={float(args.rate)!r}', '-p', f'method:={method}',
                 *([] if args.thread_priority is None
                   else ['-p', f'thread_priority:={args.thread_priority}'])],
                stdout=output, stderr=subprocess.STDOUT,
                env={**os.environ, 'RCUTILS_LOGGING_BUFFERED_STREAM': '0'}))
        observer = Observer()
        wait_until(lambda: observer.taken['joint_states'] or processes[0].poll() is not None,
                   'first JointState')
        if processes[0].poll() is not None:
            raise RuntimeError(f'ik_node exited with {processes[0].poll()}:\n{log.read_text()}')
        priority = node_priority(log.read_text())     # logged before the first JointState
        for role, output in roles.items():
            processes.append(start_role(role, args, output, priority))
        for process, role in zip(processes[1:], roles):
            wait_ready(process, role)
        loads = [load()]
        start = time.monotonic() + 0.1
        for process in processes[1:]:
            process.stdin.write(f'{start!r}\n')
            process.stdin.flush()
        for process in processes[1:]:
            process.wait(args.warmup + args.duration + BASELINE_MARGIN + STARTUP_TIMEOUT)
            if process.returncode:
                raise RuntimeError(f'a benchmark process exited with {process.returncode}')
        time.sleep(MATCH_WINDOW)     # the last targets' JointStates are on their way
        loads.append(load())
    finally:
        for process in processes:
            stop_process(process)
        if observer:
            observer.close()
    streamed = json.loads(roles['stream'].read_text())
    called = json.loads(roles['call'].read_text()) if 'call' in roles else None
    bare = json.loads(roles['baseline'].read_text())
    row = {'method': method, 'node_thread_priority': priority,
           'load': {'before': loads[0], 'after': loads[1]},
           **analyse(args, streamed['published'], observer),
           'baseline': {**baseline_stats(args, bare['cycles'], streamed['published'][0]),
                        'thread_priority': bare['priority']}}
    row['node_vs_baseline'] = row['joint_states']['rate'] / row['baseline']['rate']
    row['solve_ik'] = called and solve_ik_stats(called, streamed['published'][0], args.duration)
    return row


def analyse(args, published, observer) -> dict:
    """Count the JointStates of the window, match them to their targets, time the node."""
    begin, end = published[0], published[0] + args.duration
    joint_states = observer.messages('joint_states')
    statuses = {(m.header.stamp.sec, m.header.stamp.nanosec): m
                for m, *_ in observer.messages('ik_status')}
    window = [(m, source, received, number) for m, source, received, number in joint_states
              if begin <= received < end]
    numbers = [number for *_, number in window]
    arrivals = np.array([received for _, _, received, _ in window])
    in_window = [statuses.get((m.header.stamp.sec, m.header.stamp.nanosec))
                 for m, *_ in window]
    in_window = [s for s in in_window if s is not None]
    if len(in_window) < 2:
        raise RuntimeError(f'{len(in_window)} JointStates with their ik_status in the window')
    overruns = [s.overruns for s in in_window]
    errors = np.array([s.position_error for s in in_window])
    expected = int(round(args.rate * args.duration))
    return {
        'joint_states': {'expected': expected, 'received': len(window),
                         'rate': len(window) / expected,
                         'lost': int(numbers[-1] - numbers[0] + 1 - len(numbers)),
                         'largest_gap_ms': float(np.diff(arrivals).max() * 1e3),
                         'overruns': int(max(overruns) - min(overruns))},
        'stream': {'published': len(published),
                   'publish_interval_ms': stats_ms(np.diff(published))},
        'node_compute_ms': stats_ms([s.compute_time for s in in_window]),
        'node_iterations': {**problem.percentiles([s.iterations for s in in_window]),
                            'max': int(max(s.iterations for s in in_window))},
        'node_error_m': {'max': float(errors.max()), 'rms': float(np.sqrt(np.mean(errors ** 2))),
                         'converged_rate': float(np.mean([s.converged for s in in_window]))},
        'latency': latencies(np.array(published), joint_states, statuses, args)}


def latencies(published, joint_states, statuses, args) -> dict:
    """Match every JointState to the target it was computed from; return the latencies."""
    arm = ArmModel.from_urdf()
    circle = path_targets('circle', args.rate, args.duration)
    sent, received, ambiguous = {}, {}, 0
    for msg, source, arrival, _ in joint_states:
        status = statuses.get((msg.header.stamp.sec, msg.header.stamp.nanosec))
        if status is None:
            continue
        # Target 0 is also the warm-up target: only later ones identify their JointState.
        first = max(1, int(np.searchsorted(published, source - MATCH_WINDOW)))
        last = int(np.searchsorted(published, source))
        distances = np.linalg.norm(circle[first:last] - arm.position(np.array(msg.position)),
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


def baseline_stats(args, cycles, begin) -> dict:
    """Count the bare loop's cycles within the window; the share of the expected periods."""
    times = np.array(cycles)
    times = times[(times >= begin) & (times < begin + args.duration)]
    expected = int(round(args.rate * args.duration))
    if len(times) < 2:
        raise RuntimeError(f'the baseline loop ran {len(times)} cycles in the window')
    return {'expected': expected, 'ran': len(times), 'rate': len(times) / expected,
            'largest_gap_ms': float(np.diff(times).max() * 1e3)}


def solve_ik_stats(called, begin, duration) -> dict:
    """Count the calls started within the window; their success rate and round trips."""
    started = np.array(called['started'])
    calls = (started >= begin) & (started < begin + duration)
    return {'calls': int(calls.sum()),
            'success_rate': float(np.mean(np.array(called['successes'])[calls])),
            'round_trip_ms': stats_ms(np.array(called['round_trips'])[calls])}


def print_table(rows):
    """Print one line per method, then the node against the baseline and the targets."""
    print(f"{'method':8} {'JointStates':>11} {'rate':>7} {'base':>7} {'n/base':>6} "
          f"{'ovr':>5} {'lost':>4} {'gap ms':>6} "
          f"{'follow':>6} {'pub p50':>7} {'pub p99':>7} {'rx p50':>6} {'rx p99':>6} "
          f"{'calls':>5} {'succ':>6} {'rt p50':>6} {'rt p99':>6} {'cmp p50':>7} "
          f"{'cmp p99':>7} {'load':>4}")
    for row in rows:
        js, lat, srv, base = (row['joint_states'], row['latency'], row['solve_ik'],
                              row['baseline'])
        pub, rec, compute = lat['published_ms'], lat['received_ms'], row['node_compute_ms']
        service = f"{'(no solve_ik calls)':>33}"
        if srv:
            rtt = srv['round_trip_ms']
            service = (f"{srv['calls']:5d} {srv['success_rate']:6.1%} {rtt['median']:6.2f} "
                       f"{rtt['p99']:6.1f}")
        print(f"{row['method']:8} {js['received']:5d}/{js['expected']:<5d} {js['rate']:7.2%} "
              f"{base['rate']:7.2%} {row['node_vs_baseline']:6.3f} {js['overruns']:5d} "
              f"{js['lost']:4d} {js['largest_gap_ms']:6.1f} {lat['followed']:6.1%} "
              f"{pub['median']:7.2f} {pub['p99']:7.2f} {rec['median']:6.2f} {rec['p99']:6.2f} "
              f"{service} {compute['median'] * 1e3:5.0f}us {compute['p99'] * 1e3:5.0f}us "
              f"{row['load']['before']['load_average'][0]:4.1f}")
    print('base: periods a bare loop on the same schedule ran in the same window (a separate '
          'process); n/base: rate / base; ovr: periods the node skipped (ik_status.overruns)')
    print('pub/rx: target published -> first JointState computed from it, published by the '
          'node / received here (ms); rt: solve_ik round trip (ms); cmp: ik_status.compute_time')
    for row in rows:
        js, base = row['joint_states'], row['baseline']
        print(f"{row['method']}: JointStates {js['rate']:.2%} of the expected, the bare loop "
              f"{base['rate']:.2%} of its periods (largest gap {base['largest_gap_ms']:.1f} ms): "
              f"node / baseline {row['node_vs_baseline']:.3f}; {js['overruns']} periods "
              f"skipped by the node; SCHED_FIFO priority of the node's loop "
              f"{row['node_thread_priority']}, of the bare loop {base['thread_priority']} "
              '(0: normal scheduling)')
    for row in rows:
        held = row['joint_states']['rate'] >= TARGET_RATE
        verdict = f"JointStates >= {TARGET_RATE:.0%}: {'met' if held else 'NOT met'}"
        if row['solve_ik']:
            fast = row['solve_ik']['round_trip_ms']['median'] <= TARGET_ROUND_TRIP_MS
            verdict += (f'; solve_ik round trip p50 <= {TARGET_ROUND_TRIP_MS:g} ms: '
                        f"{'met' if fast else 'NOT met'}")
        print(f"{row['method']}: {verdict}")


ROLES = {'stream': stream, 'call': call, 'baseline': baseline}   # the child processes


def main(argv=None) -> dict:
    """Run every method; print a table, write JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--duration', type=float, default=10.0, help='s of measurement')
    parser.add_argument('--warmup', type=float, default=3.0, help='s before the window')
    parser.add_argument('--rate', type=float, default=1000.0, help='Hz, control and stream')
    parser.add_argument('--methods', nargs='+', choices=list(Method), default=list(Method))
    parser.add_argument('--thread-priority', type=int,
                        help="the node's thread_priority (SCHED_FIFO control loop; 0 = off; "
                        "default: the YAML's)")
    parser.add_argument('--no-solve-ik', action='store_true',
                        help='no caller process: what the service costs the control loop')
    parser.add_argument('--executable', type=Path, default=EXECUTABLE,
                        help='ik_node to run (default: the installed one)')
    parser.add_argument('--logs', type=Path, help='keep the node logs here (default: deleted)')
    parser.add_argument('--json', type=Path, default=Path('bench_output/ros_bench.json'))
    parser.add_argument('--domain-id', type=int,
                        help='ROS_DOMAIN_ID (default: one no other process here has claimed)')
    parser.add_argument('--role', choices=ROLES, help=argparse.SUPPRESS)
    parser.add_argument('--output', type=Path, help=argparse.SUPPRESS)
    parser.add_argument('--priority', type=int, default=0, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.role:      # a child process: the orchestrator has set its ROS environment
        args.output.write_text(json.dumps(ROLES[args.role](args)))
        return {}
    domain = use_domain(args.domain_id)
    machine = problem.machine()
    print(f"machine: {machine['cpu']}, {machine['cores']} cores, {load()}; ik_node "
          f'{args.executable}, packaged YAML, control_rate {args.rate:g} Hz, thread_priority '
          f"{'from the YAML' if args.thread_priority is None else args.thread_priority}, "
          'target_point at '
          f'{args.rate:g} Hz, {args.warmup:g} s warm-up, {args.duration:g} s window; '
          f'ROS_DOMAIN_ID {domain}, loopback only')
    with tempfile.TemporaryDirectory(prefix='ros_bench_') as folder:
        logs = args.logs or Path(folder)
        logs.mkdir(parents=True, exist_ok=True)
        rows = [run_method(method, args, logs) for method in args.methods]
    print_table(rows)
    payload = {'machine': machine, 'rate_hz': args.rate, 'thread_priority': args.thread_priority,
               'duration_s': args.duration, 'warmup_s': args.warmup,
               'solve_ik_calls': not args.no_solve_ik, 'rows': rows}
    problem.write_json(args.json, payload)
    print(f'wrote {args.json}')
    return payload


if __name__ == '__main__':
    main()

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The executor's load: what the node's executor thread spends, per wake, under each input.

Two built source trees (``--before``, ``--after``, default this one) interleaved over
``--rounds``. A run is one process in a tree's environment holding that tree's ``IKNode``
(its packaged YAML, 1 kHz, the control loop started as ``ik_node`` starts it) and an executor
spun by this script's thread, so that the thread's CPU time (``time.thread_time``) and its
wakes (``spin_once`` calls that returned) are counted; beside it, one load process for
``--seconds``:

* ``stream``: ``target_point`` at 1 kHz (best effort), moving between two reachable points;
* ``rejected``: ``target_point`` at 1 kHz, every one NaN (each is refused and warned about,
  at most once a second);
* ``calls``: one client calling ``solve_ik`` back to back (reachable targets, the home seed).

Where a tree's control loop takes the targets itself, the first two loads leave its executor
only its timers to run (the warnings' log among them).

Prints per run and as medians over the rounds: the executor's CPU per wake (ms) and its share
of a core, the whole process's share of a core (the loop and the workers' pipe threads
included) and the periods the control loop skipped.

    scripts/with_env.sh python benchmarks/executor_bench.py --before TREE [--after TREE]
        [--rounds N] [--seconds S] [--loads stream rejected calls] [--json PATH]
"""

import argparse
import itertools
import json
import math
import os
from pathlib import Path
import resource
import subprocess
import sys
import threading
import time

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import ros_bench  # noqa: E402, I100  (benchmarks/ is not a package)
import targets as problem  # noqa: E402

LOADS = ('stream', 'rejected', 'calls')
RATE = 1000.0               # Hz: the control rate, and the stream's
SETTLE = 2.0                # s between the node's start and the load's


def node_run(args) -> dict:
    """Hold this tree's IKNode and spin its executor while the load runs; return the counts."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from pa10_active_set_ik.ros.main import SWITCH_INTERVAL
    from pa10_active_set_ik.ros.node import IKNode
    rclpy.init(args=['executor_bench', '--ros-args', '--params-file',
                     str(ros_bench.PARAMS_FILE), '-p', f'control_rate:={RATE!r}'])
    sys.setswitchinterval(SWITCH_INTERVAL)
    node = IKNode()
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    node.start()
    counts = {}

    def spin(seconds: float, key: str) -> None:
        cpu, wakes, end = time.thread_time(), 0, time.monotonic() + seconds
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
            wakes += 1
        counts[key] = (time.thread_time() - cpu, wakes)

    spin(SETTLE, 'settle')
    load = subprocess.Popen([sys.executable, __file__, '--role', args.load,
                             '--seconds', repr(args.seconds)])
    usage, skipped = resource.getrusage(resource.RUSAGE_SELF), node._overruns
    window = args.seconds + 1.0             # the load's discovery and its end inside it
    spinner = threading.Thread(target=spin, args=(window, 'load'))
    spinner.start()
    spinner.join()
    after = resource.getrusage(resource.RUSAGE_SELF)
    load.wait()
    cpu, wakes = counts['load']
    result = {'executor_ms_per_wake': cpu / wakes * 1e3, 'wakes': wakes,
              'executor_core': cpu / window,
              'process_core': (after.ru_utime + after.ru_stime - usage.ru_utime
                               - usage.ru_stime) / window,
              'skipped': node._overruns - skipped}
    print(json.dumps(result), flush=True)
    node.stop()
    os._exit(0)


def load_run(args) -> None:
    """Publish targets, good or NaN, or call solve_ik, for ``args.seconds``."""
    import rclpy
    from geometry_msgs.msg import Point
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    context, node, executor, spinner, client = ros_bench.client_node('executor_bench_load')
    end = time.monotonic() + args.seconds
    if args.role == 'calls':
        ros_bench.wait_until(lambda: client.wait_for_service(timeout_sec=0.1), 'solve_ik')
        requests = ros_bench.solve_ik_requests()
        for k in itertools.count():
            if time.monotonic() > end:
                break
            client.call(requests[k % len(requests)], timeout_sec=10.0)
    else:
        publisher = node.create_publisher(
            Point, 'target_point', QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
        ros_bench.wait_until(lambda: publisher.get_subscription_count() > 0, 'target_point')
        start = time.monotonic()
        for k in itertools.count():
            if time.monotonic() > end:
                break
            side = (k // 1000) % 2
            publisher.publish(Point(x=math.nan) if args.role == 'rejected'
                              else Point(x=0.3, y=0.1 + 0.05 * side, z=0.5))
            time.sleep(max(0.0, start + (k + 1) / RATE - time.monotonic()))
    ros_bench.close_client(context, node, executor, spinner)
    rclpy.try_shutdown()


def run(tree: Path, load: str, seconds: float) -> dict:
    """Run ``tree``'s node under ``load``; return what it printed."""
    output = subprocess.run(
        [sys.executable, __file__, '--role', 'node', '--load', load, '--seconds', repr(seconds)],
        env=ros_bench.tree_environment(tree), stdout=subprocess.PIPE, text=True, check=True,
        timeout=ros_bench.STARTUP_TIMEOUT + seconds).stdout
    return json.loads(output.strip().splitlines()[-1])


def main() -> None:
    """Interleave the two trees over the rounds; print every run and the medians."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--before', type=Path, help='a built source tree')
    parser.add_argument('--after', type=Path, default=Path(__file__).resolve().parents[1])
    parser.add_argument('--rounds', type=int, default=3)
    parser.add_argument('--seconds', type=float, default=5.0)
    parser.add_argument('--loads', nargs='+', choices=LOADS, default=list(LOADS))
    parser.add_argument('--json', type=Path, default=Path('bench_output/executor_bench.json'))
    parser.add_argument('--role', choices=('node', *LOADS), help=argparse.SUPPRESS)
    parser.add_argument('--load', choices=LOADS, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.role == 'node':
        return node_run(args)
    if args.role is not None:
        return load_run(args)
    if args.before is None:
        parser.error('--before is required')
    domain = ros_bench.use_domain(None)
    machine = problem.machine()
    print(f"machine: {machine['cpu']}, {machine['cores']} cores, {ros_bench.load()}; "
          f'{args.seconds:g} s a run; ROS_DOMAIN_ID {domain}')
    rows = {(name, load): [] for name in ('before', 'after') for load in args.loads}
    for k in range(args.rounds):
        for name in (('before', 'after') if k % 2 == 0 else ('after', 'before')):
            for load in args.loads:
                row = run(getattr(args, name), load, args.seconds)
                rows[name, load].append(row)
                print(f'round {k + 1} {name:6} {load:8}: ' + ', '.join(
                    f'{key} {value:.4g}' for key, value in row.items()), flush=True)
    for (name, load), runs in rows.items():
        print(f'{name:6} {load:8} medians: ' + ', '.join(
            f'{key} {np.median([r[key] for r in runs]):.4g}' for key in runs[0]))
    problem.write_json(args.json, {'machine': machine, 'seconds': args.seconds,
                                   'rows': {f'{n} {load}': r for (n, load), r in rows.items()},
                                   'load': ros_bench.load()})


if __name__ == '__main__':
    main()

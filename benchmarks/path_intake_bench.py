# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Long target_paths through the node: what their arrival and their trajectory cost the loop.

Two built source trees (``--before``, ``--after``, default this one) interleaved over
``--rounds``: for each, the ik_node of the tree with its packaged YAML at 1 kHz (acceleration
limits on, the control loop at SCHED_FIFO 50), and one serialized ``target_path`` of
``--poses`` poses of the slow circle over ``--seconds`` s (``ros_bench.path_message``),
published once the node runs. Measured from the node's own messages, taken serialized by
``ros_bench.Observer``:

* acceptance: from the publish call to the DDS source time of the first ``ik_status`` in path
  mode (the path's first period);
* skipped periods (``ik_status.overruns``, cumulative) from the last status before the publish
  to the first status of the path: the arrival; and over the second after the
  ``joint_trajectory`` of the solved path was published: its publication;
* the longest gap between two ``joint_states`` (DDS source times) from the publish to the end.

    scripts/with_env.sh python benchmarks/path_intake_bench.py --before TREE [--after TREE]
        [--rounds N] [--poses N] [--seconds S] [--json PATH]
"""

import argparse
from pathlib import Path
import subprocess
import sys
import time

import numpy as np
from rclpy.qos import QoSProfile, ReliabilityPolicy

sys.path.insert(0, str(Path(__file__).resolve().parent))
import ros_bench  # noqa: E402, I100  (benchmarks/ is not a package)
from ros_bench import Calls, Scenario, Setup  # noqa: E402
import targets as problem  # noqa: E402

RATE = 1000.0
AFTER_TRAJECTORY = 1.0      # s of the loop watched after the trajectory's publication
PATH_MODE = 3               # IKStatus.MODE_PATH


def run(tree: Path, raw: bytes, seconds: float) -> dict:
    """Start ``tree``'s node, send it the path ``raw``; return what its messages show."""
    command, environment = ros_bench.node_command(
        Setup(tree, RATE, 'coupled', Scenario.PATH, Calls.REACHABLE), None)
    node = subprocess.Popen(command, env=environment, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    observer = ros_bench.Observer()
    try:
        publisher = observer.node.create_publisher(
            ros_bench.PathMessage, 'target_path',
            QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))
        ros_bench.wait_until(lambda: observer.taken['ik_status']
                             and publisher.get_subscription_count() > 0, 'the node')
        time.sleep(1.0)                       # its start-up's late periods behind it
        sent = time.time()
        publisher.publish(raw)
        deadline = time.monotonic() + seconds + ros_bench.PATH_ALLOWANCE
        ros_bench.wait_until(lambda: observer.taken['joint_trajectory'], 'the trajectory',
                             deadline - time.monotonic())
        time.sleep(AFTER_TRAJECTORY)
        return measure(observer, sent)
    finally:
        observer.close()
        ros_bench.stop_process(node)


def measure(observer, sent: float) -> dict:
    """Return acceptance, skipped periods and the longest gap from the taken messages."""
    statuses = [(msg.mode, msg.overruns, source)
                for msg, source, _, _ in observer.messages('ik_status')]
    before = [overruns for _, overruns, source in statuses if source < sent][-1]
    first = next((overruns, source) for mode, overruns, source in statuses
                 if mode == PATH_MODE and source >= sent)
    published = observer.source_times('joint_trajectory')[0]
    around = [overruns for _, overruns, source in statuses
              if published <= source <= published + AFTER_TRAJECTORY]
    times = np.array([t for t in observer.source_times('joint_states') if t >= sent])
    return {'acceptance_s': first[1] - sent, 'skipped_at_arrival': first[0] - before,
            'skipped_after_trajectory': around[-1] - around[0],
            'longest_gap_ms': float(np.diff(times).max() * 1e3),
            'trajectory_after_s': published - sent}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--before', type=Path, required=True, help='a built source tree')
    parser.add_argument('--after', type=Path, default=Path(__file__).resolve().parents[1])
    parser.add_argument('--rounds', type=int, default=3)
    parser.add_argument('--poses', type=int, default=100_000)
    parser.add_argument('--seconds', type=float, default=10.0, help="the path's duration")
    parser.add_argument('--json', type=Path, default=Path('bench_output/path_intake.json'))
    args = parser.parse_args()
    domain = ros_bench.use_domain(None)
    machine = problem.machine()
    print(f"machine: {machine['cpu']}, {machine['cores']} cores, {ros_bench.load()}; "
          f'{args.poses} poses over {args.seconds:g} s at {RATE:g} Hz; ROS_DOMAIN_ID {domain}')
    raw = ros_bench.path_message(args.poses / args.seconds, args.poses)
    rows = {'before': [], 'after': []}
    for k in range(args.rounds):
        for name in (('before', 'after') if k % 2 == 0 else ('after', 'before')):
            row = run(getattr(args, name), raw, args.seconds)
            rows[name].append(row)
            print(f'round {k + 1} {name:6}: ' + ', '.join(
                f'{key} {value:.4g}' for key, value in row.items()), flush=True)
    for name, runs in rows.items():
        print(f'{name:6} medians: ' + ', '.join(
            f'{key} {np.median([r[key] for r in runs]):.4g}' for key in runs[0]))
    problem.write_json(args.json, {'machine': machine, 'poses': args.poses,
                                   'seconds': args.seconds, 'rows': rows,
                                   'load': ros_bench.load()})


if __name__ == '__main__':
    main()

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
A path solved in the path worker: what taking its samples costs the node's process.

A ``PathPlan`` with the ``PathWorker`` of the packaged configuration, played as the control
loop plays it (one ``take`` per period, on schedule, in this process); the process's CPU time
over the playback is what the node's interpreter spends on the samples and the playback
(the worker's own time is not in it). ``--trees`` runs each given source tree's package in
turn, interleaved over ``--rounds``.

    scripts/with_env.sh python benchmarks/path_worker_bench.py [--trees A B] [--rounds N]
"""

import argparse
import os
from pathlib import Path
import subprocess
import sys
import time

import numpy as np

RATES = {1000.0: 8000, 100.0: 1000}        # control rate Hz: path samples
RADIUS = 0.1                               # m: a horizontal circle from the start's tip


def play(rate: float, samples: int) -> str:
    """Play one path at ``rate``; return its figures as one line."""
    from pa10_active_set_ik.ros.files import load_config, load_values
    from pa10_active_set_ik.ros.path_plan import PathJob, PathOutcome, PathPlan
    from pa10_active_set_ik.ros.workers import close_all, PathWorker
    config = load_config(overrides={'control_rate': rate})
    paths = PathWorker(load_values(overrides={'control_rate': rate}))
    time.sleep(2.0)                        # the fork server's imports
    q0 = config.initial_positions
    angle = np.linspace(0.0, 2 * np.pi * samples / (3.0 * rate), samples)
    targets = config.model.position(q0) + RADIUS * np.column_stack(
        [np.cos(angle) - 1, np.sin(angle), 0 * angle])
    plan = PathPlan(config.make_solver(), PathJob(targets, None, config.period, q0),
                    solver=paths)
    plan.solve_first()
    wall, cpu = time.monotonic(), time.process_time()
    plan.start()
    index, due = 0, time.monotonic()
    while plan.take(index, budget=config.period) is not None:
        index += 1
        due += config.period
        time.sleep(max(due - time.monotonic(), 0.0))
    wall, cpu = time.monotonic() - wall, time.process_time() - cpu
    plan.end(PathOutcome.SUCCEEDED, played=True)
    close_all([paths])
    return (f'{rate:g} Hz | {index} | {wall:.2f} | {cpu:.2f} | {100 * cpu / wall:.1f} % | '
            f'{plan.catch_ups} |')


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--trees', nargs='*', type=Path, default=[],
                        help='source trees to compare (default: this one only)')
    parser.add_argument('--rounds', type=int, default=2)
    parser.add_argument('--one', nargs=2, type=float, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        print(play(args.one[0], int(args.one[1])), flush=True)
        return 0
    trees = args.trees or [Path(__file__).resolve().parent.parent]
    print(f'load average {os.getloadavg()[0]:.2f}\n')
    print('| tree | rate | samples played | wall s | process CPU s | CPU / wall | late samples |')
    print('| --- | --- | --- | --- | --- | --- | --- |')
    for _ in range(args.rounds):
        for rate, samples in RATES.items():
            for tree in trees:
                environment = {**os.environ, 'PYTHONPATH': os.pathsep.join(
                    [str(tree.resolve()), os.environ.get('PYTHONPATH', '')])}
                line = subprocess.run(      # in the tree: see ros_bench.py's node
                    [sys.executable, __file__, '--one', str(rate), str(samples)], cwd=tree,
                    env=environment, check=True, capture_output=True, text=True).stdout
                print(f'| {tree.name} | {line.strip().splitlines()[-1]}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The work of the seven-arm table's solves without a time budget: iterations and rejected steps.

The same targets, seeds and settings as ``interleaved.py``'s rows of ours (arms.SCENARIOS,
``method='coupled'``, arms.COUNT targets), with no time budget, so that every figure is
deterministic: it depends on the solver, not on the machine or its load. A solve's work is
counted as its iterations plus its rejected steps; the tail of that count is where the 5 ms
budget stops solves. Prints, per arm, task and seeds, the percentiles, how many solves take
more than 60 / 90 / 120 units, and the longest ones (target index, units, restarts).

    scripts/with_env.sh python benchmarks/solve_work.py [--arms A,B] [--tasks 6,3] [--tree PATH]

``--tree`` is the source tree of the package to measure (default: this one; another commit's
``git worktree`` to compare), as in ``interleaved.py``.
"""

import argparse
from pathlib import Path
import sys

import numpy as np

HERE = Path(__file__).resolve().parent
THRESHOLDS = (60, 90, 120)     # units of work
LONGEST = 6                    # the longest solves listed per row


def main(argv=None) -> None:
    """Solve every target of each arm once per task and seeds; print the work's tail."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--arms', default=None)
    parser.add_argument('--tasks', default='6,3')
    parser.add_argument('--tree', type=Path, default=HERE.parent)
    args = parser.parse_args(argv)
    sys.path[:0] = [str(HERE), str(args.tree.resolve())]
    import arms
    from pa10_active_set_ik import ActiveSetIK
    import solve_bench
    names = args.arms.split(',') if args.arms else [solve_bench.PA10] + [a.name
                                                                         for a in arms.ARMS]
    print(f'{"arm":16} {"task":4} {"seeds":6} {"p50":>4} {"p90":>5} {"p99":>6} {"max":>5} '
          + ' '.join(f'>{t:<3}' for t in THRESHOLDS) + '  longest (target, units, restarts)')
    for name in names:
        arm, target_set, *_ = solve_bench.arm_problem(name, arms.COUNT)
        for task in args.tasks.split(','):
            full_pose = task == '6'
            for scenario in arms.SCENARIOS:
                ik = ActiveSetIK(arm, solve_bench.settings_for('coupled', full_pose, None,
                                                               scenario))
                work, restarts = [], []
                for position, rotation, seed in zip(target_set.positions, target_set.rotations,
                                                    target_set.seeds_for(scenario)):
                    result = ik.solve(position, seed, rotation if full_pose else None)
                    if not result.converged:
                        raise SystemExit(f'{name} {task}-D: a reachable target not solved')
                    work.append(result.iterations + result.backtracks)
                    restarts.append(result.restarts)
                units = np.array(work)
                longest = np.argsort(-units, kind='stable')[:LONGEST]
                p50, p90, p99 = np.percentile(units, (50, 90, 99))
                print(f'{name[:16]:16} {task}-D  {scenario.seeds:6} {p50:4.0f} {p90:5.1f} '
                      f'{p99:6.1f} {units.max():5d} '
                      + ' '.join(f'{int((units > t).sum()):4d}' for t in THRESHOLDS) + '  '
                      + ' '.join(f'({k}, {units[k]}, {restarts[k]})' for k in longest),
                      flush=True)


if __name__ == '__main__':
    main()

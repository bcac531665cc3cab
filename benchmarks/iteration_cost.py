# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Instructions per iteration of single-point solves, by callgrind: stable on a busy machine.

Solves a fixed batch (the first ``--count`` targets of targets.py on the PA-10, or on
``--arm``, one of arms.py's chains, ``coupled``, 1e-5 m / 1e-4 rad, ``orientation_weight`` 0.3
for 6-D, no time budget, so the work is deterministic) ``--repeat`` times, with the garbage
collector off while it runs (a collection's cost would land on whichever solve it falls in).
With ``--callgrind`` the script runs itself twice under ``valgrind --tool=callgrind``, with and
without the solves, and prints the difference per iteration and per solve; without, it prints
wall-clock times.

    scripts/with_env.sh python benchmarks/iteration_cost.py TASK SEEDS [--callgrind]
        [--tree PATH] [--arm NAME] [--count N] [--repeat R]

TASK is 3 or 6, SEEDS home or random (an ``--arm``'s home: the middle of its ranges);
``--tree`` a source tree of the package to measure instead of the installed one (another
commit's ``git worktree``, also from before the package's ``ik/`` layout).
"""

import argparse
import gc
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

import numpy as np


def solver_api():
    """Return (ActiveSetIK, ArmModel, SolverSettings) of whichever layout is on the path."""
    try:
        from pa10_active_set_ik import ActiveSetIK, ArmModel, SolverSettings
    except ImportError:         # the layout before the package's ik/ core
        from pa10_active_set_ik.kinematics import ArmModel
        from pa10_active_set_ik.solver import ActiveSetIK, SolverSettings
    return ActiveSetIK, ArmModel, SolverSettings


def solve_batch(args) -> None:
    """Solve the batch ``args.repeat`` times; print iterations (and times)."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import targets as problem
    ActiveSetIK, ArmModel, SolverSettings = solver_api()
    if args.arm is None:
        arm, home = ArmModel.from_urdf(), problem.SEED_CONFIGURATION
    else:
        arm, home = chain(args.arm, ArmModel)
    target_set = problem.make_targets(arm, args.count)
    seeds = target_set.seeds if args.seeds == 'random' else np.tile(home, (args.count, 1))
    settings = SolverSettings(method='coupled', position_tolerance=1e-5,
                              orientation_tolerance=1e-4, max_iterations=20000,
                              orientation_weight=0.3 if args.task == 6 else 0.0)
    ik = ActiveSetIK(arm, settings)
    calls = [(p, r if args.task == 6 else None, q)
             for p, r, q in zip(target_set.positions, target_set.rotations, seeds)]
    gc.collect()
    gc.disable()
    if args.no_solves:
        return
    start, iterations = time.perf_counter(), 0
    for _ in range(args.repeat):
        for position, rotation, seed in calls:
            iterations += ik.solve(position, seed, rotation).iterations
    elapsed = time.perf_counter() - start
    print(f'iterations {iterations}')
    print(f'wall clock: {elapsed / (args.count * args.repeat) * 1e6:.1f} us per solve, '
          f'{elapsed / max(iterations, 1) * 1e6:.2f} us per iteration')


def chain(name: str, arm_model: type) -> tuple:
    """Return the ArmModel of arms.py's arm ``name`` and its home seed, mid-range."""
    import arms
    spec = {arm.name: arm for arm in arms.ARMS}.get(name)
    if spec is None:
        raise SystemExit(f'--arm must be one of {[arm.name for arm in arms.ARMS]}')
    model = arm_model.from_urdf_string(arms.chain_urdf(spec), spec.base, spec.tip)
    return model, 0.5 * (model.lower + model.upper)


def instructions(argv: list, environment: dict) -> tuple[int, str]:
    """Return the instruction count of this script run with ``argv`` under callgrind."""
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / 'callgrind.out'
        run = subprocess.run(['valgrind', '--tool=callgrind', f'--callgrind-out-file={out}',
                              sys.executable, __file__, *argv], env=environment,
                             capture_output=True, text=True, check=True)
        for line in out.read_text().splitlines():
            if line.startswith(('summary:', 'totals:')):
                return int(line.split()[1]), run.stdout
    raise SystemExit('callgrind wrote no totals')


def main(argv=None) -> None:
    """Measure, under callgrind or by the clock."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('task', type=int, choices=(3, 6))
    parser.add_argument('seeds', choices=('home', 'random'))
    parser.add_argument('--count', type=int, default=300)
    parser.add_argument('--repeat', type=int, default=3)
    parser.add_argument('--tree', type=Path)
    parser.add_argument('--arm')
    parser.add_argument('--callgrind', action='store_true')
    parser.add_argument('--no-solves', action='store_true', help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.tree is not None:
        sys.path.insert(0, str(args.tree.resolve()))
    if not args.callgrind:
        solve_batch(args)
        return
    # The same interpreter state in both runs: a fixed hash seed, no re-execution by the ROS
    # wheels' bootstrapper (the solver needs none of their libraries), and no OpenBLAS worker
    # threads, whose busy waits callgrind counts as they happen to be scheduled (tens of
    # millions of instructions either way: more than a small batch's solves).
    environment = {**os.environ, 'PYTHONHASHSEED': '0', '_ROS_WHEELS_BOOTSTRAP_COMPLETE': '1',
                   'OPENBLAS_NUM_THREADS': '1'}
    forwarded = [str(args.task), args.seeds, '--count', str(args.count), '--repeat',
                 str(args.repeat)]
    for option, value in (('--tree', args.tree), ('--arm', args.arm)):
        forwarded += [] if value is None else [option, str(value)]
    with_solves, printed = instructions(forwarded, environment)
    without, _ = instructions(forwarded + ['--no-solves'], environment)
    iterations = int(printed.split('iterations ')[1].split()[0])
    solves = with_solves - without
    print(f'{args.task}-D {args.seeds}: {solves} instructions, {iterations / args.repeat:.0f} '
          f'iterations per batch; {solves / max(iterations, 1):,.0f} per iteration, '
          f'{solves / (args.count * args.repeat):,.0f} per solve')


if __name__ == '__main__':
    main()

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Single-point IK benchmark of ActiveSetIK on the shared target set (benchmarks/targets.py).

Success is checked independently of the solver's own flag: forward kinematics of the answer
within 1e-4 m (and 1e-3 rad for 6-D) and every joint inside its limits.

    scripts/with_env.sh python benchmarks/solve_bench.py [--count N] [--json PATH]
"""

import argparse
import dataclasses
import itertools
from pathlib import Path
import sys
import time

import numpy as np
from pa10_active_set_ik import ActiveSetIK, ArmModel, Method, SolverSettings

sys.path.insert(0, str(Path(__file__).resolve().parent))
import targets as problem  # noqa: E402  (the benchmarks folder is not a package)

ORIENTATION_WEIGHT = 0.3   # m^2/rad^2 for the 6-D runs
MAX_ITERATIONS = 20000     # ends the runs without a time budget


def rotation_angle(a, b) -> float:
    """Return the angle (rad) of the rotation between a and b."""
    return float(np.arccos(np.clip((np.trace(a.T @ b) - 1) / 2, -1.0, 1.0)))


def run(arm, settings, target_set, full_pose, scenario) -> dict:
    """Solve every target once; return success, violations, iterations and times."""
    ik = ActiveSetIK(arm, settings)
    times, iterations, successes, violations = [], [], 0, 0
    for position, rotation, seed in zip(target_set.positions, target_set.rotations,
                                        target_set.seeds_for(scenario)):
        start = time.perf_counter()
        result = ik.solve(position, seed, rotation if full_pose else None)
        times.append(time.perf_counter() - start)
        iterations.append(result.iterations)
        pose = arm.pose(result.q)
        inside = arm.within_limits(result.q)
        violations += not inside
        reached = np.linalg.norm(pose[:3, 3] - position) <= scenario.position_tolerance
        if full_pose:
            reached &= rotation_angle(pose[:3, :3], rotation) <= scenario.orientation_tolerance
        successes += bool(reached and inside)
    times_ms = np.array(times) * 1e3
    return {'success_rate': successes / len(times), 'limit_violations': violations,
            'iterations': problem.percentiles(iterations),
            'time_ms': problem.percentiles(times_ms),
            'us_per_iteration': float(np.sum(times) / max(np.sum(iterations), 1) * 1e6)}


def settings_for(method: str, full_pose: bool, budget, scenario) -> SolverSettings:
    """Return the benchmark settings: the scenario's tolerances, paper gains, ``budget`` s."""
    return SolverSettings(method=method, q_gain=1.0, learning_rate=0.5,
                          position_tolerance=scenario.position_tolerance,
                          orientation_tolerance=scenario.orientation_tolerance,
                          max_iterations=MAX_ITERATIONS, time_budget=budget,
                          orientation_weight=ORIENTATION_WEIGHT if full_pose else 0.0)


def main(argv=None) -> dict:
    """Run every method in 3-D and 6-D, print a table, write JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--count', type=int, default=problem.COUNT)
    parser.add_argument('--json', type=Path, default=Path('bench_output/solve_bench.json'))
    parser.add_argument('--no-unbudgeted', action='store_true',
                        help='skip the runs without a time budget')
    args = parser.parse_args(argv)
    arm = ArmModel.from_urdf()
    target_set = problem.make_targets(arm, args.count)
    machine = problem.machine()
    print(f"machine: {machine['cpu']}, {machine['cores']} cores; {args.count} targets, "
          f'home seed {problem.SEED_CONFIGURATION.tolist()} or random seeds')
    rows = []
    print(f"{'method':8} {'task':4} {'scenario':22} {'budget':>7} {'success':>8} {'viol':>5} "
          f"{'iter p50':>9} {'ms p50':>8} {'ms p90':>8} {'ms p99':>8} {'us/iter':>8}")
    runs = [(method, full_pose, problem.TIME_BUDGET, scenario) for method, full_pose, scenario
            in itertools.product(tuple(Method), (False, True), problem.SCENARIOS)]
    if not args.no_unbudgeted:      # the default scenario without a budget, as a reference
        runs += [(method, full_pose, None, problem.SCENARIOS[0])
                 for method, full_pose in itertools.product(tuple(Method), (False, True))]
    for method, full_pose, budget, scenario in runs:
        settings = settings_for(method, full_pose, budget, scenario)
        row = {'method': method, 'task': '6-D' if full_pose else '3-D',
               'scenario': scenario.label, 'budget_ms': None if budget is None else budget * 1e3,
               'settings': dataclasses.asdict(settings),
               **run(arm, settings, target_set, full_pose, scenario)}
        rows.append(row)
        t = row['time_ms']
        label = 'none' if budget is None else f'{budget * 1e3:g} ms'
        print(f"{method:8} {row['task']:4} {scenario.label:22} {label:>7} "
              f"{row['success_rate']:8.1%} "
              f"{row['limit_violations']:5d} {row['iterations']['median']:9.0f} "
              f"{t['median']:8.3f} {t['p90']:8.3f} {t['p99']:8.3f} "
              f"{row['us_per_iteration']:8.1f}")
    payload = {'machine': machine, 'count': args.count, 'rows': rows}
    problem.write_json(args.json, payload)
    print(f'wrote {args.json}')
    return payload


if __name__ == '__main__':
    main()

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Single-point IK benchmark of ActiveSetIK on the shared target set (benchmarks/targets.py).

Success is checked independently of the solver's own flag: forward kinematics of the answer
within the scenario's tolerance (position, and orientation for 6-D) and every joint inside its
limits; with a budget, also the call back within it.

    scripts/with_env.sh python benchmarks/solve_bench.py [--count N] [--json PATH]

``--arm NAME`` runs one arm of benchmarks/arms.py instead of the PA-10: ``method='coupled'``,
the scenarios of arms.SCENARIOS, the budget only, arms.COUNT targets and the middle of the
joint limits as the home seed, on the arm's chain URDF (written to bench_output/urdf/).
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
import arms  # noqa: E402, I100  (the benchmarks folder is not a package)
import targets as problem  # noqa: E402

PA10 = 'PA-10'
URDF_FOLDER = Path(__file__).resolve().parents[1] / 'bench_output' / 'urdf'

ORIENTATION_WEIGHT = 0.3   # m^2/rad^2 for the 6-D runs
MAX_ITERATIONS = 20000     # ends the runs without a time budget


def rotation_angle(a, b) -> float:
    """Return the angle (rad) of the rotation between a and b."""
    return float(np.arccos(np.clip((np.trace(a.T @ b) - 1) / 2, -1.0, 1.0)))


def arm_problem(name: str, count: int) -> tuple:
    """Return (model, target set, URDF path, base frame, tip frame) of the PA-10 or an arm."""
    if name == PA10:
        arm = ArmModel.from_urdf()
        return (arm, problem.make_targets(arm, count), 'urdf/pa10.urdf', arm.base_frame,
                arm.tip_frame)
    spec = next((a for a in arms.ARMS if a.name == name), None)
    if spec is None:
        raise SystemExit(f'unknown arm {name!r}: {[PA10] + [a.name for a in arms.ARMS]}')
    path = arms.write_chain_urdfs(URDF_FOLDER)[name]
    arm = ArmModel.from_urdf(path, spec.base, spec.tip)
    home = 0.5 * (arm.lower + arm.upper)
    return arm, problem.make_targets(arm, count, home=home), str(path), spec.base, spec.tip


def run(arm, settings, target_set, full_pose, scenario) -> dict:
    """Solve every target once; return success, violations, iterations and times."""
    ik = ActiveSetIK(arm, settings)
    budget = settings.time_budget
    times, iterations, successes, violations = [], [], 0, 0
    for position, rotation, seed in zip(target_set.positions, target_set.rotations,
                                        target_set.seeds_for(scenario)):
        start = time.perf_counter()
        result = ik.solve(position, seed, rotation if full_pose else None)
        elapsed = time.perf_counter() - start
        times.append(elapsed)
        iterations.append(result.iterations)
        pose = arm.pose(result.q)
        inside = arm.within_limits(result.q)
        violations += not inside
        reached = np.linalg.norm(pose[:3, 3] - position) <= scenario.position_tolerance
        if full_pose:
            reached &= rotation_angle(pose[:3, :3], rotation) <= scenario.orientation_tolerance
        successes += bool(reached and inside and (budget is None or elapsed <= budget))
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
    parser.add_argument('--arm', default=PA10)
    parser.add_argument('--count', type=int)
    parser.add_argument('--json', type=Path, default=Path('bench_output/solve_bench.json'))
    parser.add_argument('--methods', help='comma-separated methods (default: both; an arm: '
                        'coupled)')
    parser.add_argument('--no-unbudgeted', action='store_true',
                        help='skip the runs without a time budget')
    args = parser.parse_args(argv)
    pa10 = args.arm == PA10
    count = args.count or (problem.COUNT if pa10 else arms.COUNT)
    arm, target_set, _, _, _ = arm_problem(args.arm, count)
    machine = problem.machine()
    print(f"machine: {machine['cpu']}, {machine['cores']} cores; {args.arm}, {count} targets, "
          f'home seed {np.round(target_set.home, 4).tolist()} or random seeds')
    rows = []
    print(f"{'method':8} {'task':4} {'scenario':22} {'budget':>7} {'success':>8} {'viol':>5} "
          f"{'iter p50':>9} {'ms p50':>8} {'ms p90':>8} {'ms p99':>8} {'us/iter':>8}")
    methods, scenarios = (tuple(Method), problem.SCENARIOS) if pa10 else (
        (Method.COUPLED,), arms.SCENARIOS)
    if args.methods:
        methods = tuple(Method(m) for m in args.methods.split(','))
    runs = [(method, full_pose, problem.TIME_BUDGET, scenario) for method, full_pose, scenario
            in itertools.product(methods, (False, True), scenarios)]
    if pa10 and not args.no_unbudgeted:      # the default scenario without a budget
        runs += [(method, full_pose, None, problem.SCENARIOS[0])
                 for method, full_pose in itertools.product(tuple(Method), (False, True))]
    for method, full_pose, budget, scenario in runs:
        settings = settings_for(method, full_pose, budget, scenario)
        row = {'arm': args.arm, 'method': method, 'task': '6-D' if full_pose else '3-D',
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
    payload = {'machine': machine, 'arm': args.arm, 'count': count, 'rows': rows}
    problem.write_json(args.json, payload)
    print(f'wrote {args.json}')
    return payload


if __name__ == '__main__':
    main()

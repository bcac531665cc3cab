# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Other arms: does each of example-robot-data's six arms load, and how often is a solve a success.

For each arm (test/unit/example_arms.py: Panda, UR5, Kinova j2s6s200, xArm7, Unitree Z1,
TALOS's left arm) the same seeded targets are solved in 3-D and 6-D, from the mid-range seed
and from seeds anywhere in the limits, with ``method='coupled'``, 1e-4 m / 1e-3 rad and a
5 ms budget (``--method``, ``--budget``; orientation weighted 1 m^2/rad^2). Targets are the
forward kinematics of configurations drawn over the middle 90 % of each joint's range; a
continuous joint's range is
taken as [-pi, pi] for the targets and the seeds, so a library that needs its continuous joints
written as revolute (``--revolute-continuous``: ``revolute`` with limits +-2 pi, a copy of the
URDF) gets the same problems. Success is checked by an independent Pinocchio model of the
original URDF (example_arms.Oracle): tip pose within the tolerances and every joint inside
the URDF's limits; a claimed success that fails that check is counted as a false success.

    scripts/with_env.sh python benchmarks/arms_bench.py [--count N] [--arms a,b]
        [--revolute-continuous] [--method coupled|paper] [--budget S] [--json PATH]
"""

import argparse
import math
from pathlib import Path
import re
import sys
import tempfile
import time

import numpy as np
from pa10_active_set_ik import ActiveSetIK, ArmModel, SolverSettings

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'benchmarks'))
sys.path.insert(0, str(ROOT / 'test' / 'unit'))
import example_arms  # noqa: E402, I100  (the test folder is not a package)
import targets as problem  # noqa: E402

COUNT = 300
RANDOM_SEED = 20261222
BUDGET = 5e-3               # s per solve
POSITION_TOLERANCE = 1e-4   # m
ORIENTATION_TOLERANCE = 1e-3  # rad
ORIENTATION_WEIGHT = 1.0    # m^2/rad^2
LIMIT_FRACTION = 0.9


def revolute_copy(arm: example_arms.ExampleArm, folder: Path) -> Path:
    """Write the arm's URDF with each continuous joint made revolute (+-2 pi); return it."""
    text = arm.path.read_text()

    def revolute(match):
        joint = match.group(0).replace('type="continuous"', 'type="revolute"')
        if 'lower=' not in joint:
            joint = joint.replace('<limit ', f'<limit lower="{-2 * math.pi}" '
                                  f'upper="{2 * math.pi}" ')
        return joint

    path = folder / f'{arm.name}.urdf'
    path.write_text(re.sub(r'<joint[^>]*type="continuous".*?</joint>', revolute, text,
                           flags=re.S))
    return path


def problems(oracle: example_arms.Oracle, count: int):
    """Return configurations, poses and random seeds (continuous joints within [-pi, pi])."""
    lower, upper, _ = oracle.limits()
    lower, upper = np.maximum(lower, -math.pi), np.minimum(upper, math.pi)
    middle, half = (upper + lower) / 2, (upper - lower) / 2
    rng = np.random.default_rng(RANDOM_SEED)
    configurations = rng.uniform(middle - LIMIT_FRACTION * half, middle + LIMIT_FRACTION * half,
                                 size=(count, len(lower)))
    poses = np.array([oracle.pose(q) for q in configurations])
    seeds = rng.uniform(lower, upper, size=(count, len(lower)))
    return poses, middle, seeds


def solve_all(model: ArmModel, oracle: example_arms.Oracle, poses, seeds, full_pose: bool,
              method: str, budget: float | None) -> dict:
    """Solve every pose from its seed; return success, false successes, violations, times."""
    lower, upper, _ = oracle.limits()
    ik = ActiveSetIK(model, SolverSettings(
        method=method, position_tolerance=POSITION_TOLERANCE,
        orientation_tolerance=ORIENTATION_TOLERANCE, orientation_weight=ORIENTATION_WEIGHT,
        time_budget=budget))
    successes, false_successes, violations, times = 0, 0, 0, []
    for pose, seed in zip(poses, seeds):
        start = time.perf_counter()
        result = ik.solve(pose[:3, 3], seed, pose[:3, :3] if full_pose else None)
        times.append(time.perf_counter() - start)
        reached_pose = oracle.pose(result.q)
        inside = bool(np.all(result.q >= lower) and np.all(result.q <= upper))
        reached = np.linalg.norm(reached_pose[:3, 3] - pose[:3, 3]) <= POSITION_TOLERANCE
        if full_pose:
            reached &= example_arms.rotation_angle(reached_pose[:3, :3],
                                                   pose[:3, :3]) <= ORIENTATION_TOLERANCE
        successes += bool(reached and inside)
        false_successes += bool(result.converged and not (reached and inside))
        violations += not inside
    return {'success_rate': successes / len(poses), 'false_successes': false_successes,
            'limit_violations': violations,
            'time_ms': problem.percentiles(np.array(times) * 1e3)}


def bench_arm(arm: example_arms.ExampleArm, count: int, revolute_continuous: bool,
              method: str, budget: float | None) -> dict:
    """Load one arm (as given, or with continuous joints revolute) and solve its problems."""
    with tempfile.TemporaryDirectory() as folder:
        path = revolute_copy(arm, Path(folder)) if revolute_continuous else arm.path
        try:
            model = ArmModel.from_urdf(path, arm.base_frame, arm.tip_frame)
        except Exception as error:       # what a user gets, whatever it is
            return {'arm': arm.name, 'loaded': False,
                    'error': f'{type(error).__name__}: {str(error).splitlines()[0]}'}
    oracle = example_arms.Oracle(arm, model.joint_names)
    poses, middle, seeds = problems(oracle, count)
    runs = {}
    for full_pose in (False, True):
        for label, seed_set in (('mid', np.tile(middle, (count, 1))), ('random', seeds)):
            runs[f'{"6d" if full_pose else "3d"}_{label}'] = solve_all(
                model, oracle, poses, seed_set, full_pose, method, budget)
    return {'arm': arm.name, 'loaded': True, 'joints': model.n, 'runs': runs}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--count', type=int, default=COUNT)
    parser.add_argument('--arms', default=','.join(arm.name for arm in example_arms.ARMS))
    parser.add_argument('--revolute-continuous', action='store_true',
                        help='load a copy of each URDF with its continuous joints revolute')
    parser.add_argument('--method', default='coupled', choices=('coupled', 'paper'))
    parser.add_argument('--budget', type=float, default=BUDGET,
                        help='s per solve (default %(default)s); 0: none, max_iterations 1000')
    parser.add_argument('--json', type=Path)
    args = parser.parse_args(argv)
    chosen = args.arms.split(',')
    budget = args.budget or None
    results = [bench_arm(arm, args.count, args.revolute_continuous, args.method, budget)
               for arm in example_arms.ARMS if arm.name in chosen]
    print('| arm | loaded | 3-D mid | 3-D random | 6-D mid | 6-D random | false successes | '
          'limit violations | 6-D random p50 / p99 ms |')
    print('| --- | --- | --- | --- | --- | --- | --- | --- | --- |')
    for result in results:
        if not result['loaded']:
            print(f'| {result["arm"]} | no: {result["error"]} | | | | | | | |')
            continue
        runs = result['runs']
        rates = ' | '.join(f'{runs[k]["success_rate"]:.1%}'
                           for k in ('3d_mid', '3d_random', '6d_mid', '6d_random'))
        times = runs['6d_random']['time_ms']
        print(f'| {result["arm"]} | yes | {rates} | '
              f'{sum(r["false_successes"] for r in runs.values())} | '
              f'{sum(r["limit_violations"] for r in runs.values())} | '
              f'{times["median"]:.2f} / {times["p99"]:.2f} |')
    if args.json:
        problem.write_json(args.json, {'machine': problem.machine(), 'count': args.count,
                                       'revolute_continuous': args.revolute_continuous,
                                       'method': args.method, 'budget': budget,
                                       'results': results})
    return 0


if __name__ == '__main__':
    sys.exit(main())

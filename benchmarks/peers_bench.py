# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Peer IK solvers on the shared target set: TRAC-IK (pytracik) and Robotics Toolbox's ik_LM.

Runs in .bench_venv (scripts/setup_bench_env.sh), which has neither Pinocchio nor ROS: it reads
the targets that benchmarks/run_all.py exported (the same arm, configurations, seeds,
scenarios and budget as solve_bench.py) and the URDF they name: urdf/pa10.urdf, or an arm's
chain URDF (benchmarks/arms.py). Success is judged here, not by the solvers' own
flags: Robotics Toolbox's forward kinematics (first checked against the exported targets) puts
the answer within the position (and orientation) tolerance, every joint is inside the exported
limits, and the call returned within the time budget.

    .bench_venv/bin/python benchmarks/peers_bench.py [--targets PATH] [--json PATH]

Settings, chosen so that each solver's own stopping test implies our acceptance test:

* TRAC-IK (``Speed``, its default): ``timeout`` = the budget; its ``eps`` bounds every component
  of the pose error twist, so eps = tolerance / sqrt(3) bounds the position error norm (and the
  rotation error far below the orientation tolerance). pytracik exposes no per-axis tolerance
  (TRAC-IK's ``bounds`` twist needs KDL types that its Python binding does not wrap), so it
  cannot solve position-only targets: it runs 6-D only. Its joint limits are set to the
  exported doubles (its URDF parser rounds them to single precision, up to 1.7e-7 rad looser).
* ik_LM (C++, ``joint_limits=True``, default ``ilimit``/``slimit``/``k``/``method``): ``tol``
  bounds E = 1/2 e^T M e with e = [position; angle-axis] and M = diag(mask); mask (1, 1, 1,
  0, 0, 0) for 3-D, and (1, 1, 1, r, r, r) with r = (position / orientation tolerance)^2 for
  6-D, with tol = 1/2 position tolerance^2, so E <= tol gives both tolerances. It has no time
  budget: a call that takes longer than the budget counts as a failure (as it would for every
  solver).
"""

import argparse
from importlib import metadata
import itertools
import math
from pathlib import Path
import sys
import time
import warnings

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import targets as problem  # noqa: E402  (the benchmarks folder is not a package)

ROOT = Path(__file__).resolve().parents[1]
WARM_UP = 20       # untimed solves before each run


def load_targets(path: Path) -> dict:
    """Return the exported target set and its settings as a dict of arrays and scalars."""
    with np.load(path) as data:
        return {key: data[key] for key in data.files}


def rotation_angle(a, b) -> float:
    """Return the angle (rad) of the rotation between a and b."""
    return float(np.arccos(np.clip((np.trace(a.T @ b) - 1) / 2, -1.0, 1.0)))


def quaternion_xyzw(rotation) -> tuple:
    """Return the unit quaternion (x, y, z, w) of a rotation matrix (Shepperd's method)."""
    m = rotation
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0:
        s = 2.0 * math.sqrt(1.0 + trace)
        return ((m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s,
                s / 4)
    i = int(np.argmax(np.diag(m)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2.0 * math.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
    q = [0.0, 0.0, 0.0, (m[k, j] - m[j, k]) / s]
    q[i], q[j], q[k] = s / 4, (m[j, i] + m[i, j]) / s, (m[k, i] + m[i, k]) / s
    return tuple(q)


class TracIK:
    """TRAC-IK through pytracik's low-level call (no per-call quaternion work of its wrapper)."""

    name = 'TRAC-IK'
    tasks = ('6-D',)

    def __init__(self, data: dict, scenario: problem.Scenario):
        import pytracik
        self._ik = pytracik.ik
        self.eps = scenario.position_tolerance / math.sqrt(3)
        self.timeout = float(data['time_budget'])
        self._solver = pytracik.TRAC_IK(str(data['base_frame']), str(data['tip_frame']),
                                        (ROOT / str(data['urdf'])).read_text(), self.timeout,
                                        self.eps, pytracik.SolveType.Speed)
        pytracik.set_joint_limits(self._solver, data['lower'].tolist(), data['upper'].tolist())
        self.settings = {'solve_type': 'Speed', 'timeout_s': self.timeout, 'eps': self.eps,
                         'version': metadata.version('pytracik')}

    def prepare(self, position, rotation, task):
        """Return the call's arguments, computed outside the timed region."""
        return (*position.tolist(), *quaternion_xyzw(rotation))

    def solve(self, seed, arguments):
        """Return the joint solution, or None when TRAC-IK reports failure."""
        result = self._ik(self._solver, seed, *arguments)
        return result[1:] if result[0] >= 0 else None


class RoboticsToolboxLM:
    """Robotics Toolbox's C++ Levenberg-Marquardt ik_LM with joint limits."""

    name = 'RTB ik_LM'
    tasks = ('3-D', '6-D')

    def __init__(self, data: dict, scenario: problem.Scenario):
        self.tol = 0.5 * scenario.position_tolerance ** 2
        ratio = (scenario.position_tolerance / scenario.orientation_tolerance) ** 2
        self.masks = {'3-D': np.array([1.0, 1, 1, 0, 0, 0]),
                      '6-D': np.array([1.0, 1, 1, ratio, ratio, ratio])}
        self.settings = {'tol': self.tol, 'masks': {k: v.tolist() for k, v in self.masks.items()},
                         'joint_limits': True, 'ilimit': 30, 'slimit': 100,
                         'version': metadata.version('roboticstoolbox-python')}
        self._robot = robot(data)

    def prepare(self, position, rotation, task):
        """Return the call's arguments, computed outside the timed region."""
        pose = np.eye(4)
        pose[:3, :3], pose[:3, 3] = rotation, position
        return pose, self.masks[task]

    def solve(self, seed, arguments):
        """Return the joint solution, or None when ik_LM reports failure."""
        pose, mask = arguments
        solution = self._robot.ik_LM(pose, q0=seed, tol=self.tol, mask=mask, joint_limits=True,
                                     ilimit=30, slimit=100)
        return solution.q if solution.success else None


def robot(data: dict):
    """Return the arm as a Robotics Toolbox model, read from the URDF."""
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        from roboticstoolbox.models.URDF.URDFRobot import URDFRobot
        return URDFRobot(str(ROOT / str(data['urdf'])))


def scenarios(data: dict) -> tuple:
    """Return the exported scenarios as targets.Scenario, in their order."""
    return tuple(problem.Scenario(str(seeds), float(position), float(orientation))
                 for seeds, position, orientation in zip(
                     data['scenario_seeds'], data['scenario_position_tolerance'],
                     data['scenario_orientation_tolerance']))


def run(solver, data: dict, task: str, fk, scenario: problem.Scenario) -> dict:
    """Solve every target once with ``solver``; return success, violations and times."""
    count = len(data['positions'])
    seeds = (np.tile(data['seed'].astype(float), (count, 1)) if scenario.seeds == 'home'
             else data['random_seeds'].astype(float))
    lower, upper = data['lower'], data['upper']
    budget = float(data['time_budget'])
    calls = [solver.prepare(p, r, task) for p, r in zip(data['positions'], data['rotations'])]
    for arguments, seed in zip(calls[:WARM_UP], seeds):
        solver.solve(seed, arguments)
    times, successes, claimed, violations, over_budget = [], 0, 0, 0, 0
    for arguments, position, rotation, seed in zip(calls, data['positions'], data['rotations'],
                                                   seeds):
        start = time.perf_counter()
        q = solver.solve(seed, arguments)
        elapsed = time.perf_counter() - start
        times.append(elapsed)
        over_budget += elapsed > budget
        if q is None:
            continue
        claimed += 1
        q = np.asarray(q, dtype=float)
        inside = bool(np.all(q >= lower) and np.all(q <= upper))
        violations += not inside
        pose = fk(q)
        reached = np.linalg.norm(pose[:3, 3] - position) <= scenario.position_tolerance
        if task == '6-D':
            reached &= rotation_angle(pose[:3, :3], rotation) <= scenario.orientation_tolerance
        successes += bool(reached and inside and elapsed <= budget)
    return {'arm': str(data['arm']), 'solver': solver.name, 'task': task,
            'scenario': scenario.label,
            'success_rate': successes / count,
            'claimed_success_rate': claimed / count, 'limit_violations': violations,
            'over_budget': over_budget, 'time_ms': problem.percentiles(np.array(times) * 1e3),
            'settings': solver.settings}


def main(argv=None) -> dict:
    """Run every peer on every task it supports, print a table, write JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--targets', type=Path, default=Path('bench_output/targets.npz'))
    parser.add_argument('--json', type=Path, default=Path('bench_output/peers_bench.json'))
    args = parser.parse_args(argv)
    data = load_targets(args.targets)
    model = robot(data)

    def fk(q):
        return model.fkine(q).A

    drift = max(np.linalg.norm(fk(q)[:3, 3] - p)
                for q, p in zip(data['configurations'], data['positions']))
    if drift > 1e-9:
        raise SystemExit(f'Robotics Toolbox FK disagrees with the exported targets by {drift} m')
    machine = problem.machine()
    count = len(data['positions'])
    print(f"machine: {machine['cpu']}, {machine['cores']} cores; {data['arm']}, {count} "
          f"targets, home seed {np.round(data['seed'], 4).tolist()} or random seeds, budget "
          f"{float(data['time_budget']) * 1e3:g} ms; FK check {drift:.1e} m")
    print(f"{'solver':10} {'task':4} {'scenario':22} {'success':>8} {'claimed':>8} {'viol':>5} "
          f"{'>budget':>7} {'ms p50':>8} {'ms p90':>8} {'ms p99':>8}")
    rows = []
    for solver_class, scenario in itertools.product((TracIK, RoboticsToolboxLM),
                                                    scenarios(data)):
        solver = solver_class(data, scenario)
        print(f'{solver.name}, {scenario.label}: {solver.settings}')
        for task in solver.tasks:
            row = run(solver, data, task, fk, scenario)
            rows.append(row)
            t = row['time_ms']
            print(f"{row['solver']:10} {task:4} {scenario.label:22} {row['success_rate']:8.1%} "
                  f"{row['claimed_success_rate']:8.1%} {row['limit_violations']:5d} "
                  f"{row['over_budget']:7d} {t['median']:8.3f} {t['p90']:8.3f} {t['p99']:8.3f}")
    print('TRAC-IK 3-D: not run (pytracik has no position-only mode)')
    payload = {'machine': machine, 'count': count, 'fk_check_m': drift, 'rows': rows}
    problem.write_json(args.json, payload)
    print(f'wrote {args.json}')
    return payload


if __name__ == '__main__':
    main()

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The coupled step (pa10_active_set_ik/ik/box_qp.py) against DAQP and a plain-numpy variant.

Runs in .bench_venv (DAQP is not a product dependency; box_qp.py needs numpy only). The
problems are the first coupled step of every shared target (benchmarks/targets.py, exported by
run_all.py): J = the PA-10 Jacobian at the seed configuration (Robotics Toolbox's jacob0, base
axes), e = the seed's position (and angle-axis) error to the target, mu = 1e-6 + 0.1 cost, and
either the joint limits (few joints active) or +-0.2 rad (several active) as bounds. Times are
per call, building the matrices included: ours forms J diag(free) J^T + mu W^-1, DAQP gets
H = J^T W J + mu I and g = J^T W e.

    .bench_venv/bin/python benchmarks/coupled_bench.py [--targets PATH] [--json PATH]
"""

import argparse
from importlib import metadata
from pathlib import Path
import sys
import time
import types

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(1, str(ROOT / 'benchmarks'))
# This venv has no Pinocchio, which the package's __init__ imports: load the numpy-only box QP
# under a bare parent package.
_package = types.ModuleType('pa10_active_set_ik')
_package.__path__ = [str(ROOT / 'pa10_active_set_ik')]
sys.modules['pa10_active_set_ik'] = _package
from pa10_active_set_ik.ik import box_qp  # noqa: E402
import peers_bench  # noqa: E402
import targets as problem  # noqa: E402

ORIENTATION_WEIGHT = 0.3
REPEATS = 5       # timed calls per problem; the median of each problem's calls is kept


def problems(data: dict, full_pose: bool, box: float | None) -> list:
    """Return the (J, e, mu, lower, upper) of the first step towards every target."""
    from scipy.spatial.transform import Rotation
    model = peers_bench.robot(data)
    seed = data['seed'].astype(float)
    jacobian = model.jacob0(seed)
    start = model.fkine(seed).A
    lower, upper = data['lower'] - seed, data['upper'] - seed
    if box is not None:
        lower, upper = np.maximum(lower, -box), np.minimum(upper, box)
    weights = np.array([1.0, 1, 1] + [ORIENTATION_WEIGHT] * 3)
    result = []
    for position, rotation in zip(data['positions'], data['rotations']):
        error = start[:3, 3] - position
        if full_pose:
            log = Rotation.from_matrix(start[:3, :3] @ rotation.T).as_rotvec()
            error = np.concatenate((error, log))
        rows = len(error)
        cost = 0.5 * (weights[:rows] * error) @ error
        result.append((jacobian[:rows].copy(), error, 1e-6 + 0.1 * cost, lower, upper))
    return result


def time_calls(function, arguments) -> tuple:
    """Return each problem's median call time (us) and the last call's steps."""
    times, steps = [], []
    for args in arguments:
        samples = []
        for _ in range(REPEATS):
            start = time.perf_counter()
            step = function(*args)
            samples.append(time.perf_counter() - start)
        times.append(np.median(samples) * 1e6)
        steps.append(step)
    return np.array(times), np.array(steps)


def methods(weights) -> dict:
    """Return the compared solvers of one weighting, each (J, e, mu, lower, upper) -> d."""
    import daqp
    solver = box_qp.CoupledStepSolver(weights)
    eye = np.eye(7)
    no_rows = np.zeros((0, 7))

    def ours(jacobian, error, damping, lower, upper):
        return solver.solve(jacobian, error, damping, lower, upper).step

    def ours_numpy_solve(jacobian, error, damping, lower, upper):
        original, box_qp._solve = box_qp._solve, np.linalg.solve
        try:
            return solver.solve(jacobian, error, damping, lower, upper).step
        finally:
            box_qp._solve = original

    def daqp_solve(jacobian, error, damping, lower, upper):
        weighted = jacobian.T * weights
        hessian = weighted @ jacobian + damping * eye
        x, _, flag, _ = daqp.solve(hessian, weighted @ error, no_rows, upper, lower,
                                   primal_tol=1e-12)
        return x if flag == 1 else np.full(7, np.nan)

    return {'ours': ours, 'ours, np.linalg.solve': ours_numpy_solve, 'daqp': daqp_solve}


def main(argv=None) -> dict:
    """Time every method on every problem family, print a table, write JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--targets', type=Path, default=Path('bench_output/targets.npz'))
    parser.add_argument('--json', type=Path, default=Path('bench_output/coupled_bench.json'))
    args = parser.parse_args(argv)
    data = peers_bench.load_targets(args.targets)
    machine = problem.machine()
    print(f"coupled_bench: {machine['cpu']}, {machine['cores']} cores; first coupled step of "
          f"{len(data['positions'])} targets, {REPEATS} calls each; numpy "
          f"{np.__version__}, daqp {metadata.version('daqp')}")
    print(f"{'task':4} {'bounds':>7} {'method':22} {'us p50':>7} {'us p90':>7} {'us p99':>7} "
          f"{'active':>6} {'max |d - ours|':>15}")
    rows = []
    for full_pose in (False, True):
        weights = np.array([1.0, 1, 1] + [ORIENTATION_WEIGHT] * 3)[:6 if full_pose else 3]
        for box in (None, 0.2):
            family = problems(data, full_pose, box)
            reference = None
            for name, function in methods(weights).items():
                times, steps = time_calls(function, family)
                lower = np.array([p[3] for p in family])
                upper = np.array([p[4] for p in family])
                at_bound = (steps <= lower + 1e-12) | (steps >= upper - 1e-12)
                active = float(np.mean(np.sum(at_bound, axis=1)))
                reference = steps if reference is None else reference
                row = {'task': '6-D' if full_pose else '3-D',
                       'bounds': 'limits' if box is None else f'+-{box} rad', 'method': name,
                       'time_us': problem.percentiles(times), 'mean_active_joints': active,
                       'max_difference_to_ours': float(np.nanmax(abs(steps - reference)))}
                rows.append(row)
                t = row['time_us']
                print(f"{row['task']:4} {row['bounds']:>7} {name:22} {t['median']:7.1f} "
                      f"{t['p90']:7.1f} {t['p99']:7.1f} {active:6.2f} "
                      f"{row['max_difference_to_ours']:15.1e}")
    payload = {'machine': machine, 'rows': rows}
    problem.write_json(args.json, payload)
    print(f'wrote {args.json}')
    return payload


if __name__ == '__main__':
    main()

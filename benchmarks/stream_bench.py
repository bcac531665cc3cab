# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Streaming benchmark: the compute time of one control period, ``ActiveSetIK.step_period``.

The solver is built from the packaged config/pa10.yaml exactly as ik_node builds it (only
``method`` and ``control_rate`` are set here), and every period is warm-started from the
previous one, as in the node. Two uses of the node, each for ``--duration`` seconds:

* point streaming, with the node's per-period compute budget (``cycle_budget_fraction`` of the
  period): ``circle``, the paper's circle sampled at the control rate (what ros_bench.py
  streams), and ``nearby``, a new target every 0.1 s, the forward kinematics of a seeded joint
  random walk (steps of 0.05 rad), so the velocity limits bind after every jump;
* path mode, one path sample per period without a budget (what ``track()`` runs for a
  ``nav_msgs/Path``): the paper's straight line and circle.

Each run starts on its path (``paper_tasks.start_configuration``); the time is measured around
the call. Tracking error is the position error after each period; a limit violation is a joint
outside its position limits, or faster than its velocity limit by more than 1e-9 rad/s (the
rounding of dividing the motion by dt).

    scripts/with_env.sh python benchmarks/stream_bench.py [--duration S] [--methods M ...]
        [--rates HZ ...] [--acceleration-limits on|off ...] [--json PATH]
"""

import argparse
import dataclasses
import itertools
import os
from pathlib import Path
import sys
import time

import numpy as np
from pa10_active_set_ik import Method, PeriodBudget
from pa10_active_set_ik.ros.files import load_config
from pa10_active_set_ik_demo.paper_tasks import CIRCLE_CENTRE, CIRCLE_HEIGHT, CIRCLE_RADIUS, \
    LINE_END, LINE_START, Run, SLOW, start_configuration

sys.path.insert(0, str(Path(__file__).resolve().parent))
import targets as problem  # noqa: E402  (the benchmarks folder is not a package)

RATES = (1000.0, 100.0)     # Hz
SCENARIOS = (('point', 'circle'), ('point', 'nearby'), ('path', 'line'), ('path', 'circle'))
NEARBY_HOLD = 0.1           # s each nearby target is streamed
NEARBY_STEP = 0.05          # rad, standard deviation of each joint's random-walk step
VELOCITY_ROUNDING = 1e-9    # rad/s
TARGET_US = 100.0           # target: p99 per period at 1 kHz


def load() -> dict:
    """Return the load averages and CPU pressure (PSI): the cores are shared with other jobs."""
    pressure = Path('/proc/pressure/cpu')
    some = pressure.read_text().split()[1].split('=')[1] if pressure.is_file() else None
    return {'load_average': [round(v, 2) for v in os.getloadavg()],
            'cpu_pressure_some_avg10_percent': some and float(some)}


def path_targets(task: str, rate: float, duration: float) -> np.ndarray:
    """Return the paper's line or circle sampled at ``rate`` over ``duration`` (both ends)."""
    fraction = np.linspace(0.0, 1.0, int(round(duration * rate)) + 1)
    if task == 'line':
        return LINE_START + fraction[:, None] * (LINE_END - LINE_START)
    angle = 2.0 * np.pi * fraction
    return np.column_stack([CIRCLE_CENTRE[0] + CIRCLE_RADIUS * np.cos(angle),
                            CIRCLE_CENTRE[1] + CIRCLE_RADIUS * np.sin(angle),
                            np.full(len(angle), CIRCLE_HEIGHT)])


def nearby_targets(model, start, rate: float, duration: float,
                   seed: int = problem.RANDOM_SEED) -> np.ndarray:
    """Return reachable targets a joint random walk from ``start`` apart, each held 0.1 s."""
    rng = np.random.default_rng(seed)
    middle = (model.upper + model.lower) / 2
    half = (model.upper - model.lower) / 2 * problem.LIMIT_FRACTION
    q, positions = np.array(start, dtype=float), []
    for _ in range(int(round(duration / NEARBY_HOLD))):
        q = np.clip(q + rng.normal(0.0, NEARBY_STEP, model.n), middle - half, middle + half)
        positions.append(model.position(q))
    per_target = int(round(NEARBY_HOLD * rate))
    return np.repeat(positions, per_target, axis=0)


NO_ACCELERATION_LIMITS = {'period_stop': 'tolerance', **{
    f'joint_limits.joint{i}.has_acceleration_limits': False for i in range(1, 8)}}


def stream(ik, targets, start, dt: float, budget) -> dict:
    """Stream ``targets`` one per period from ``start``; return each period's figures."""
    model = ik.model
    q, velocity = start, None           # from rest; then each period's velocity, as ik_node
    figures: dict = {'time_s': [], 'iterations': [], 'error_m': [], 'converged': [],
                     'violation': []}
    for target in targets:
        begin = time.perf_counter()
        period = ik.step_period(q, target, dt, velocity=velocity, budget=PeriodBudget(budget))
        figures['time_s'].append(time.perf_counter() - begin)
        figures['iterations'].append(period.iterations)
        figures['error_m'].append(period.position_error)
        figures['converged'].append(period.converged)
        figures['violation'].append(bool(
            np.any(period.q < model.lower) or np.any(period.q > model.upper)
            or np.any(np.abs(period.velocity) > model.velocity_limits + VELOCITY_ROUNDING)))
        q, velocity = period.q, period.velocity
    return figures


def summary(figures: dict) -> dict:
    """Return the percentiles of :func:`stream`'s figures (of one or more streams, joined)."""
    times_us, errors = np.array(figures['time_s']) * 1e6, np.array(figures['error_m'])
    iterations = figures['iterations']
    return {'periods': len(times_us), 'time_us': {**problem.percentiles(times_us),
                                                  'max': float(times_us.max())},
            'iterations': {**problem.percentiles(iterations), 'max': int(max(iterations))},
            'error_m': {'max': float(errors.max()), 'rms': float(np.sqrt(np.mean(errors ** 2)))},
            'converged_rate': float(np.mean(figures['converged'])),
            'limit_violations': int(np.sum(figures['violation']))}


def run(ik, targets, start, dt: float, budget) -> dict:
    """Stream ``targets`` one per period from ``start``; return times, iterations, errors."""
    return summary(stream(ik, targets, start, dt, budget))


def main(argv=None) -> dict:
    """Run every method, rate and scenario; print a table, write JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--duration', type=float, default=SLOW.duration, help='s per run')
    parser.add_argument('--json', type=Path, default=Path('bench_output/stream_bench.json'))
    parser.add_argument('--methods', nargs='+', choices=list(Method), default=list(Method))
    parser.add_argument('--rates', nargs='+', type=float, default=list(RATES), help='Hz')
    parser.add_argument('--acceleration-limits', nargs='+', choices=('on', 'off'),
                        default=['on', 'off'], help="the YAML's, or none")
    args = parser.parse_args(argv)
    machine = problem.machine()
    base = load_config()
    before = load()
    print(f"machine: {machine['cpu']}, {machine['cores']} cores, {before}; packaged "
          f'config/pa10.yaml (position_tolerance {base.settings.position_tolerance:g} m, '
          f'max_iterations {base.settings.max_iterations}, cycle_budget_fraction '
          f'{base.cycle_budget_fraction:g}), {args.duration:g} s per run, warm-started')
    starts = {task: start_configuration(base.model, Run(task, SLOW, True))
              for task in ('line', 'circle')}
    print(f"{'method':8} {'acc':3} {'Hz':>5} {'mode':5} {'target':6} {'us p50':>7} {'us p90':>7} "
          f"{'us p99':>7} {'us max':>8} {'it p50':>6} {'it p99':>6} {'it max':>6} "
          f"{'err max m':>9} {'err rms m':>9} {'conv':>6} {'viol':>4}")
    rows = []
    cases = itertools.product(args.methods, [limits == 'on' for limits in
                                             args.acceleration_limits], args.rates, SCENARIOS)
    for method, limited, rate, (mode, task) in cases:
        # The packaged acceleration limits with the node's continuous rule, or neither (the
        # paper's tolerance stop: the code path before acceleration limits existed).
        config = load_config(overrides={'method': method, 'control_rate': rate,
                                        **({} if limited else NO_ACCELERATION_LIMITS)})
        start = starts['circle' if task == 'nearby' else task]
        targets = (nearby_targets(config.model, start, rate, args.duration) if task == 'nearby'
                   else path_targets(task, rate, args.duration))
        budget = config.cycle_budget if mode == 'point' else None
        row = {'method': method, 'acceleration_limits': limited, 'rate_hz': rate, 'mode': mode,
               'target': task,
               'compute_budget_us': None if budget is None else budget * 1e6,
               'settings': dataclasses.asdict(config.settings),
               **run(config.make_solver(), targets, start, config.period, budget)}
        rows.append(row)
        t, it, e = row['time_us'], row['iterations'], row['error_m']
        print(f"{method:8} {'on' if limited else 'off':3} {rate:5.0f} {mode:5} {task:6} "
              f"{t['median']:7.1f} {t['p90']:7.1f} "
              f"{t['p99']:7.1f} {t['max']:8.0f} {it['median']:6.0f} {it['p99']:6.0f} "
              f"{it['max']:6d} {e['max']:9.2e} {e['rms']:9.2e} {row['converged_rate']:6.1%} "
              f"{row['limit_violations']:4d}")
    at_1khz = [r for r in rows if r['rate_hz'] == 1000.0]
    met = [f"{r['method']} {'acc' if r['acceleration_limits'] else 'no acc'} {r['mode']} "
           f"{r['target']}" for r in at_1khz
           if r['time_us']['p99'] <= TARGET_US]
    print(f'p99 <= {TARGET_US:g} us at 1 kHz: {len(met)} of {len(at_1khz)} runs'
          + (f" ({', '.join(met)})" if met else ''))
    after = load()
    print(f'after: {after}')
    payload = {'machine': machine, 'load': {'before': before, 'after': after},
               'duration_s': args.duration, 'rows': rows}
    problem.write_json(args.json, payload)
    print(f'wrote {args.json}')
    return payload


if __name__ == '__main__':
    main()

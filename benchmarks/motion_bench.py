# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Motion benchmark: what the published joint streams ask of a real arm, and what it costs.

Library level (``step_period`` as the node's control loop calls it, with the velocity of the
previous period carried; ``track`` as a path is solved), on the packaged config/pa10.yaml.
Each scenario runs in four configurations in the same process: acceleration limits off
(``accel off``, the solver of main: the same code path) or on (the YAML's), and the period
stop ``tolerance`` (the paper's rule, main's only one) or ``continuous``. Velocities and
accelerations are recomputed here from the joint positions (finite differences per period).

* step: from rest, a target 0.3 m away, streamed for 2 s;
* preempt: a target 0.3 m away for 0.3 s, then back to the start while moving, 2 s;
* line: the paper's straight line in 4 s (path start and stop), 100 Hz;
* slow: the line at 0.2 mm per 10 ms period (0.02 m/s), 100 Hz, streamed;
* fast: the line in 1.04 s (the demo's fast setting), 100 Hz.

Per scenario: max |acceleration| per joint (rad/s^2), the share of periods at zero velocity
while the target moves, the tip speed ratio (median and max of |dp/dt| / path speed, over
the periods while the target moves), max tracking error while the target moves; and the
compute time per period at 1 kHz (p50, p99; streaming the line in 4 s, with the node's budget).

    scripts/with_env.sh python benchmarks/motion_bench.py [--json PATH]
"""

import argparse
import dataclasses
import json
import os
import time

import numpy as np
from pa10_active_set_ik import ActiveSetIK, PeriodBudget, SolverSettings
from pa10_active_set_ik.ros.files import load_config
from pa10_active_set_ik_demo.paper_tasks import LINE_END, LINE_START

CONFIG = load_config()
LIMITED = CONFIG.model
FREE = LIMITED.with_limits(acceleration_limits=np.full(LIMITED.n, np.inf))
PERIOD = 0.01


def configurations():
    """Yield (label, model, settings) of the four configurations."""
    for label, model in (('accel off', FREE), ('accel on', LIMITED)):
        for method in ('coupled', 'paper'):
            for stop in ('tolerance', 'continuous'):
                yield (f'{method:7s} {label:9s} {stop}', model,
                       dataclasses.replace(CONFIG.settings, method=method, period_stop=stop))


def start_on_line() -> np.ndarray:
    """Return the configuration on the line's start, solved from the node's initial pose."""
    settings = SolverSettings(method='coupled', position_tolerance=1e-6)
    return ActiveSetIK(FREE, settings).solve(LINE_START, CONFIG.initial_positions).q


def line(duration: float, dt: float = PERIOD) -> np.ndarray:
    fraction = np.linspace(0.0, 1.0, int(round(duration / dt)) + 1)
    return LINE_START + fraction[:, None] * (LINE_END - LINE_START)


def stream(ik, q, targets, dt=PERIOD, budget=None):
    """Run step_period once per target, carrying the velocity; return positions, times."""
    positions, times, velocity = [q], [], None
    for target in targets:
        began = time.perf_counter()
        result = ik.step_period(q, target, dt, velocity=velocity, budget=PeriodBudget(budget))
        times.append(time.perf_counter() - began)
        q, velocity = result.q, result.velocity
        positions.append(q)
    return np.array(positions), np.array(times)


def figures(model, positions, targets, moving, dt=PERIOD) -> dict:
    """Measure a stream of positions (one more than targets: the start first)."""
    velocity = np.diff(positions, axis=0) / dt
    acceleration = np.diff(np.vstack((np.zeros(model.n), velocity)), axis=0) / dt
    tips = np.array([model.position(q) for q in positions])
    tip_speed = np.linalg.norm(np.diff(tips, axis=0), axis=1) / dt
    count = min(len(targets), len(velocity))
    path_speed = np.linalg.norm(np.diff(targets, axis=0), axis=1) / dt
    moving = moving[:count]
    ratio = tip_speed[1:count][moving[1:]] / path_speed[:count - 1][moving[1:]] \
        if moving.any() else np.array([np.nan])
    error = np.linalg.norm(tips[1:count + 1] - targets[:count], axis=1)
    return {'max_abs_acceleration': np.abs(acceleration).max(axis=0).round(1).tolist(),
            'zero_velocity_share': float(np.mean(~velocity[:count][moving].any(axis=1)))
            if moving.any() else None,
            'tip_speed_ratio_median': float(np.median(ratio)),
            'tip_speed_ratio_max': float(np.max(ratio)),
            'max_error_moving_m': float(error[moving].max()) if moving.any() else None,
            'final_error_m': float(error[-1]),
            'final_speed': float(np.abs(velocity[-1]).max())}


def scenarios(q0):
    """Yield (name, targets, moving) with the targets per period."""
    tip = FREE.position(q0)
    far = tip + np.array([0.0, 0.3, 0.0])
    yield 'step', np.repeat(far[None], 200, axis=0), np.zeros(200, bool)
    preempt = np.vstack((np.repeat(far[None], 30, axis=0), np.repeat(tip[None], 170, axis=0)))
    yield 'preempt', preempt, np.zeros(200, bool)
    for name, duration in (('slow', np.linalg.norm(LINE_END - LINE_START) / 0.02),
                           ('line', 4.0), ('fast', 1.04)):
        targets = line(duration)
        settle = np.repeat(targets[-1:], 150, axis=0)
        moving = np.r_[False, np.ones(len(targets) - 1, bool), np.zeros(150, bool)]
        yield name, np.vstack((targets, settle)), moving


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--json', help='write the results here as well')
    arguments = parser.parse_args()
    q0 = start_on_line()
    results = {'load_average': [round(v, 2) for v in os.getloadavg()], 'runs': {}}
    for label, model, settings in configurations():
        for name, targets, moving in scenarios(q0):
            start = q0 if name not in ('step', 'preempt') else CONFIG.initial_positions
            positions, _ = stream(ActiveSetIK(model.with_limits(), settings), start, targets)
            row = figures(model, positions, targets, moving)
            results['runs'][f'{label} {name}'] = row
            zero = row['zero_velocity_share']
            print(f'{label} {name:8s} acc max {max(row["max_abs_acceleration"]):8.1f} '
                  f'zero-v {"-" if zero is None else f"{zero:.3f}"} '
                  f'tip ratio med {row["tip_speed_ratio_median"]:.2f} '
                  f'max {row["tip_speed_ratio_max"]:.2f} err moving '
                  f'{row["max_error_moving_m"]} final {row["final_error_m"]:.2g} m '
                  f'speed {row["final_speed"]:.2g}', flush=True)
        ik = ActiveSetIK(model.with_limits(), settings)
        _, times = stream(ik, q0, line(4.0, 1e-3), 1e-3, CONFIG.cycle_budget_fraction * 1e-3)
        p50, p99 = np.percentile(times * 1e6, [50, 99])
        results['runs'][f'{label} cycle 1kHz'] = {'p50_us': p50, 'p99_us': p99}
        print(f'{label} 1 kHz line cycle time p50 {p50:.1f} us, p99 {p99:.1f} us', flush=True)
    if arguments.json:
        with open(arguments.json, 'w') as stream_file:
            json.dump(results, stream_file, indent=1)


if __name__ == '__main__':
    main()

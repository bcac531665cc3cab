# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Posture benchmark: repeatable cycles with ``posture_weight``, and the primary task unaffected.

1. Repeatability: closed paths (circles in three planes, a figure-eight) tracked by the
   library's ``track()`` at 100 Hz for LAPS laps, position-only and full pose (the start
   orientation held), with the posture off and at WEIGHT towards the start configuration.
   Per run: the largest joint difference between the start of lap k and of lap 2 over all
   k <= LAPS (target < 0.1 deg), each joint's drift from lap 2 to lap LAPS, and the laps whose
   largest tracking error exceeds the first lap's by more than 1 nm (target: none). The
   library's default tolerance 1e-4 m, every start solved onto the path's first point.
2. The paper's circle (the slow constrained setting of the demo, 10 s) repeated 5 laps, both
   methods, in the paper's setting (no acceleration limits, the paper method's own stop) and
   with the packaged node configuration as shipped: no lap worse than the first.
3. Primary task: single-point success on the shared target set (benchmarks/targets.py, budget
   5 ms; success by forward kinematics) and the streaming runs of stream_bench.py (tracking
   error, p99 per period) with the posture at WEIGHT against off, in the same run (ROUNDS
   interleaved runs each, p99 the median of theirs: one run's p99 moves by 10-20 % on a
   shared machine, more than the target's margin). Targets:
   success and tracking error within 1 %, p99 at 1 kHz within +20 %. A stream with
   acceleration limits is chaotic: the posture-off run from a start PERTURBED rad away (every
   joint) is shown beside it, as the spread a tracking-error ratio has without any posture,
   and `nearby` is NEARBY_WALKS random walks, each from the start with a new solver, their
   periods taken together, since one walk's ratio moves by a few percent with its start.
   And per period, without a budget (deterministic): each period of the posture run is
   repeated with the posture off from the same state, velocity and target; the periods that
   do not converge must end bit for bit the same, and the largest excess of the posture
   period's error over that period's is shown.

    scripts/with_env.sh python benchmarks/posture_bench.py [--laps N] [--paper-laps N]
        [--count N] [--duration S] [--json PATH]
"""

import argparse
import dataclasses
import itertools
from pathlib import Path
import sys

import numpy as np
from pa10_active_set_ik import ActiveSetIK, ArmModel, Method, SolverSettings
from pa10_active_set_ik.ros.files import load_config
from pa10_active_set_ik_demo.offline import NO_ACCELERATION_LIMITS
from pa10_active_set_ik_demo.paper_tasks import path_positions, Run, SLOW, start_configuration

sys.path.insert(0, str(Path(__file__).resolve().parent))
import solve_bench  # noqa: E402  (the benchmarks folder is not a package)
import stream_bench  # noqa: E402
import targets as problem  # noqa: E402

WEIGHT = 0.1
LAPS = 20
RATE = 100.0                          # Hz, the node's default
HOME = problem.SEED_CONFIGURATION
REPEAT_DEG = 0.1                      # target: lap-start difference to lap 2
WORSE_M = 1e-9                        # a lap "exceeds" the first by more than this
PERTURBED = 1e-9                      # rad, the start of the noise-floor run
NEARBY_WALKS = 5                      # random walks of the `nearby` streams
ROUNDS = 5                            # interleaved off / on repetitions of the streams
# name: (lap time s, point on the path at phase a in [0, 2 pi)); the yz circle in 8 s, as in
# 4 s joint 1's velocity limit binds for the held orientation.
PATHS = {
    'circle_yz': (8.0, lambda a: np.array([0.6, 0.2 * np.sin(a), 0.5 + 0.2 * np.cos(a)])),
    'circle_xz': (4.0, lambda a: np.array([0.6 + 0.15 * np.cos(a), 0.0, 0.5 + 0.15 * np.sin(a)])),
    'circle_xy': (4.0, lambda a: np.array([0.6 + 0.15 * np.cos(a), 0.15 * np.sin(a), 0.3])),
    'eight_yz': (4.0, lambda a: np.array([0.6, 0.2 * np.sin(a), 0.6 + 0.1 * np.sin(2 * a)])),
}


def lap_targets(name: str) -> np.ndarray:
    """Return one lap of path ``name`` sampled at RATE (the first point not repeated)."""
    period, point = PATHS[name]
    samples = int(round(period * RATE))
    return np.array([point(2 * np.pi * k / samples) for k in range(samples)])


def laps_summary(q: np.ndarray, errors: np.ndarray, per_lap: int) -> dict:
    """Return lap-start differences to lap 2, per-joint drift and the laps worse than lap 1."""
    laps = len(q) // per_lap
    starts = q[::per_lap][:laps]
    worst = errors.reshape(laps, per_lap).max(axis=1)
    difference = np.degrees(np.abs(starts - starts[1]).max(axis=1))
    return {'lap_start_deg_vs_lap2': float(difference[2:].max()),
            'lap_start_q': starts.tolist(),
            'drift_lap2_to_last_deg': np.degrees(starts[-1] - starts[1]).round(3).tolist(),
            'lap_error_max_m': worst.tolist(),
            'laps_worse_than_first': int(np.count_nonzero(worst[1:] > worst[0] + WORSE_M))}


def repeatability(arm: ArmModel, laps: int) -> list:
    """Track every path for ``laps`` laps, position-only and full pose, posture off and on."""
    rows = []
    for name in PATHS:
        lap = lap_targets(name)
        start = ActiveSetIK(arm, SolverSettings(method='coupled', position_tolerance=1e-7)
                            ).solve(lap[0], HOME).q
        targets = np.tile(lap, (laps, 1))
        for full_pose in (False, True):
            rotations = (np.repeat(arm.pose(start)[None, :3, :3], len(targets), axis=0)
                         if full_pose else None)
            for weight in (0.0, WEIGHT):
                settings = SolverSettings(method='coupled', posture_weight=weight,
                                          rest_positions=tuple(start),
                                          orientation_weight=1.0 if full_pose else 0.0)
                track = ActiveSetIK(arm, settings).track(targets, 1.0 / RATE, start, rotations)
                summary = laps_summary(track.q, track.position_error, len(lap))
                rows.append({'path': name, 'full_pose': full_pose, 'posture_weight': weight,
                             'lap_time_s': PATHS[name][0], **summary})
    return rows


def paper_circle(laps: int) -> list:
    """
    Repeat the demo's slow constrained circle ``laps`` times, posture off and on, both methods.

    Two settings of the packaged config: ``paper``, the paper's (no acceleration limits, and
    for ``method: paper`` its own stop, PeriodStop.TOLERANCE), as make demo's paper runs and its
    repeated-laps figure; ``packaged``, the node's as shipped (acceleration limits, continuous
    stop), under which neither method tracks this circle (README, the posture).
    """
    rows = []
    run = Run('circle', SLOW, True)
    for setting, method, weight in itertools.product(('paper', 'packaged'), Method,
                                                     (0.0, WEIGHT)):
        overrides = {'method': method, 'posture_weight': weight}
        if setting == 'paper':
            overrides.update(NO_ACCELERATION_LIMITS)
            if method is Method.PAPER:
                overrides['period_stop'] = 'tolerance'
        config = load_config(overrides=overrides)
        start = start_configuration(config.model, run)
        lap = path_positions(run)[:-1]           # the last sample closes the circle
        # The laps alone: without the braking periods after the last sample.
        track = config.make_solver().track(np.tile(lap, (laps, 1)), config.period, start,
                                           come_to_rest=False)
        summary = laps_summary(track.q, track.position_error, len(lap))
        rows.append({'setting': setting, 'method': method, 'posture_weight': weight,
                     'laps': laps, **summary})
    return rows


def single_point(arm: ArmModel, count: int) -> list:
    """Return solve_bench's success per scenario on the shared targets, posture off and on."""
    target_set = problem.make_targets(arm, count)
    rows = []
    for full_pose, scenario in itertools.product((False, True), problem.SCENARIOS):
        base = solve_bench.settings_for('coupled', full_pose, problem.TIME_BUDGET, scenario)
        for weight in (0.0, WEIGHT):
            settings = dataclasses.replace(base, posture_weight=weight, rest_positions=tuple(HOME))
            result = solve_bench.run(arm, settings, target_set, full_pose, scenario)
            rows.append({'full_pose': full_pose, 'scenario': scenario.label,
                         'posture_weight': weight, **result})
    return rows


def streaming(duration: float, rounds: int = ROUNDS) -> list:
    """
    Return stream_bench's point runs at 1 kHz and 100 Hz with the posture off and on.

    Off and on run ``rounds`` times each, interleaved (off first in even rounds, on first in
    odd ones), every time from a new solver: ``time_us`` holds each percentile's median over
    the rounds and ``p99_rounds_us`` every round's p99, so that a ratio of p99s does not
    measure one noisy run; the error and convergence figures are the first round's.
    """
    rows = []
    base = load_config()
    start = start_configuration(base.model, Run('circle', SLOW, True))
    for rate in stream_bench.RATES:
        for task in ('circle', 'nearby'):
            configs = {weight: load_config(overrides={'control_rate': rate,
                                                      'posture_weight': weight})
                       for weight in (0.0, WEIGHT)}
            streams = ([stream_bench.nearby_targets(base.model, start, rate, duration,
                                                    problem.RANDOM_SEED + walk)
                        for walk in range(NEARBY_WALKS)] if task == 'nearby'
                       else [stream_bench.path_targets(task, rate, duration)])
            runs: dict = {weight: [] for weight in configs}
            for round_ in range(rounds):
                for weight in sorted(configs, reverse=bool(round_ % 2)):
                    runs[weight].append(joined(configs[weight], streams, start))
            for weight, config in configs.items():
                times = [run['time_us'] for run in runs[weight]]
                row = {'rate_hz': rate, 'target': task, 'posture_weight': weight,
                       'streams': len(streams), 'rounds': rounds, **runs[weight][0],
                       'time_us': {key: float(np.median([t[key] for t in times]))
                                   for key in times[0]},
                       'p99_rounds_us': [t['p99'] for t in times]}
                if weight:
                    checks = [same_state(config, targets, start) for targets in streams]
                    row['same_state'] = {
                        'unconverged_periods_differing': sum(
                            c['unconverged_periods_differing'] for c in checks),
                        'error_excess_max_m': max(c['error_excess_max_m'] for c in checks)}
                else:
                    row['perturbed_start_error_m'] = joined(config, streams,
                                                            start + PERTURBED)['error_m']
                rows.append(row)
    return rows


def joined(config, streams, start) -> dict:
    """Return stream_bench's summary of ``streams``, each from ``start`` with a new solver."""
    figures: dict = {}
    for targets in streams:
        for name, values in stream_bench.stream(config.make_solver(), targets, start,
                                                config.period, config.cycle_budget).items():
            figures.setdefault(name, []).extend(values)
    return stream_bench.summary(figures)


def same_state(config, targets, start) -> dict:
    """Stream ``targets`` with the posture, each period also off from the same state."""
    on = config.make_solver()
    off = ActiveSetIK(on.model, dataclasses.replace(on.settings, posture_weight=0.0))
    q, velocity = start, None
    differing, excess = 0, 0.0
    for target in targets:
        # The same warm start and goal motion as the posture solver's (step_period's state).
        off._period_held, off._period_target = on._period_held, on._period_target
        alone = off.step_period(q, target, config.period, velocity=velocity)
        period = on.step_period(q, target, config.period, velocity=velocity)
        differing += not alone.converged and period.q.tobytes() != alone.q.tobytes()
        excess = max(excess, period.position_error - alone.position_error)
        q, velocity = period.q, period.velocity
    return {'unconverged_periods_differing': differing, 'error_excess_max_m': excess}


def ratio(off: float, on: float) -> float:
    """Return on / off (1 when both are 0)."""
    return on / off if off else (1.0 if on == off else float('inf'))


def main(argv=None) -> dict:
    """Run the three parts; print their tables, write JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--laps', type=int, default=LAPS)
    parser.add_argument('--paper-laps', type=int, default=5,
                        help="laps of the paper's circle (at least 3)")
    parser.add_argument('--count', type=int, default=problem.COUNT)
    parser.add_argument('--duration', type=float, default=SLOW.duration, help='s per stream')
    parser.add_argument('--rounds', type=int, default=ROUNDS,
                        help='interleaved off / on runs of each stream (timing: their medians)')
    parser.add_argument('--json', type=Path, default=Path('bench_output/posture_bench.json'))
    args = parser.parse_args(argv)
    if args.rounds < 1:
        parser.error(f'--rounds must be at least 1, got {args.rounds}')
    arm = ArmModel.from_urdf()
    print(f"machine: {problem.machine()['cpu']}, load {stream_bench.load()}; posture weight "
          f'{WEIGHT:g} against 0, {args.laps} laps at {RATE:g} Hz')
    print(f"{'path':10} {'pose':5} {'weight':>6} {'lap-start vs lap 2 deg':>22} "
          f"{'laps > lap 1':>12} {'lap 1 err m':>11}  drift lap 2 -> {args.laps}, deg")
    laps = repeatability(arm, args.laps)
    for r in laps:
        print(f"{r['path']:10} {str(r['full_pose']):5} {r['posture_weight']:6g} "
              f"{r['lap_start_deg_vs_lap2']:22.4f} {r['laps_worse_than_first']:12d} "
              f"{r['lap_error_max_m'][0]:11.3e}  {r['drift_lap2_to_last_deg']}")
    on = [r for r in laps if r['posture_weight']]
    met = sum(r['lap_start_deg_vs_lap2'] < REPEAT_DEG and not r['laps_worse_than_first']
              for r in on)
    print(f'repeatability targets met with the posture: {met} of {len(on)} runs')
    paper = paper_circle(args.paper_laps)
    for r in paper:
        print(f"paper circle x{args.paper_laps}, {r['setting']} setting, {r['method']}, "
              f"weight {r['posture_weight']:g}: "
              f"lap max error m {np.round(r['lap_error_max_m'], 6).tolist()}, laps worse than "
              f"the first {r['laps_worse_than_first']}, drift {r['drift_lap2_to_last_deg']} deg")
    points = single_point(arm, args.count)
    for r in points:
        print(f"single point {'pose' if r['full_pose'] else 'position':8} {r['scenario']:22} "
              f"weight {r['posture_weight']:g}: success {r['success_rate']:.1%}, violations "
              f"{r['limit_violations']}, ms p50 {r['time_ms']['median']:.3f} "
              f"p99 {r['time_ms']['p99']:.3f}")
    streams = streaming(args.duration, args.rounds)
    print(f"{'Hz':>5} {'target':6} {'weight':>6} {'us p50':>7} {'us p99':>7} {'err max m':>9} "
          f"{'err rms m':>9}  off from a perturbed start / same state per period "
          f'(us: medians of {args.rounds} interleaved rounds)')
    for r in streams:
        if r['posture_weight']:
            check = r['same_state']
            extra = (f"unconverged periods differing {check['unconverged_periods_differing']}, "
                     f"error excess max {check['error_excess_max_m']:.2e} m")
        else:
            extra = f"err rms {r['perturbed_start_error_m']['rms']:9.3e} m"
        print(f"{r['rate_hz']:5.0f} {r['target']:6} {r['posture_weight']:6g} "
              f"{r['time_us']['median']:7.1f} {r['time_us']['p99']:7.1f} "
              f"{r['error_m']['max']:9.3e} {r['error_m']['rms']:9.3e}  {extra}")
    ratios = {}
    for full_pose, scenario in itertools.product((False, True), problem.SCENARIOS):
        off, on = (r['success_rate'] for r in points
                   if r['full_pose'] == full_pose and r['scenario'] == scenario.label)
        task = 'pose' if full_pose else 'position'
        ratios[f'success_{task}_{scenario.label}'] = ratio(off, on)
    for rate in stream_bench.RATES:
        for task in ('circle', 'nearby'):
            off, on = (r for r in streams if r['rate_hz'] == rate and r['target'] == task)
            prefix = f'{task}_{rate:g}hz'
            ratios[prefix + '_error_rms'] = ratio(off['error_m']['rms'], on['error_m']['rms'])
            ratios[prefix + '_error_rms_perturbed_off'] = ratio(
                off['error_m']['rms'], off['perturbed_start_error_m']['rms'])
            ratios[prefix + '_error_max'] = ratio(off['error_m']['max'], on['error_m']['max'])
            ratios[prefix + '_p99'] = ratio(off['time_us']['p99'], on['time_us']['p99'])
            print(f'{rate:5.0f} {task:6} p99 on / off by round: ' + ', '.join(
                f'{ratio(a, b):.3f}' for a, b in zip(off['p99_rounds_us'], on['p99_rounds_us'])))
    print('ratios posture on / off: ' + ', '.join(f'{k} {v:.4f}' for k, v in ratios.items()))
    payload = {'machine': problem.machine(), 'weight': WEIGHT, 'repeatability': laps,
               'paper_circle': paper, 'single_point': points, 'streaming': streams,
               'ratios': ratios}
    problem.write_json(args.json, payload)
    print(f'wrote {args.json}')
    return payload


if __name__ == '__main__':
    main()

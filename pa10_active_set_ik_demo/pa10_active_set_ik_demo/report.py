# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The demo's tables (Markdown, printed and written to results.md) and summary.json.

summary.json carries the same numbers as the tables in a form a program can check, plus each
run's start configuration, which a reader of the CSV needs for the first period's velocity.
The acceleration-limited runs get a section of their own: accelerations against their limits,
the error on the path's samples apart from the periods to rest.
"""

import json

import numpy as np

from pa10_active_set_ik import ArmModel, SolverSettings

from .metrics import ACCELERATION_SLACK, LIMIT_SLACK, Summary
from .offline import run_overrides
from .paper_tasks import CONTROL_PERIOD


def _deg(values) -> str:
    return ', '.join(f'{d:.1f}' if abs(d) >= 0.05 else '0.0' for d in np.degrees(values))


def _limit(lower: float, upper: float, scale: float) -> str:
    if np.isclose(-lower, upper):
        return f'±{upper * scale:.3g}'
    return f'[{lower * scale:.3g}, {upper * scale:.3g}]'


def _violations(counts, worst, scale, unit) -> str:
    parts = [f'j{i + 1}: {counts[i]} (+{worst[i] * scale:.3g} {unit})'
             for i in np.flatnonzero(counts)]
    return '; '.join(parts) or 'none'


def _number(value: float) -> str:
    """Three significant digits; rounding noise (a joint that never moves) shows as 0."""
    return f'{value:.3g}' if abs(value) >= 5e-4 else '0'


def _maxima(values, limits, scale, slack: float = LIMIT_SLACK) -> list:
    """Cells of per-joint maxima; bold where beyond the limit by more than rounding."""
    return [f'**{_number(v * scale)}**' if v > limit + slack else _number(v * scale)
            for v, limit in zip(values, limits)]


def _cost(summary: Summary) -> str:
    rose = int(summary.cost_rose.sum())
    shortened = int(summary.series.backtracked.sum())
    return (f'{rose} periods' if rose else 'never') + f' ({shortened} periods backtracked)'


def _table(header, rows) -> list:
    return (['| ' + ' | '.join(header) + ' |', '|' + ' --- |' * len(header)]
            + ['| ' + ' | '.join(str(cell) for cell in row) + ' |' for row in rows])


def _key(summary: Summary) -> list:
    run = summary.series.run
    return [run.setting.name, run.task, run.mode]


def markdown(summaries, model: ArmModel, settings: SolverSettings) -> str:
    """Return the runs table, the tracking/limits table and the per-joint maxima tables."""
    tolerance_mm = summaries[0].tolerance * 1e3
    runs = _table(
        ['setting', 'task', 'mode', 'duration (s)', 'samples', 'home (deg)', 'start (deg)'],
        [_key(s) + [f'{s.series.run.setting.duration:g}', len(s.error),
                    _deg(s.series.run.setting.home), _deg(s.series.start)] for s in summaries])
    tracking = _table(
        ['setting', 'task', 'mode', 'max error (mm)', 'RMS error (mm)',
         'velocity-bound periods', f'periods > {tolerance_mm:g} mm (of them velocity-bound)',
         'position limit exceeded: joint: periods (worst excess)',
         'velocity limit exceeded: joint: periods (worst excess)',
         'inner iterations (max/period)', 'cost rose'],
        [_key(s) + [f'{s.max_error * 1e3:.3g}', f'{s.rms_error * 1e3:.3g}',
                    int(s.velocity_bound.sum()) if s.series.run.enforce_limits else '-',
                    f'{int(s.beyond_tolerance.sum())} '
                    f'({int(np.sum(s.beyond_tolerance & s.velocity_bound))})',
                    _violations(s.position_violations, s.position_worst, 180 / np.pi, 'deg'),
                    _violations(s.velocity_violations, s.velocity_worst, 1.0, 'rad/s'),
                    f'{int(s.series.iterations.sum())} ({int(s.series.iterations.max())})',
                    _cost(s)]
         for s in summaries])
    reach = np.maximum(-model.lower, model.upper)
    joints = [f'j{i + 1} ' for i in range(model.n)]
    angles = _table(
        ['setting', 'task', 'mode'] + [j + _limit(lo, hi, 180 / np.pi) for j, lo, hi
                                       in zip(joints, model.lower, model.upper)],
        [_key(s) + _maxima(s.max_abs_q, reach, 180 / np.pi) for s in summaries])
    speeds = _table(
        ['setting', 'task', 'mode'] + [j + f'±{v:.3g}' for j, v
                                       in zip(joints, model.velocity_limits)],
        [_key(s) + _maxima(s.max_abs_velocity, model.velocity_limits, 1.0) for s in summaries])
    return '\n'.join(
        [f'Control period {CONTROL_PERIOD:g} s, one path sample per period; solver: q_i '
         f'{settings.q_gain}, eta {settings.learning_rate:g}, stopping error '
         f'{tolerance_mm:g} mm (squared error 1e-6), at most {settings.max_iterations} inner '
         'iterations per period.', '', *runs, '',
         'Tracking error (forward kinematics of the recorded joint positions) and limit '
         'violations:', '', *tracking, '',
         'Largest |joint angle| (deg) per joint; the header gives the limit, bold is beyond '
         'it:', '', *angles, '',
         'Largest |joint velocity| (rad/s) per joint; the header gives the limit, bold is '
         'beyond it:', '', *speeds, '']
        + _acceleration_lines([s for s in summaries if s.series.run.acceleration_limited],
                              model))


def _acceleration_lines(summaries, model: ArmModel) -> list:
    """Return the lines of the acceleration-limited runs' section: error, accelerations, rest."""
    if not summaries:
        return []
    first = summaries[0].series
    overrides = run_overrides(first.run, first.start)
    motion = _table(
        ['setting', 'task', 'mode', 'path samples', 'samples to rest',
         'max error on the path (mm)', 'RMS error on the path (mm)', 'error at rest (mm)',
         'acceleration limit exceeded: joint: periods (worst excess)',
         'largest |velocity| at the end (rad/s)'],
        [_key(s) + [s.series.run.samples, len(s.error) - s.series.run.samples,
                    f'{s.path_error.max() * 1e3:.3g}',
                    f'{np.sqrt(np.mean(s.path_error ** 2)) * 1e3:.3g}',
                    f'{s.error[-1] * 1e3:.3g}',
                    _violations(s.acceleration_violations, s.acceleration_worst, 1.0,
                                'rad/s^2'),
                    f'{np.abs(s.series.velocity[-1]).max():.3g}'] for s in summaries])
    joints = [f'j{i + 1} ±{a:.3g}' for i, a in enumerate(model.acceleration_limits)]
    accelerations = _table(
        ['setting', 'task', 'mode'] + joints,
        [_key(s) + _maxima(s.max_abs_acceleration, model.acceleration_limits, 1.0,
                           ACCELERATION_SLACK) for s in summaries])
    return [f'Acceleration-limited runs (beyond the paper): method {overrides["method"]}, '
            f'period_stop {overrides["period_stop"]}, the packaged acceleration limits; every '
            'played period, the path and the periods that settle on its last point and brake '
            'to rest, acceleration = velocity change per period from rest:', '', *motion, '',
            'Largest |joint acceleration| (rad/s^2) per joint; the header gives the limit, '
            'bold is beyond it:', '', *accelerations, '']


def summary_json(summaries) -> str:
    """Return every reported number of every run as JSON."""
    def entry(s: Summary) -> dict:
        run = s.series.run
        return {
            'name': run.name, 'task': run.task, 'setting': run.setting.name, 'mode': run.mode,
            'duration': run.setting.duration, 'samples': len(s.error),
            'home': list(run.setting.home), 'start': s.series.start.tolist(),
            'max_error': s.max_error, 'rms_error': s.rms_error,
            'periods_beyond_tolerance': int(s.beyond_tolerance.sum()),
            'periods_beyond_tolerance_unbound': s.beyond_tolerance_unbound,
            'periods_velocity_bound': int(s.velocity_bound.sum()),
            'max_abs_q': s.max_abs_q.tolist(), 'max_abs_velocity': s.max_abs_velocity.tolist(),
            'position_violations': s.position_violations.tolist(),
            'position_worst': s.position_worst.tolist(),
            'velocity_violations': s.velocity_violations.tolist(),
            'velocity_worst': s.velocity_worst.tolist(),
            'exceeds_position_limits_of_joints': s.exceeded('position'),
            'exceeds_velocity_limits_of_joints': s.exceeded('velocity'),
            'iterations_total': int(s.series.iterations.sum()),
            'iterations_max': int(s.series.iterations.max()),
            'periods_backtracked': int(s.series.backtracked.sum()),
            'periods_cost_rose': int(s.cost_rose.sum()),
            **(_acceleration_entry(s) if run.acceleration_limited else {})}
    return json.dumps({'control_period': CONTROL_PERIOD, 'tolerance': summaries[0].tolerance,
                       'runs': [entry(s) for s in summaries]}, indent=1)


def _acceleration_entry(s: Summary) -> dict:
    return {'path_samples': s.series.run.samples,
            'samples_to_rest': len(s.error) - s.series.run.samples,
            'max_path_error': float(s.path_error.max()), 'rest_error': float(s.error[-1]),
            'max_abs_acceleration': s.max_abs_acceleration.tolist(),
            'acceleration_violations': s.acceleration_violations.tolist(),
            'acceleration_worst': s.acceleration_worst.tolist()}

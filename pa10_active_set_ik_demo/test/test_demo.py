# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
make demo's claims, checked on real runs: the paper's two tasks through real ik_node processes.

The installed ``paper_demo`` runs once online (one ik_node process per run, over loopback DDS in
a domain of its own) and, at the same time, once with ``--offline``; conftest.py beside this
file starts both as soon as the session's tests are collected. Every check recomputes what it
needs from the recorded CSV series, the packaged YAML's limits and the model's forward
kinematics; the demo's own summary (summary.json, results.md) is only compared against, never
used as evidence.
"""

import csv
import json
from pathlib import Path
import struct

import numpy as np
from pa10_active_set_ik import ArmModel
from pa10_active_set_ik.ros.files import packaged_parameters_file, read_parameters_file
import pytest

pytestmark = pytest.mark.demo
RUNS = [f'{task}_{setting}_{mode}' for setting in ('fast', 'slow') for task in ('line', 'circle')
        for mode in ('unconstrained', 'constrained')]
CONSTRAINED = [run for run in RUNS if run.endswith('_constrained')]
UNCONSTRAINED = [run for run in RUNS if run.endswith('_unconstrained')]
ACCELERATION_LIMITED = [f'{task}_fast_acceleration_limited' for task in ('line', 'circle')]
PATH_SAMPLES = 105     # of the fast setting's path
PERIOD = 0.01          # s: the demo's control period
SLACK = 1e-9           # rad, rad/s: what the demo counts as rounding at a limit
FIGURE_SIZES = {'configuration': (1200, 600), 'angles': (1200, 800),
                'velocities': (1200, 800), 'error': (1000, 500), 'laps': (1200, 800),
                'accelerations': (1200, 800), 'loop': (900, 600)}
CLOSED_LOOP = '## The arm in the loop'     # results.md's section of the closed loop


@pytest.fixture(scope='module')
def online(demo_runs):
    return demo_runs['online']


@pytest.fixture(scope='module')
def offline(demo_runs):
    return demo_runs['offline']


def yaml_parameters() -> dict:
    return read_parameters_file(packaged_parameters_file())


def yaml_limits():
    """Position and velocity limits as the node is configured with them."""
    limits = yaml_parameters()
    names = [f'joint{i}' for i in range(1, 8)]
    return tuple(np.array([limits[f'joint_limits.{n}.{key}'] for n in names])
                 for key in ('min_position', 'max_position', 'max_velocity'))


def yaml_acceleration_limits() -> np.ndarray:
    limits = yaml_parameters()
    return np.array([limits[f'joint_limits.joint{i}.max_acceleration'] for i in range(1, 8)])


def read_series(directory: Path, run: str) -> dict:
    with open(directory / 'series' / f'{run}.csv', newline='') as stream:
        rows = list(csv.DictReader(stream))
    table = {name: np.array([float(row[name]) for row in rows]) for name in rows[0]}
    table['q'] = np.column_stack([table[f'q{i}'] for i in range(1, 8)])
    table['dq'] = np.column_stack([table[f'dq{i}'] for i in range(1, 8)])
    table['desired'] = np.column_stack([table[a] for a in ('x_d', 'y_d', 'z_d')])
    return table


def reported(directory: Path) -> dict:
    runs = json.loads((directory / 'summary.json').read_text())['runs']
    return {entry['name']: entry for entry in runs}


def velocities(directory: Path, run: str) -> np.ndarray:
    """Joint velocities from the recorded positions alone (start from summary.json)."""
    q = read_series(directory, run)['q']
    start = np.array(reported(directory)[run]['start'])
    return np.diff(np.vstack([start, q]), axis=0) / PERIOD


def tracking_errors(directory: Path, run: str) -> np.ndarray:
    series = read_series(directory, run)
    model = ArmModel.from_urdf()
    tips = np.array([model.position(q) for q in series['q']])
    return np.linalg.norm(tips - series['desired'], axis=1)


def violations(directory: Path, run: str):
    """Per joint: periods beyond the position limits, periods beyond the velocity limits."""
    lower, upper, speed = yaml_limits()
    q = read_series(directory, run)['q']
    outside = (q < lower - SLACK) | (q > upper + SLACK)
    too_fast = np.abs(velocities(directory, run)) > speed + SLACK
    return outside.sum(axis=0), too_fast.sum(axis=0)


def table_row(directory: Path, run: str) -> list:
    """Cells of the run's row in results.md's tracking table."""
    task, setting, mode = run.split('_')
    prefix = f'| {setting} | {task} | {mode} |'
    rows = [line for line in (directory / 'results.md').read_text().splitlines()
            if line.startswith(prefix) and 'backtracked' in line]     # the "cost rose" cell
    assert len(rows) == 1, rows
    return [cell.strip() for cell in rows[0].strip('|').split('|')]


def joints_named(cell: str) -> list:
    return sorted(int(part.split(':')[0].strip()[1:]) for part in cell.split(';')
                  if part.strip() != 'none')


def test_every_run_went_through_its_own_ik_node_process(online):
    directory, output = online
    assert 'ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST' in output
    for run in RUNS:
        log = (directory / 'logs' / f'{run}.log').read_text()
        assert 'path accepted' in log and 'method paper' in log, log
        expected = 'limits enforced' if run.endswith('_constrained') else 'NOT enforced'
        assert expected in log, log
    for run in ACCELERATION_LIMITED:
        log = (directory / 'logs' / f'{run}.log').read_text()
        assert 'path accepted' in log and 'method coupled' in log, log
        assert 'limits enforced' in log, log


def test_recorded_velocity_is_the_position_change_per_period(online):
    directory, _ = online
    for run in RUNS + ACCELERATION_LIMITED:
        recorded = read_series(directory, run)['dq']
        np.testing.assert_allclose(recorded, velocities(directory, run), rtol=0, atol=1e-9,
                                   err_msg=run)


def test_constrained_runs_never_leave_their_limits(online):
    directory, _ = online
    for run in CONSTRAINED:
        outside, too_fast = violations(directory, run)
        assert not outside.any() and not too_fast.any(), (run, outside, too_fast)
        summary = reported(directory)[run]
        assert summary['exceeds_position_limits_of_joints'] == []
        assert summary['exceeds_velocity_limits_of_joints'] == []


def test_constrained_runs_track_within_tolerance_unless_a_velocity_limit_binds(online):
    directory, _ = online
    tolerance = yaml_parameters()['position_tolerance']
    _, _, speed = yaml_limits()
    for run in CONSTRAINED:
        error = tracking_errors(directory, run)
        bound = np.any(np.abs(velocities(directory, run)) >= speed - SLACK, axis=1)
        beyond = error > tolerance + 1e-12
        assert not np.any(beyond & ~bound), (run, np.flatnonzero(beyond & ~bound))
        summary = reported(directory)[run]     # and the demo reports what happened
        assert summary['periods_beyond_tolerance'] == int(beyond.sum()), run
        assert summary['periods_velocity_bound'] == int(bound.sum()), run
        assert summary['max_error'] == pytest.approx(error.max(), rel=1e-12), run
        if '_slow_' in run:
            assert not beyond.any(), run
    # The paper-like fast circle cannot keep up under its velocity limits: tens of cm of lag,
    # bound in every period after the first, and reported as such.
    error = tracking_errors(directory, 'circle_fast_constrained')
    assert error.max() > 0.1
    assert reported(directory)['circle_fast_constrained']['periods_velocity_bound'] >= \
        len(error) - 1


def test_unconstrained_runs_exceed_exactly_the_limits_the_output_names(online):
    directory, _ = online
    for run in UNCONSTRAINED:
        outside, too_fast = violations(directory, run)
        summary = reported(directory)[run]
        assert summary['position_violations'] == outside.tolist(), run
        assert summary['velocity_violations'] == too_fast.tolist(), run
        cells = table_row(directory, run)
        assert joints_named(cells[7]) == [i + 1 for i in np.flatnonzero(outside)], cells
        assert joints_named(cells[8]) == [i + 1 for i in np.flatnonzero(too_fast)], cells


def test_fast_unconstrained_runs_show_the_papers_violations(online):
    directory, _ = online
    outside, too_fast = violations(directory, 'line_fast_unconstrained')
    assert np.flatnonzero(outside).tolist() == [1, 3]      # joints 2 and 4 out of range
    assert outside[1] > len(read_series(directory, 'line_fast_unconstrained')['t']) / 2
    assert np.flatnonzero(too_fast).tolist() == [1, 3]     # joints 2 and 4 too fast
    _, too_fast = violations(directory, 'circle_fast_unconstrained')
    assert np.flatnonzero(too_fast).tolist() == [0, 1, 2, 3]   # joints 1-4 too fast


def test_the_cost_never_rises_within_a_period(online):
    directory, _ = online
    model = ArmModel.from_urdf()
    for run in RUNS:
        series = read_series(directory, run)
        before = np.vstack([reported(directory)[run]['start'], series['q'][:-1]])
        cost_before = np.array([np.sum((model.position(q) - p) ** 2)
                                for q, p in zip(before, series['desired'])])
        cost_after = tracking_errors(directory, run) ** 2
        assert np.all(cost_after <= cost_before * (1 + 1e-12)), run
        assert reported(directory)[run]['periods_cost_rose'] == 0


def test_figures_are_written_with_their_pixel_sizes(online):
    directory, _ = online
    figures = sorted((directory / 'figures').glob('*.png'))
    assert len(figures) == 30          # 29 of the paper's runs, the closed loop's
    for figure in figures:
        header = figure.read_bytes()[:24]
        assert header[:8] == b'\x89PNG\r\n\x1a\n', figure
        kind = figure.stem.rsplit('_', 1)[1]
        assert struct.unpack('>II', header[16:24]) == FIGURE_SIZES[kind], figure
        assert figure.stat().st_size > 20_000, figure


def test_the_repeated_circle_returns_to_its_lap_start_only_with_the_posture(online):
    directory, _ = online
    with open(directory / 'series' / 'circle_repeated_laps.csv', newline='') as stream:
        rows = list(csv.DictReader(stream))
    runs = {}
    for row in rows:
        runs.setdefault(float(row['posture_weight']), []).append(row)
    assert sorted(runs) == [0.0, 0.1] and all(len(laps) == 20 for laps in runs.values())
    lower, upper, _ = yaml_limits()
    model = ArmModel.from_urdf()
    lap = np.linspace(0.0, 2 * np.pi, 1001)[:-1]
    circle = np.column_stack([0.2 + 0.4 * np.cos(lap), 0.2 + 0.4 * np.sin(lap),
                              np.full(len(lap), 0.7)])
    starts, errors = {}, {}
    for weight, laps in runs.items():
        q = np.array([[float(row[f'q{i}']) for i in range(1, 8)] for row in laps])
        assert np.all(q >= lower) and np.all(q <= upper)
        # How far each lap's first configuration is from the circle's first point, recomputed.
        errors[weight] = np.linalg.norm([model.position(c) - circle[0] for c in q], axis=1)
        starts[weight] = np.degrees(np.abs(q - q[1]).max(axis=1))
    assert np.all(errors[0.1] <= yaml_parameters()['position_tolerance'])
    assert starts[0.1][2:].max() < 0.1          # repeats from lap 2 on
    assert starts[0.0][2:].max() > 1.0          # drifts without the posture


def test_online_and_offline_give_the_same_numbers(online, offline):
    # Exactly the same: the node tracks the same float64 targets from the same float64 start
    # (passed as repr text, which round-trips) with the same solver code, and DDS and the CSV
    # carry float64 unchanged. Any difference at all means the node computed something else.
    (on, _), (off, _) = online, offline
    for run in RUNS + ACCELERATION_LIMITED:
        a, b = read_series(on, run), read_series(off, run)
        for column in a:
            assert np.array_equal(a[column], b[column]), (
                run, column, np.max(np.abs(a[column] - b[column])))
    # The closed loop (online only) follows, timed by a real mock_arm: not repeatable.
    paper, closed = (on / 'results.md').read_text().split(CLOSED_LOOP)
    assert paper.rstrip('\n') == (off / 'results.md').read_text().rstrip('\n')
    assert CLOSED_LOOP not in (off / 'results.md').read_text()
    assert reported(on) == reported(off)


def test_the_closed_loop_commands_keep_every_limit_and_the_arm_within_the_tolerance(online):
    """From the CSV: commands by their stamps against the YAML's limits; the measured gap."""
    directory, _ = online
    with open(directory / 'series' / 'closed_loop.csv', newline='') as stream:
        rows = list(csv.DictReader(stream))
    time = np.array([float(row['time']) for row in rows])
    commanded = np.array([[float(row[f'commanded_{j}']) for j in range(1, 8)] for row in rows])
    measured = np.array([[float(row[f'measured_{j}']) for j in range(1, 8)] for row in rows])
    lower, upper, velocity_limits = yaml_limits()
    assert np.all(commanded >= lower) and np.all(commanded <= upper)
    periods = np.round(np.diff(time) / PERIOD)
    assert np.all(periods >= 1) and np.allclose(np.diff(time), periods * PERIOD, atol=1e-6)
    velocity = np.diff(commanded, axis=0) / PERIOD      # one period's step per command
    assert np.all(np.abs(velocity) <= velocity_limits * (1 + 1e-9))
    acceleration = np.abs(np.diff(velocity, axis=0)) / PERIOD
    assert np.all(acceleration <= yaml_acceleration_limits() * (1 + 1e-6) + 1e-6)
    gap = np.max(np.abs(commanded - measured), axis=1)
    assert 0.01 < gap.max() <= 0.2              # it lags, within resync_tolerance's default
    assert gap[-1] < 1e-3                       # and catches up at rest


def test_acceleration_limited_runs_keep_every_limit_on_every_sample_and_end_at_rest(online):
    directory, _ = online
    lower, upper, speed = yaml_limits()
    acceleration_limit = yaml_acceleration_limits()
    tolerance = yaml_parameters()['position_tolerance']
    for run in ACCELERATION_LIMITED:
        series = read_series(directory, run)
        q, dq = series['q'], series['dq']
        # From rest before the first period, the velocity change per period.
        acceleration = np.diff(np.vstack([np.zeros(7), dq]), axis=0) / PERIOD
        assert np.all(q >= lower - SLACK) and np.all(q <= upper + SLACK), run
        assert np.all(np.abs(velocities(directory, run)) <= speed + SLACK), run
        assert np.all(np.abs(acceleration) <= acceleration_limit + SLACK / PERIOD), (
            run, np.abs(acceleration).max(axis=0))
        # The path, then periods on its last point until the arm is at rest.
        assert len(q) > PATH_SAMPLES, run
        assert np.all(series['desired'][PATH_SAMPLES:] == series['desired'][PATH_SAMPLES - 1])
        assert np.all(dq[-1] == 0.0) and np.all(q[-1] == q[-2]), run
        assert tracking_errors(directory, run)[-1] <= tolerance, run
        # The continuous rule: after the first sample (where it starts) the arm keeps moving
        # along the path, never standing still within the tolerance.
        assert np.all(np.any(dq[1:PATH_SAMPLES] != 0.0, axis=1)), run
        summary = reported(directory)[run]
        assert summary['acceleration_violations'] == [0] * 7, run
        assert summary['samples_to_rest'] == len(q) - PATH_SAMPLES, run
        np.testing.assert_allclose(summary['max_abs_acceleration'],
                                   np.abs(acceleration).max(axis=0), rtol=1e-12, atol=0)
    # The fast line needs more than its limits allow at the start: it binds there.
    line = read_series(directory, ACCELERATION_LIMITED[0])['dq']
    assert np.any(np.isclose(np.abs(np.diff(line, axis=0)) / PERIOD, acceleration_limit,
                             rtol=1e-6))

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""LoopHealth on a fake clock: the window's figures, and OK / WARN / ERROR with the reason."""

import math

from hypothesis import given, settings, strategies as st
import numpy as np
from pa10_active_set_ik.ros.health import Level, LoopHealth, WINDOW
import pytest

PERIOD = 0.01
WORKERS = (2, 2)


def health_after(count: int, lateness=None, compute=None, skipped=None) -> LoopHealth:
    """Return a LoopHealth that recorded ``count`` periods, the last one beginning at 10 s."""
    health = LoopHealth(PERIOD)
    for k in range(count):
        health.record(10.0 - (count - 1 - k) * PERIOD,
                      0.0 if lateness is None else lateness[k],
                      0.0 if compute is None else compute[k],
                      0 if skipped is None else skipped[k])
    return health


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.floats(0.0, 0.05), st.floats(0.0, 0.05)), min_size=1,
                max_size=300))
def test_the_figures_are_those_of_the_periods_in_the_window(periods):
    lateness, compute = (np.array(column) for column in zip(*periods))
    health = health_after(len(periods), lateness, compute)
    report = health.report(10.0, WORKERS, 0, 3, 1)
    kept = [k for k in range(len(periods))
            if 10.0 - (len(periods) - 1 - k) * PERIOD >= 10.0 - WINDOW]
    assert report.level == Level.OK, report.message
    assert report.values['rate (Hz)'] == pytest.approx(len(kept) / WINDOW)
    assert report.values['lateness p99 (ms)'] == pytest.approx(
        np.percentile(lateness[kept] * 1e3, 99))
    assert report.values['lateness max (ms)'] == pytest.approx(lateness[kept].max() * 1e3)
    assert report.values['compute p99 (ms)'] == pytest.approx(
        np.percentile(compute[kept] * 1e3, 99))
    assert report.values['solve_ik calls served'] == 3
    assert report.values['paths being solved'] == 1


def test_skipped_periods_and_a_missing_worker_warn_with_the_reason():
    health = health_after(100, skipped=[0] * 99 + [4])
    report = health.report(10.0, (1, 2), 0, 0, 0)
    assert report.level == Level.WARN
    assert '4 periods skipped' in report.message
    assert '1 solver worker(s) not running' in report.message


def test_a_replaced_worker_warns_once():
    health = health_after(100)
    assert health.report(10.0, WORKERS, 1, 0, 0).level == Level.WARN
    again = health.report(10.0, WORKERS, 1, 0, 0)
    assert again.level == Level.OK, again.message


def test_a_loop_without_a_period_for_three_periods_is_an_error():
    health = health_after(100)
    assert health.report(10.05, WORKERS, 0, 0, 0).level == Level.OK
    stalled = health.report(10.2, WORKERS, 0, 0, 0)
    assert stalled.level == Level.ERROR and stalled.message.startswith('control loop stalled')
    never = LoopHealth(PERIOD).report(10.0, WORKERS, 0, 0, 0)
    assert never.level == Level.ERROR and math.isnan(never.values['lateness p50 (ms)'])


def test_the_measured_state_age_is_reported_only_with_feedback():
    health = health_after(10)
    assert 'measured state age (s)' not in health.report(10.0, WORKERS, 0, 0, 0).values
    waiting = health.report(10.0, WORKERS, 0, 0, 0, math.nan).values
    assert math.isnan(waiting['measured state age (s)'])
    assert health.report(10.0, WORKERS, 0, 0, 0, 0.3).values['measured state age (s)'] == 0.3

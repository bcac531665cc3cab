# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The node's health, without ROS: the control loop's timing over a window, and a verdict.

The control loop records each period it runs (:meth:`LoopHealth.record`, a few appends); the
node publishes :meth:`LoopHealth.report` on /diagnostics about once a second.
"""

from collections import deque
from dataclasses import dataclass
from enum import IntEnum
import math
import threading

import numpy as np

WINDOW = 1.0            # s of periods a report covers
STALLED_PERIODS = 3     # the loop stalled: no period began for this many periods (and 0.1 s)


class Level(IntEnum):
    """A report's level (values match diagnostic_msgs/DiagnosticStatus's)."""

    OK = 0
    WARN = 1
    ERROR = 2


@dataclass(frozen=True)
class Report:
    """What /diagnostics says of the node: a level, why, and the figures."""

    level: Level
    message: str
    values: dict


class LoopHealth:
    """The periods of the last WINDOW and the counters a report compares with the last one."""

    def __init__(self, period: float):
        self.period = period
        self._lock = threading.Lock()
        self._periods: deque = deque()     # (start time, lateness, compute time, skipped)
        self._last_replaced = 0

    def record(self, start: float, lateness: float, compute: float, skipped: int) -> None:
        """Record one period: when it began (s, monotonic), how late, and its compute time."""
        with self._lock:
            self._periods.append((start, lateness, compute, skipped))
            while self._periods and self._periods[0][0] < start - WINDOW:
                self._periods.popleft()

    def report(self, now: float, workers: tuple[int, int], replaced: int, served: int,
               paths: int, measured_age: float | None = None) -> Report:
        """
        Return the report at ``now`` (s, monotonic): OK, WARN or ERROR with the reason.

        ``workers`` (alive, expected); ``replaced`` workers replaced since start-up; ``served``
        solve_ik calls; ``paths`` being solved; ``measured_age`` (s) of the newest measured
        state with feedback (NaN: none yet; None: no feedback, no such value).
        """
        with self._lock:
            periods = [p for p in self._periods if p[0] >= now - WINDOW]
        lateness = np.array([p[1] for p in periods]) * 1e3
        compute = np.array([p[2] for p in periods]) * 1e3
        skipped = sum(p[3] for p in periods)
        last = periods[-1][0] if periods else -math.inf
        values = {
            'rate (Hz)': len(periods) / WINDOW,
            'lateness p50 (ms)': _percentile(lateness, 50),
            'lateness p99 (ms)': _percentile(lateness, 99),
            'lateness max (ms)': float(lateness.max()) if len(lateness) else math.nan,
            'compute p99 (ms)': _percentile(compute, 99),
            'skipped periods': skipped,
            'workers alive': workers[0], 'workers': workers[1],
            'workers replaced': replaced, 'solve_ik calls served': served,
            'paths being solved': paths,
        }
        if measured_age is not None:
            values['measured state age (s)'] = measured_age
        newly = replaced - self._last_replaced
        self._last_replaced = replaced
        if now - last > max(STALLED_PERIODS * self.period, 0.1):
            return Report(Level.ERROR, f'control loop stalled: no period for '
                          f'{now - last:.3g} s', values)
        problems = []
        if skipped:
            problems.append(f'{skipped} periods skipped in the last {WINDOW:g} s')
        if newly:
            problems.append(f'{newly} solver worker(s) died and were replaced')
        if workers[0] < workers[1]:
            problems.append(f'{workers[1] - workers[0]} solver worker(s) not running')
        if problems:
            return Report(Level.WARN, '; '.join(problems), values)
        return Report(Level.OK, f'control loop at {len(periods) / WINDOW:g} Hz', values)


def _percentile(values: np.ndarray, q: float) -> float:
    return float(np.percentile(values, q)) if len(values) else math.nan

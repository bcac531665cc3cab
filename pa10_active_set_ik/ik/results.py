# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""What the solver returns: the status of a loop and the result of each kind of call."""

from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray


class Status(StrEnum):
    """How an iteration loop ended (a solve, or one control period)."""

    CONVERGED = 'converged'            # the tolerances are met
    MAX_ITERATIONS = 'max_iterations'  # the iteration limit ended it first
    TIME_BUDGET = 'time_budget'        # the time budget ended it first
    INTERRUPTED = 'interrupted'        # the caller's should_stop() ended it first
    STALLED = 'stalled'                # a (constrained) stationary point: no descent left
    # A control period ended short of the target with a velocity (or acceleration) bound
    # holding the step: no descent left within the period's budget, or steps gaining under
    # loop.PERIOD_PROGRESS of the cost ('coupled') or, for 'paper' under acceleration limits,
    # under loop.PERIOD_GAIN of the period's gain. The next period goes on.
    VELOCITY_LIMITED = 'velocity_limited'


@dataclass(frozen=True)
class IKResult:
    """Outcome of :meth:`~pa10_active_set_ik.ActiveSetIK.solve`."""

    q: NDArray[np.float64]
    converged: bool
    position_error: float
    orientation_error: float
    iterations: int
    status: Status
    backtracks: int
    seed_clamped: bool
    cases: NDArray[np.int8]        # Case of each joint at the last step
    restarts: int = 0


@dataclass(frozen=True)
class PeriodResult:
    """Outcome of one control period, :meth:`~pa10_active_set_ik.ActiveSetIK.step_period`."""

    q: NDArray[np.float64]
    velocity: NDArray[np.float64]
    position_error: float
    orientation_error: float
    converged: bool
    iterations: int
    cases: NDArray[np.int8]
    backtracked: bool
    compute_time: float
    status: Status
    acceleration: NDArray[np.float64]      # rad/s^2: (velocity - the previous period's) / dt


@dataclass(frozen=True)
class TrackResult:
    """Per-period arrays of :meth:`~pa10_active_set_ik.ActiveSetIK.track` (first axis: period)."""

    q: NDArray[np.float64]
    velocity: NDArray[np.float64]
    position_error: NDArray[np.float64]
    orientation_error: NDArray[np.float64]
    converged: NDArray[np.bool_]
    iterations: NDArray[np.int64]
    cases: NDArray[np.int8]
    backtracked: NDArray[np.bool_]
    compute_time: NDArray[np.float64]      # s spent in each period's step_period
    acceleration: NDArray[np.float64]      # rad/s^2, from the velocity before each period

    @classmethod
    def of(cls, periods: list) -> 'TrackResult':
        """Return the periods (a list of PeriodResult) as per-period arrays."""
        return cls(*(np.array([getattr(p, name) for p in periods])
                     for name in cls.__dataclass_fields__))

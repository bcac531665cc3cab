# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""What the solver returns: how a loop ended, a solve's answer and each control period's."""

from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from enum import StrEnum
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .numerics import Array


class Status(StrEnum):
    """How an iteration loop ended (a solve, or one control period)."""

    CONVERGED = 'converged'            # the tolerances are met
    MAX_ITERATIONS = 'max_iterations'  # the iteration limit ended it first
    TIME_BUDGET = 'time_budget'        # the time budget ended it first
    INTERRUPTED = 'interrupted'        # the caller's should_stop() ended it first
    STALLED = 'stalled'                # a (constrained) stationary point: no descent left
    # A control period held short of its target by a velocity (or acceleration) bound; the
    # next period goes on (doc/design.md, "One loop per job").
    VELOCITY_LIMITED = 'velocity_limited'


@dataclass(frozen=True)
class IKResult:
    """
    Outcome of :meth:`~pa10_active_set_ik.ActiveSetIK.solve`.

    Attributes
    ----------
    q
        The answer, rad (m for a prismatic joint).
    converged
        Whether it meets the tolerances.
    position_error
        Its tip position error, m.
    orientation_error
        Its orientation error, rad (0 without a target orientation).
    iterations
        Steps taken over every attempt.
    status
        How the last attempt ended.
    backtracks
        Trials refused by the cost test.
    seed_clamped
        Whether the seed was outside the limits and clamped into them.
    cases
        The ``Case`` of each joint at the last step.
    restarts
        Attempts from a new seed (``method='coupled'``).

    """

    q: Array
    converged: bool
    position_error: float
    orientation_error: float
    iterations: int
    status: Status
    backtracks: int
    seed_clamped: bool
    cases: NDArray[np.int8]
    restarts: int = 0


def _column(dtype: type, per_joint: bool = False) -> Any:
    """Declare a field of :class:`Period` and the layout of its column in a tracked path."""
    return field(metadata={'dtype': dtype, 'per_joint': per_joint})


@dataclass(frozen=True, kw_only=True)
class Period:
    """
    The outcome of one control period: the record every per-period report derives from.

    Attributes
    ----------
    q
        Joint positions at the end of the period, rad.
    velocity
        Their change over the period divided by dt, rad/s.
    position_error
        Tip position error to the period's target, m.
    orientation_error
        Orientation error, rad (0 without a target orientation).
    converged
        Whether the tolerances are met.
    iterations
        Inner iterations of the period.
    cases
        The ``Case`` of each joint at the last step.
    backtracked
        Whether a trial was refused by the cost test.
    compute_time
        Seconds spent in the period's call.
    acceleration
        (velocity - the previous period's) / dt, rad/s^2.

    """

    q: Array = _column(np.float64, per_joint=True)
    velocity: Array = _column(np.float64, per_joint=True)
    position_error: float = _column(np.float64)
    orientation_error: float = _column(np.float64)
    converged: bool = _column(np.bool_)
    iterations: int = _column(np.int64)
    cases: NDArray[np.int8] = _column(np.int8, per_joint=True)
    backtracked: bool = _column(np.bool_)
    compute_time: float = _column(np.float64)
    acceleration: Array = _column(np.float64, per_joint=True)


PERIOD_FIELDS = tuple(column.name for column in fields(Period))
"""The names of :class:`Period`'s fields, in order: the columns of a tracked path."""


def empty_columns(count: int, n: int) -> dict[str, NDArray[Any]]:
    """Return uninitialised columns of ``count`` periods of an ``n``-joint arm, by field."""
    return {column.name: np.empty((count, n) if column.metadata['per_joint'] else count,
                                  column.metadata['dtype']) for column in fields(Period)}


@dataclass(frozen=True, kw_only=True)
class PeriodResult(Period):
    """
    Outcome of :meth:`~pa10_active_set_ik.ActiveSetIK.step_period` or ``brake``.

    Attributes
    ----------
    status
        How the period's loop ended.

    """

    status: Status


@dataclass(frozen=True)
class TrackResult:
    """
    One array per field of :class:`Period`, over the periods of a track (first axis).

    :meth:`~pa10_active_set_ik.ActiveSetIK.track` returns it; the fields are
    :data:`PERIOD_FIELDS` in their order.
    """

    q: Array
    velocity: Array
    position_error: Array
    orientation_error: Array
    converged: NDArray[np.bool_]
    iterations: NDArray[np.int64]
    cases: NDArray[np.int8]
    backtracked: NDArray[np.bool_]
    compute_time: Array
    acceleration: Array

    @classmethod
    def of(cls, periods: Sequence[Period]) -> 'TrackResult':
        """Return the periods' fields stacked, one array each."""
        return cls(**{name: np.array([getattr(p, name) for p in periods])
                      for name in PERIOD_FIELDS})

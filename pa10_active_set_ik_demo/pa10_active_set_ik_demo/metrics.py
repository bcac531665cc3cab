# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
What the demo reports about a run, recomputed from its joint series alone.

doc/design.md, "The demo's metrics: from the joint series alone".
"""

from dataclasses import dataclass

import numpy as np

from pa10_active_set_ik import ArmModel

from .paper_tasks import CONTROL_PERIOD
from .series import Series

LIMIT_SLACK = 1e-9      # rad, rad/s: closer to a limit than this is rounding, not a violation
COST_SLACK = 1e-12      # relative: a cost "rose" only by more than rounding
ACCELERATION_SLACK = LIMIT_SLACK / CONTROL_PERIOD   # rad/s^2: a velocity's rounding per period


@dataclass(frozen=True)
class Summary:
    """The table row of one run, and the per-period error and binding flags behind it."""

    series: Series
    tolerance: float                  # m
    error: np.ndarray                 # (K,) m, |FK(q_k) - p_d,k|
    velocity_bound: np.ndarray        # (K,) some joint at its velocity limit (constrained)
    max_abs_q: np.ndarray             # (n,) rad
    max_abs_velocity: np.ndarray      # (n,) rad/s
    position_violations: np.ndarray   # (n,) periods beyond the position limits
    position_worst: np.ndarray        # (n,) rad beyond, 0 if none
    velocity_violations: np.ndarray   # (n,) periods beyond the velocity limit
    velocity_worst: np.ndarray        # (n,) rad/s beyond, 0 if none
    cost_rose: np.ndarray             # (K,) bool
    acceleration: np.ndarray          # (K, n) rad/s^2 over period k
    acceleration_violations: np.ndarray   # (n,) periods beyond the acceleration limit
    acceleration_worst: np.ndarray    # (n,) rad/s^2 beyond, 0 if none

    @property
    def max_error(self) -> float:
        """Return the largest tracking error, m."""
        return float(self.error.max())

    @property
    def rms_error(self) -> float:
        """Return the root-mean-square tracking error, m."""
        return float(np.sqrt(np.mean(self.error ** 2)))

    @property
    def max_abs_acceleration(self) -> np.ndarray:
        """Return the largest |joint acceleration| per joint, rad/s^2."""
        return np.abs(self.acceleration).max(axis=0)

    @property
    def path_error(self) -> np.ndarray:
        """Return the tracking error of the path's own samples (not settling, braking)."""
        return self.error[:self.series.run.samples]

    @property
    def beyond_tolerance(self) -> np.ndarray:
        """Return the per-period flags of an error above the stopping tolerance."""
        return self.error > self.tolerance + 1e-12

    @property
    def beyond_tolerance_unbound(self) -> int:
        """Return how many periods miss the tolerance with no velocity limit binding."""
        return int(np.sum(self.beyond_tolerance & ~self.velocity_bound))

    def exceeded(self, kind: str) -> list:
        """Return the joints (1-based) beyond their 'position' or 'velocity' limit."""
        counts = self.position_violations if kind == 'position' else self.velocity_violations
        return [int(i) + 1 for i in np.flatnonzero(counts)]


def summarise(series: Series, model: ArmModel, tolerance: float) -> Summary:
    """Compute every reported number of a run from its series and the model's limits."""
    tips = np.array([model.position(q) for q in series.q])
    error = np.linalg.norm(tips - series.desired, axis=1)
    before = np.vstack([series.start, series.q[:-1]])
    tips_before = np.array([model.position(q) for q in before])
    cost_before = 0.5 * np.sum((tips_before - series.desired) ** 2, axis=1)
    cost_after = 0.5 * error ** 2
    speed = np.abs(series.velocity)
    below = np.maximum(model.lower - series.q, 0.0)
    above = np.maximum(series.q - model.upper, 0.0)
    position_excess = np.maximum(below, above)
    velocity_excess = np.maximum(speed - model.velocity_limits, 0.0)
    bound = np.any(speed >= model.velocity_limits - LIMIT_SLACK, axis=1)
    from_rest = np.vstack([np.zeros(model.n), series.velocity])
    acceleration = np.diff(from_rest, axis=0) / CONTROL_PERIOD
    acceleration_excess = np.maximum(np.abs(acceleration) - model.acceleration_limits, 0.0)
    return Summary(
        series=series, tolerance=tolerance, error=error,
        velocity_bound=bound & series.run.enforce_limits,
        max_abs_q=np.abs(series.q).max(axis=0), max_abs_velocity=speed.max(axis=0),
        position_violations=np.sum(position_excess > LIMIT_SLACK, axis=0),
        position_worst=_worst(position_excess),
        velocity_violations=np.sum(velocity_excess > LIMIT_SLACK, axis=0),
        velocity_worst=_worst(velocity_excess),
        cost_rose=cost_after > cost_before * (1.0 + COST_SLACK), acceleration=acceleration,
        acceleration_violations=np.sum(acceleration_excess > ACCELERATION_SLACK, axis=0),
        acceleration_worst=_worst(acceleration_excess, ACCELERATION_SLACK))


def _worst(excess: np.ndarray, slack: float = LIMIT_SLACK) -> np.ndarray:
    """Return the largest excess per joint, 0 where it is rounding only."""
    worst = excess.max(axis=0)
    return np.where(worst > slack, worst, 0.0)

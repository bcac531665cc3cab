# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The per-joint bounds on a step, which of them holds each joint, and the paper's cases.

Both bounds of every step contain 0 (doc/design.md, "Step bounds that contain zero").
"""

from enum import IntEnum

import numpy as np
from numpy.typing import NDArray

from .numerics import Array, clip

Interval = tuple[Array, Array]


class Side(IntEnum):
    """Which bound of a joint holds its step (an int8 array of them is called ``held``)."""

    LOWER = -1
    FREE = 0
    UPPER = 1


class Case(IntEnum):
    """
    Which constraints of a joint are active at the step (values match IKStatus.CASE_*).

    The paper's four, VELOCITY standing for a control period's motion bound; ACCELERATION is
    that bound where the acceleration window or a braking bound makes it tighter than the
    velocity limit.
    """

    FREE = 0
    VELOCITY = 1
    POSITION = 2
    BOTH = 3
    ACCELERATION = 4


VELOCITY_CASES = frozenset((Case.VELOCITY, Case.BOTH, Case.ACCELERATION))


class StepBounds:
    """
    The bounds lo <= d <= hi on the step d of every iteration of one loop; both contain 0.

    Parameters
    ----------
    lower, upper
        The joint limits (n,); every iterate stays inside them (+-inf: none).
    reach
        The joint motion allowed (n,), per iteration (``start`` None) or over the
        whole loop from ``start`` (a control period's velocity budget), or None.
    start
        Where the loop's motion is counted from, or None.
    motion
        Instead of ``reach``, the interval (lo, hi) of the loop's motion from
        ``start`` (:func:`.motion_limits.motion_box`), which need not contain 0.
    velocity_reach
        With ``motion``, the velocity limit's part of it (v_max dt): a side
        of the box inside it is reported as ACCELERATION.

    """

    def __init__(self, lower: Array, upper: Array, reach: Array | None = None,
                 start: Array | None = None, motion: Interval | None = None,
                 velocity_reach: Array | None = None):
        self.lower, self.upper = lower, upper
        self.motion: Interval | None = (-reach, reach) if reach is not None else motion
        # Per side (lower, upper): the joints whose motion bound is tighter than v_max dt.
        self._tighter = None if motion is None or velocity_reach is None else (
            (motion[0] > -velocity_reach).tolist(), (motion[1] < velocity_reach).tolist())
        self._start = start
        # box(q) when it is the same for every iteration of the loop (a solve, a period).
        self.fixed_box: Interval | None = (lower, upper) if self.motion is None else (
            None if start is None else (np.maximum(lower, start + self.motion[0]),
                                        np.minimum(upper, start + self.motion[1])))
        self._unbounded: Interval | None = None       # velocity() without a motion bound, once
        self._at: Array | None = None                  # the last iterate of at(), and its bounds
        self._at_bounds: tuple[Interval, Interval] | None = None

    def box(self, q: Array) -> Interval:
        """Return (lower, upper) on the trial q + d: the same bounds, on configurations."""
        if self.fixed_box is not None:
            return self.fixed_box
        assert self.motion is not None
        return (np.maximum(self.lower, q + self.motion[0]),
                np.minimum(self.upper, q + self.motion[1]))

    def position(self, q: Array) -> Interval:
        """Return the joint-limit bounds on d at q, which must be inside the limits."""
        # Every iterate is inside (the seed and every trial are clamped), and a rounded
        # difference keeps the sign of the exact one, so lower - q <= 0 <= upper - q exactly.
        return self.lower - q, self.upper - q

    def velocity(self, q: Array) -> Interval:
        """Return the motion bounds on d at q (what is left of a shared budget)."""
        if self.motion is None:
            if self._unbounded is None:
                n = len(self.lower)
                self._unbounded = np.full(n, -np.inf), np.full(n, np.inf)
            return self._unbounded
        if self._start is None:
            return self.motion
        moved = q - self._start
        return np.minimum(self.motion[0] - moved, 0.0), np.maximum(self.motion[1] - moved, 0.0)

    def at(self, q: Array) -> tuple[Interval, Interval]:
        """
        Return (position(q), velocity(q)), kept for the last q asked about.

        A loop asks at the iterate it steps from for the step, again for each retry and for
        the cases; its iterates are new arrays, never changed in place, so q is the same
        object each time.
        """
        bounds = self._at_bounds
        if q is not self._at or bounds is None:
            bounds = self._at_bounds = self.position(q), self.velocity(q)
            self._at = q
        return bounds

    def step(self, q: Array) -> Interval:
        """Return (lo, hi): both bounds of every joint as one interval."""
        if self.motion is None:
            return self.position(q)
        position, velocity = self.at(q)
        return np.maximum(position[0], velocity[0]), np.minimum(position[1], velocity[1])

    def clamp(self, trial: Array) -> Array:
        """Return ``trial`` clamped to the joint limits (a step to a bound may round past it)."""
        return clip(trial, self.lower, self.upper)

    def cases(self, held: NDArray[np.int8] | None, q: Array) -> NDArray[np.int8]:
        """
        Return the Case of each joint whose step from ``q`` is held at its ``held`` side.

        The held bound is the tighter of the two on that side (both when they are equal); a
        motion bound inside the velocity limit is ACCELERATION (:meth:`labelled`).
        """
        if held is None:
            return np.zeros(len(q), np.int8)
        (below, above), (slowest, fastest) = self.at(q)
        cases = []
        sides = held.tolist()
        for side, position_lo, position_hi, velocity_lo, velocity_hi in zip(
                sides, below.tolist(), above.tolist(), slowest.tolist(), fastest.tolist()):
            if not side:
                cases.append(0)
                continue
            position, velocity = ((position_hi, velocity_hi) if side > 0
                                  else (-position_lo, -velocity_lo))
            cases.append((position <= velocity) * Case.POSITION
                         + (velocity <= position) * Case.VELOCITY)
        return self._labelled(cases, sides)

    def labelled(self, cases: NDArray[np.int8], sides: NDArray[np.int8]) -> NDArray[np.int8]:
        """Return ``cases`` with VELOCITY as ACCELERATION where that side's bound is tighter."""
        if self._tighter is None:
            return cases
        return self._labelled(cases.tolist(), sides.tolist())

    def _labelled(self, cases: list[int], sides: list[int]) -> NDArray[np.int8]:
        """Return the cases as an array, VELOCITY as ACCELERATION where :meth:`labelled` says."""
        if self._tighter is not None:
            low, high = self._tighter
            cases = [Case.ACCELERATION
                     if case == Case.VELOCITY and (high[i] if side > 0 else low[i]) else case
                     for i, (case, side) in enumerate(zip(cases, sides))]
        return np.array(cases, np.int8)


def containing(lower: Array, upper: Array, q: Array) -> Interval:
    """
    Return the position limits widened to contain ``q`` where it is outside them.

    A start outside its limits (a measured state a hair beyond a soft limit) then moves only
    back towards them: the widened side is where it is. The same arrays when it is inside.
    """
    if ((q >= lower) & (q <= upper)).all():
        return lower, upper
    return np.minimum(lower, q), np.maximum(upper, q)


def velocity_held(cases: NDArray[np.int8]) -> bool:
    """Return whether some joint's step is held by its velocity or motion bound (``Case``)."""
    return not VELOCITY_CASES.isdisjoint(cases.tolist())

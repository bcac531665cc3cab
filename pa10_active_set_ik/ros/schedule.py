# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""When the control loop's next cycle is due, at absolute deadlines, on any clock."""

from collections.abc import Callable
import time


class PeriodSchedule:
    """
    Periods k = 0, 1, 2, ... of length ``period`` from the first reading of ``clock``.

    A cycle starts within its own period or not at all: when the loop is late (a cycle or the
    machine overran), the periods already past are skipped, never made up in a burst.
    ``current`` is the index k of the period begun last (-1 before the first), ``start`` the
    clock's reading at which period 0 begins.
    """

    def __init__(self, period: float, clock: Callable[[], float] = time.monotonic):
        self.period = period
        self.clock = clock
        self.start = clock()
        self.current = -1
        self._next = 0          # the next period to run

    def due(self) -> float:
        """Return the clock's reading at which the period begun last was due to begin."""
        return self.start + self.current * self.period

    def delay(self) -> float:
        """Return the seconds until the next period starts (negative if it has begun)."""
        return self.start + self._next * self.period - self.clock()

    def begin(self) -> int:
        """Start the cycle of the current period; return how many periods were skipped."""
        current = max(self._next, int((self.clock() - self.start) / self.period))
        skipped = current - self._next
        self._next = current + 1
        self.current = current
        return skipped

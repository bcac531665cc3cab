# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Log messages at most once an interval, decided before rclpy's logger is called.

rclpy's logger looks up the calling frame and its source file before its own throttle
(``throttle_duration_sec``) drops a call: 0.3-1.3 ms a call here, which in a flood of bad input
is the whole period of the executor or of the control loop (doc/design.md, "The executor's
load").
"""

from collections.abc import Callable
import math
import threading
import time


class Throttle:
    """Whether a message may go out now: at most one per ``interval`` s of ``clock``."""

    def __init__(self, interval: float, clock: Callable[[], float] = time.monotonic):
        self._interval = interval
        self._clock = clock
        self._next = -math.inf
        self._lock = threading.Lock()       # the executor's and the loop's threads share one

    def __call__(self) -> bool:
        """Return True, and start a new interval, if the last one has passed."""
        now = self._clock()
        with self._lock:
            if now < self._next:
                return False
            self._next = now + self._interval
            return True

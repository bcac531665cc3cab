# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Log messages at most once an interval, decided before rclpy's logger is called.

rclpy's logger looks up the calling frame and its source file before its own throttle
(``throttle_duration_sec``) drops a call: 0.3-1.3 ms a call here, which in a flood of bad input
is the whole period of the executor or of the control loop (doc/design.md, "The executor's
load"). The control loop's warnings are logged from the executor's thread (:class:`LaterLog`).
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
        self._lock = threading.Lock()       # called from any thread

    def __call__(self) -> bool:
        """Return True, and start a new interval, if the last one has passed."""
        now = self._clock()
        with self._lock:
            if now < self._next:
                return False
            self._next = now + self._interval
            return True


class LaterLog:
    """
    The newest warning of one kind, noted in any thread and logged from another (:meth:`flush`).

    The control loop notes its warnings and an executor timer logs them, so that the logger's
    cost is never paid inside the loop's period; at most one a ``throttle`` interval goes out.
    """

    def __init__(self, log: Callable[[str], object], throttle: Throttle):
        self._log, self._throttle = log, throttle
        self._message: str | None = None
        self._lock = threading.Lock()

    def note(self, message: str) -> None:
        """Keep ``message`` for the next :meth:`flush`, in place of one not logged yet."""
        with self._lock:
            self._message = message

    def flush(self, force: bool = False) -> None:
        """Log the message noted last, if there is one and the throttle (or ``force``) lets it."""
        with self._lock:
            message = self._message
            if message is None or not (self._throttle() or force):
                return
            self._message = None
        self._log(message)

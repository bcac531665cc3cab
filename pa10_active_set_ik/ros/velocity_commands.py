# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Velocity commands for an arm that integrates them, without ROS: its drift corrected, safely.

The reasoning: doc/design.md, "The arm in the loop" (velocity commands).
"""

from collections.abc import Sequence
import math

import numpy as np
from numpy.typing import NDArray

from ..ik.motion_limits import braking_reach, JointLimits, velocity_window

Array = NDArray[np.float64]
# s: a velocity command corrects the position error its arm has summed up over this time.
CORRECTION_TIME = 0.1
# s: the measurement delay and velocity-loop lag the position bound allows for.
IN_FLIGHT_TIME = 0.2


class VelocityCommands:
    """
    The velocity commands sent, and how far they may have moved the arm beyond its measurement.

    ``sent`` is the command sent last (rad/s). The arm that integrates the commands is
    where it was measured plus the commands it has taken since, which a late measurement or a
    lagging velocity loop has not shown yet: at most those of the last IN_FLIGHT_TIME, summed
    over whichever of its recent stretches moved each joint farthest either way.
    """

    def __init__(self, q: Array, dt: float):
        self.sent = np.zeros_like(q)
        self._moves = np.zeros((max(1, round(IN_FLIGHT_TIME / dt)), len(q)))   # a ring
        self._next = 0
        self.extent = (q.copy(), q.copy())     # rad: the arm's lowest and highest reach
        self._measured: Sequence[float] | None = None   # the measured positions of the reach
        self._measured_q = q.copy()            # the same, as an array
        self._since = np.zeros_like(q)         # rad: the commands' moves since they came

    def restart(self, velocity: Array) -> None:
        """Go on from a measured state moving at ``velocity`` (a start, a resync)."""
        self.sent = velocity.copy()

    def command(self, velocity: Array, q: Array, measured: Sequence[float] | None, dt: float,
                limits: JointLimits, distrusted: Sequence[float] | None = None) -> Array:
        """
        Return and send the command of a period that steps from ``q`` at ``velocity``.

        The error of q against the arm, ``measured`` plus the commands' moves since that state
        came, is corrected over CORRECTION_TIME (None, a stale state: no correction): a state
        that comes a period in ten is corrected once, not for ten periods. The reach is made
        anew from a measured state that is new (the same positions object as the last
        period's is not), and otherwise goes on from the last.
        The command keeps the velocity limits and the acceleration window after the one sent
        last, and can stop before each position limit from the arm's reach, also if held a
        period more (:func:`held_reach`). A joint read beyond a limit, in the newest measured
        state or in ``distrusted`` (positions read off the commands, which the node holds as an
        offset), is never commanded farther out: where the window would, it stops at once.
        """
        if measured is None or measured is self._measured:     # nothing new: on from the last
            lowest, highest = self.extent
        else:
            order = (self._next - 1 - np.arange(len(self._moves))) % len(self._moves)
            recent = np.cumsum(self._moves[order], axis=0)        # the last 1, 2, ... moves
            self._measured, self._measured_q = measured, np.array(measured, dtype=float)
            self._since[:] = 0.0
            lowest = self._measured_q + np.minimum(recent.min(axis=0), 0.0)
            highest = self._measured_q + np.maximum(recent.max(axis=0), 0.0)
        reads = self._measured_q.tolist()
        error = np.zeros_like(q) if measured is None else q - self._measured_q - self._since
        wanted = velocity + error / CORRECTION_TIME
        command = []
        for v, last, top, bottom, upper, lower, v_max, a, b, read, off in zip(
                wanted.tolist(), self.sent.tolist(), highest.tolist(), lowest.tolist(),
                limits.upper.tolist(), limits.lower.tolist(), limits.velocity.tolist(),
                limits.acceleration.tolist(), limits.deceleration.tolist(), reads,
                reads if distrusted is None else distrusted):
            h = b * dt * dt
            fastest = min(v_max, held_reach(upper - top, h) / dt)           # V n B
            slowest = max(-v_max, -held_reach(bottom - lower, h) / dt)
            low, high = velocity_window(last, a * dt, b * dt)               # A
            v = min(max(min(max(v, slowest), fastest), low), high)
            if (v > 0.0 and (read > upper or off > upper)
                    or v < 0.0 and (read < lower or off < lower)):
                v = 0.0                 # read beyond the limit ahead: never farther out
            command.append(v)
        self.sent = np.array(command)
        move = self.sent * dt
        self._since += move
        self._moves[self._next] = move
        self._next = (self._next + 1) % len(self._moves)
        self.extent = (lowest + np.minimum(move, 0.0), highest + np.maximum(move, 0.0))
        return self.sent


def held_reach(room: float, h: float) -> float:
    """
    Return a step d >= 0 that can stop within ``room`` even if held one period more (Eq. B2).

    A controller holds a velocity command until the next one: one that comes a period late
    moves the arm by d once more, so d + S(d) <= room. Both S(d) <= room - braking_reach(room)
    (far from the limit: nearly its full speed) and S(d) <= room / 2 (near it, as d <= S(d):
    the arm still closes in) do.
    """
    if room == math.inf:
        return room
    return max(braking_reach(room - braking_reach(room, h), h), braking_reach(room / 2, h))

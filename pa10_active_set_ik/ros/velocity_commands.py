# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Velocity commands for an arm that integrates them, without ROS: its drift corrected, safely.

The reasoning: doc/design.md, "The arm in the loop" (velocity commands).
"""

import math

import numpy as np
from numpy.typing import NDArray

from ..ik.motion_limits import braking_reach, JointLimits, velocity_window

Array = NDArray[np.float64]
# s: a velocity command corrects the position error its arm has summed up over this time.
CORRECTION_TIME = 0.1


class VelocityCommands:
    """
    The velocity commands sent, and where they have taken an arm that integrates them.

    ``sent`` is the command sent last (rad/s), ``position`` the state the arm was measured in
    at the last start plus the commands sent since, integrated (rad): where such an arm goes,
    whatever its lag or the age of its measurements.
    """

    def __init__(self, q: Array):
        self.sent = np.zeros_like(q)
        self.position = q.copy()

    def restart(self, q: Array, velocity: Array) -> None:
        """Start again from a measured state ``q`` moving at ``velocity`` (a start, a resync)."""
        self.position, self.sent = q.copy(), velocity.copy()

    def command(self, velocity: Array, q: Array, measured: Array | None, dt: float,
                limits: JointLimits) -> Array:
        """
        Return and send the command of a period that steps from ``q`` at ``velocity``.

        The error q - ``measured`` is corrected over CORRECTION_TIME (None, a stale state: no
        correction). The command keeps the velocity limits and the acceleration window after
        the one sent last, and can stop before each position limit from the farther of the
        measured state and ``position``, also if held a period more (:func:`held_reach`): a
        late measurement makes the error look larger than it is, and a lagging arm reaches
        ``position`` later.
        """
        error = np.zeros_like(q) if measured is None else q - measured
        wanted = velocity + error / CORRECTION_TIME
        seen = [self.position] if measured is None else [self.position, measured]
        ahead, behind = np.maximum.reduce(seen).tolist(), np.minimum.reduce(seen).tolist()
        command = []
        for v, last, top, bottom, upper, lower, v_max, a, b in zip(
                wanted.tolist(), self.sent.tolist(), ahead, behind, limits.upper.tolist(),
                limits.lower.tolist(), limits.velocity.tolist(), limits.acceleration.tolist(),
                limits.deceleration.tolist()):
            h = b * dt * dt
            fastest = min(v_max, held_reach(upper - top, h) / dt)           # V n B
            slowest = max(-v_max, -held_reach(bottom - lower, h) / dt)
            low, high = velocity_window(last, a * dt, b * dt)               # A
            v = min(max(v, slowest), fastest)
            command.append(min(max(v, low), high))
        self.sent = np.array(command)
        self.position = self.position + self.sent * dt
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

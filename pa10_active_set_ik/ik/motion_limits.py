# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
r"""
Acceleration limits and the discrete braking bound: the per-joint motion box of a period.

A control period of length dt moves joint i by d (its velocity is v1 = d / dt) from the
velocity v0 of the previous period. Four per-joint intervals bound d:

    position      P: lower - q <= d <= upper - q
    velocity      V: |d| <= v_max dt
    acceleration  A: v1 - v0 within a dt of v0, where a is the deceleration limit b while the
                     joint slows down (v1 between 0 and v0), else the acceleration limit a
    braking       B: after this period the joint can still stop before its position limits,
                     slowing by at most b dt per period

The braking bound, for the discrete period (moving up; the lower limit is the mirror image).
Braking as hard as allowed after this period, the joint moves max(0, d - k h) in period
k = 1, 2, ... with h = b dt^2, so its stopping distance counting this period is

    S(d) = d + sum_{k>=1} max(0, d - k h) = (m + 1) (d - m h / 2),   m = floor(d / h)   (B1)

(the m positive terms are an arithmetic series). S is continuous, piecewise linear and
increasing, with S(m h) = h m (m + 1) / 2, a triangular number of h. B asks S(d) <= r,
r = upper - q >= 0; its largest d is on the piece whose m is the largest with
h m (m + 1) / 2 <= r:

    m = floor((sqrt(1 + 8 r / h) - 1) / 2),    d_max(r) = r / (m + 1) + m h / 2          (B2)

(0 <= d_max <= r; as h -> 0 it tends to r, and for r >> h to sqrt(2 b r) dt, the continuous
v^2 = 2 b s.)

Reachable states and why the box P n V n A n B is never empty. Call a state (q, v0)
*brakeable* when lower <= q <= upper, |v0| <= v_max and braking from it stops inside the
limits: sum_{k>=1} max(0, |v0| dt - k h) <= the distance to the limit v0 moves towards (B3).
A joint at rest inside its limits is brakeable. From a brakeable state the braking step
v1* = sign(v0) max(0, |v0| - b dt) is in every interval: in A (it slows by at most b dt), in
V (|v1*| <= |v0|), in B (its stopping distance S(|v1*| dt) is exactly the sum in B3) and so in
P (d <= S(d)). And every d of the box leads to a brakeable state: P keeps q + d inside, V
bounds v1, B is B3 for the next period. So a run that starts at rest, takes its steps in the
box and changes limits only to ones under which its state is brakeable (:func:`brakeable`)
never meets an empty box. Computed in floating point, or from a state that is not brakeable,
each interval is intersected with the box of the ones before it in the order P n V, A, B and
clipped into it when they do not overlap (:func:`narrowed`): the box is never empty, the
position and velocity limits always hold, and the acceleration limit holds unless they
forbid it.
"""

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
Interval = tuple[Array, Array]
GOAL_DAMPING = 1e-4     # m^2 (task units squared); keeps goal_step finite near singularities


def velocity_window(v0: Array, acceleration: Array, deceleration: Array,
                    dt: float) -> Interval:
    """
    Return the interval of v1 the acceleration limits allow after v0 (A).

    Slowing down (v1 between 0 and v0) is bounded by ``deceleration``, anything else
    (speeding up, reversing) by ``acceleration``, as ros2_control's limiters do. Slowing by
    the full deceleration when a reversal is within reach of the acceleration too joins both.
    """
    up, down = acceleration * dt, deceleration * dt
    magnitude = np.abs(v0)
    # Towards zero: slow down by up to b dt; past zero only if b dt reaches it.
    towards = np.where(magnitude > down, magnitude - down, np.minimum(0.0, magnitude - up))
    away = magnitude + up
    positive = v0 >= 0.0
    return np.where(positive, towards, -away), np.where(positive, away, -towards)


def stopping_distance(d: Array, h: Array) -> Array:
    """Return S(d) of Eq. (B1) for d >= 0 and h = b dt^2 > 0 (+inf: no deceleration limit)."""
    m = np.floor(d / h)
    return (m + 1.0) * d - _triangle_times(m, h)


def braking_reach(r: Array, h: Array) -> Array:
    """Return the largest d >= 0 with S(d) <= r (Eq. B2), for h = b dt^2 > 0 (or +inf)."""
    r = np.maximum(r, 0.0)
    ratio = r / h
    m = np.floor((np.sqrt(1.0 + 8.0 * ratio) - 1.0) / 2.0)
    # The rounded square root may be one off: step m to the largest h m (m + 1) / 2 <= r.
    m = np.where(m * (m + 1.0) / 2.0 > ratio, m - 1.0, m)
    m = np.where((m + 1.0) * (m + 2.0) / 2.0 <= ratio, m + 1.0, m)
    return r / (m + 1.0) + _triangle_times(m, h) / (m + 1.0)


def _triangle_times(m: Array, h: Array) -> Array:
    """Return h m (m + 1) / 2, and 0 for m = 0 also where h is infinite (0 * inf is nan)."""
    return np.multiply(m * (m + 1.0) / 2.0, h, out=np.zeros_like(m), where=m > 0.0)


def narrowed(box: Interval, bound: Interval) -> Interval:
    """Return ``bound`` clipped into ``box``: their intersection, or the nearest end of box."""
    lo, hi = box
    return np.clip(bound[0], lo, hi), np.clip(bound[1], lo, hi)


def goal_step(jacobian: Array, error: Array, damping: float = GOAL_DAMPING) -> Array:
    """Return the joint motion to the target to first order: -J^T (J J^T + damping I)^-1 e."""
    gram = jacobian @ jacobian.T
    gram[np.diag_indices_from(gram)] += damping
    return -jacobian.T @ np.linalg.solve(gram, error)


def motion_box(q: Array, v0: Array, dt: float, lower: Array, upper: Array,
               velocity_limits: Array, acceleration: Array, deceleration: Array,
               goal: Array | None = None) -> Interval:
    """
    Return the bounds (lo, hi) on this period's d from the velocity, acceleration and braking.

    ``goal`` (:func:`goal_step`): brake towards the target as towards a position limit at
    q + goal, last (G, after B), so that the arm stops at a target rather than passing it by
    its stopping distance and oscillating about it (a per-period optimum cannot foresee that).

    The box is built inside the position limits (P n V first, then A, then B, see the module
    docstring), so that the caller's StepBounds, which adds them, keeps it non-empty; an end
    the position limits hold is returned as -inf or +inf, to be reported as theirs.
    """
    position = lower - q, upper - q
    reach = velocity_limits * dt
    window = velocity_window(v0, acceleration, deceleration, dt)
    h = deceleration * dt * dt
    box = narrowed(position, (-reach, reach))
    box = narrowed(box, (window[0] * dt, window[1] * dt))
    lo, hi = narrowed(box, (-braking_reach(q - lower, h), braking_reach(upper - q, h)))
    if goal is not None:
        lo, hi = narrowed((lo, hi), (np.where(goal < 0.0, -braking_reach(-goal, h), -np.inf),
                                     np.where(goal > 0.0, braking_reach(goal, h), np.inf)))
    return np.where(lo <= position[0], -np.inf, lo), np.where(hi >= position[1], np.inf, hi)


def braking_step(v0: Array, deceleration: Array, dt: float) -> Array:
    """Return v1* = sign(v0) max(0, |v0| - b dt): the velocity after braking hardest."""
    return np.sign(v0) * np.maximum(0.0, np.abs(v0) - deceleration * dt)


def unbrakeable(q: Array, v0: Array, dt: float, lower: Array, upper: Array,
                velocity_limits: Array, deceleration: Array) -> NDArray[np.bool_]:
    """Return, per joint, whether (q, v0) is not brakeable (B3) under these limits."""
    h = deceleration * dt * dt
    ahead = np.where(v0 >= 0.0, upper - q, q - lower)
    braked = np.abs(braking_step(v0, deceleration, dt)) * dt
    # B3's sum is the stopping distance of the braking step, S(|v1*| dt) (module docstring).
    return ((q < lower) | (q > upper) | (np.abs(v0) > velocity_limits)
            | (stopping_distance(braked, h) > ahead))

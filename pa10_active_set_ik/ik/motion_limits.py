# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Acceleration limits and the discrete braking bound: the per-joint motion box of a period.

The intervals P, V, A, B and the stages L and G, the braking bound's Eqs. B1-B3 and why the
box is never empty: doc/design.md, "The motion box".
"""

from collections.abc import Sequence
from functools import lru_cache
import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from .bounds import Interval
from .numerics import Array, solve, solve_rows
BRAKING_MARGIN = 1e-10  # rad (m); see braking_reach
HUGE = 1e300            # stands for an infinite h = b dt^2 in stopping_distance
ROUNDING = 1e-9         # relative allowance of unbrakeable() for the rounding of dq / dt
STOP_SLACK = 1e-9       # relative shortening of B2's continuous limit
GOAL_DAMPING = 1e-4     # m^2 (task units squared); keeps goal_step finite near singularities
EXACT_ROOT = 1e15       # beyond this many braking periods, B2 takes its continuous limit
WELL_INSIDE = 1.0 - 1e-6    # of the room: a stopping distance so far inside leaves d alone
_SQRT2 = math.sqrt(2.0)


def velocity_window(v0: float, up: float, down: float) -> tuple[float, float]:
    """
    Return the interval of v1 the acceleration limits allow after v0 (A), up = a dt, down = b dt.

    Slowing down (v1 between 0 and v0) is bounded by the deceleration b, anything else by the
    acceleration a; a reversal only where slowing to zero is, by min(a, b).
    """
    magnitude = abs(v0)
    # Towards zero: slow down by up to b dt; past zero only if b dt reaches it.
    slowed, past = magnitude - down, magnitude - up
    past = past if past < 0.0 else 0.0
    towards = slowed if slowed >= past else past
    away = magnitude + up
    if math.copysign(1.0, v0) < 0.0:
        return -away, -towards
    return towards, away


def stopping_distance(d: Array, h: Array) -> Array:
    """Return S(d) of Eq. (B1) for d >= 0 and h = b dt^2 > 0 (+inf: no deceleration limit)."""
    h = np.minimum(h, HUGE)
    m = np.floor(d / h)
    return (m + 1.0) * d - m * (m + 1.0) / 2.0 * h


def braking_reach(r: float, h: float) -> float:
    """
    Return the largest d >= 0 with S(d) <= r (Eq. B2), for h = b dt^2 > 0 (or +inf).

    With a deceleration limit, r is shortened by BRAKING_MARGIN first: the velocities dq / dt
    of the periods that follow are rounded, and the braking they add up to must not round
    onto the limit. r = +inf (a joint without that position limit) gives +inf.
    """
    if h == math.inf or r == math.inf:   # no deceleration or position limit: m = 0, d_max = r
        return r if r > 0.0 else 0.0
    r -= BRAKING_MARGIN
    if r < 0.0:
        r = 0.0
    root = math.sqrt(r) / math.sqrt(h)      # sqrt(r / h), which cannot overflow
    if root > EXACT_ROOT:           # m past exact floats: B2's limit sqrt(2 b r) dt, shortened
        return _SQRT2 * math.sqrt(r) * math.sqrt(h) * (1.0 - STOP_SLACK)
    ratio = r / h
    m = float(math.floor((math.sqrt(1.0 + 8.0 * ratio) - 1.0) / 2.0))
    # The rounded square root may be one off: step m to the largest h m (m + 1) / 2 <= r.
    if m * (m + 1.0) / 2.0 > ratio:
        m -= 1.0
    if (m + 1.0) * (m + 2.0) / 2.0 <= ratio:
        m += 1.0
    return (r + m * (m + 1.0) / 2.0 * h) / (m + 1.0)


def clipped(x: float, low: float, high: float) -> float:
    """Return x clipped into [low, high]: low unless x is above it, then high unless below."""
    x = x if x > low else low
    return x if x < high else high


def goal_step(jacobian: Array, errors: Array, damping: float = GOAL_DAMPING) -> Array:
    """
    Return the joint motion to the target to first order: -J^T (J J^T + damping I)^-1 e.

    Parameters
    ----------
    jacobian
        The task Jacobian J (m, n).
    errors
        The task error e (m,), or k of them (k, m).
    damping
        The damping, task units squared.

    Returns
    -------
    Array
        The motion (n,), or k of them (k, n).

    """
    gram = jacobian.dot(jacobian.T)
    gram += damped_identity(len(gram), damping)
    return -(solve(gram, errors) if errors.ndim == 1 else solve_rows(gram, errors)).dot(jacobian)


@lru_cache(maxsize=16)
def damped_identity(m: int, damping: float) -> Array:
    """Return damping I (m, m), read only, made once per size and damping."""
    identity = damping * np.eye(m)
    identity.flags.writeable = False
    return identity


class Leash(NamedTuple):
    """
    The band a period's motion keeps to as far as its limits allow.

    Around the arm's measured state, which commands must not run away from (doc/design.md,
    "The arm in the loop").

    Attributes
    ----------
    centre
        The band's middle per joint, rad (floats).
    half_width
        How far it reaches on either side of it, rad.

    """

    centre: Sequence[float]
    half_width: float


class JointLimits(NamedTuple):
    """
    The limits a period's motion box is built from, per joint.

    Attributes
    ----------
    lower
        Lower position limits, rad (-inf: none).
    upper
        Upper position limits, rad (+inf: none).
    velocity
        Velocity limits, rad/s.
    acceleration
        Acceleration limits, rad/s^2 (+inf: none).
    deceleration
        Deceleration limits, rad/s^2 (+inf: none).

    """

    lower: Array
    upper: Array
    velocity: Array
    acceleration: Array
    deceleration: Array


class TargetMotion(NamedTuple):
    """
    Where the target is from the arm, and how fast it moves, in joint space.

    Attributes
    ----------
    goal
        The joint motion to the target, rad (:func:`goal_step`).
    velocity
        The joint velocity that follows the target, rad/s.

    """

    goal: Array
    velocity: Array


def motion_box(q: Array, v0: Array, dt: float, limits: JointLimits,
               target: TargetMotion | None = None, leash: Leash | None = None) -> Interval:
    """
    Return the bounds (lo, hi) on a period's motion d: the motion box of doc/design.md.

    Parameters
    ----------
    q
        The configuration at the start of the period (n,), inside the position limits.
    v0
        The previous period's velocity (n,), rad/s.
    dt
        The control period, s.
    limits
        The joint limits.
    target
        The target's motion (stage G), or None.
    leash
        The band to keep to (stage L), or None.

    Returns
    -------
    Interval
        The box, inside the position limits and never empty; an end the position limits hold
        is -inf or +inf.

    """
    n = len(q)
    goals = [0.0] * n if target is None else target.goal.tolist()
    follows = [0.0] * n if target is None else (target.velocity * dt).tolist()
    centres, half = ([None] * n, 0.0) if leash is None else leash
    los, his = [], []
    for q_i, v_i, low, high, v_max, a, b, g, follow, centre in zip(
            q.tolist(), v0.tolist(), limits.lower.tolist(), limits.upper.tolist(),
            limits.velocity.tolist(), limits.acceleration.tolist(),
            limits.deceleration.tolist(), goals, follows, centres):
        below, above = low - q_i, high - q_i                # P
        reach = v_max * dt
        lo, hi = clipped(-reach, below, above), clipped(reach, below, above)   # P n V
        slowest, fastest = velocity_window(v_i, a * dt, b * dt)
        lo, hi = clipped(slowest * dt, lo, hi), clipped(fastest * dt, lo, hi)  # A
        h = b * dt * dt
        # B; d_max >= 0 cannot narrow a side the box does not reach (lo >= 0, hi <= 0), nor
        # one whose limit is beyond its stopping distance.
        lo, hi = (lo if lo >= 0.0 else clipped(lo, lo, hi) if _stops_within(-below, h, -lo)
                  else clipped(-braking_reach(-below, h), lo, hi),
                  hi if hi <= 0.0 or _stops_within(above, h, hi)
                  else clipped(braking_reach(above, h), lo, hi))
        if centre is not None:                               # L, on the sides it moves to
            room = centre + half - q_i
            if hi > 0.0 and not _stops_within(room, h, hi):
                hi = clipped(braking_reach(room, h), lo, hi)
            room = q_i - (centre - half)
            if lo < 0.0 and not _stops_within(room, h, -lo):
                lo = -clipped(braking_reach(room, h), -hi, -lo)
        if g > 0.0:                                          # G
            hi = _brake_before(hi, lo, follow, g, h)
        elif g < 0.0:
            lo = -_brake_before(-lo, -hi, -follow, -g, h)
        los.append(-math.inf if lo <= below else lo)
        his.append(math.inf if hi >= above else hi)
    return np.array(los), np.array(his)


def _brake_before(hi: float, lo: float, follow: float, room: float, h: float) -> float:
    """
    Return ``hi`` lowered so that the joint stops within ``room`` of an edge moving ``follow``.

    Relative to an edge ahead that moves by ``follow`` per period, the joint moves d - follow
    and must stop within ``room`` of it (Eq. G). The lower side is the mirror image:
    -_brake_before(-lo, -hi, -follow, room, h).
    """
    if follow >= hi or (follow == 0.0 and _stops_within(room, h, hi)):
        return hi
    return clipped(follow + braking_reach(room, h), lo, hi)


def _stops_within(room: float, h: float, d: float) -> bool:
    """
    Say whether braking_reach(room, h) >= d > 0 surely, so that its bound leaves d as it is.

    S(d) itself (Eq. B1) a millionth inside the room puts d_max that far beyond d, far from
    rounding (doc/design.md, "The motion box").
    """
    if not h > 0.0:
        return False
    m = d / h
    if not m < EXACT_ROOT:
        return room - BRAKING_MARGIN >= 2.0 * d * (m + 1.0)
    m = float(math.floor(m))
    return (m + 1.0) * d - m * (m + 1.0) / 2.0 * h <= (room - BRAKING_MARGIN) * WELL_INSIDE


def braking_step(v0: Array, deceleration: Array, dt: float) -> Array:
    """Return v1* = sign(v0) max(0, |v0| - b dt): the velocity after braking hardest."""
    return np.sign(v0) * np.maximum(0.0, np.abs(v0) - deceleration * dt)


def unbrakeable(q: Array, v0: Array, dt: float, limits: JointLimits) -> NDArray[np.bool_]:
    """Return, per joint, whether (q, v0) is not brakeable (B3) under these limits."""
    lower, upper, deceleration = limits.lower, limits.upper, limits.deceleration
    h = deceleration * dt * dt
    ahead = np.where(v0 >= 0.0, upper - q, q - lower)
    braked = np.abs(braking_step(v0, deceleration, dt)) * dt
    # B3's sum is the braking step's stopping distance S(|v1*| dt) ("The motion box").
    # A velocity dq / dt of a period at its limit can round past it (and past the braking
    # bound) by a few ulps.
    return ((q < lower) | (q > upper) | (np.abs(v0) > limits.velocity * (1.0 + ROUNDING))
            | (stopping_distance(braked, h) > ahead + ROUNDING * np.abs(ahead)))

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""motion_limits: the braking bound is the largest stoppable step; the box is never empty."""

import math

from hypothesis import given, settings, strategies as st
import numpy as np
from pa10_active_set_ik.ik import motion_limits
from pa10_active_set_ik.ik.motion_limits import (BRAKING_MARGIN, braking_reach, braking_step,
                                                 JointLimits, Leash, stopping_distance,
                                                 TargetMotion, unbrakeable, velocity_window)

RELATIVE = 1e-9       # rounding allowance of the independent checks, relative to the limit


def motion_box(q, v0, dt, lower, upper, velocity, acceleration, deceleration, goal=None,
               goal_velocity=None, leash=None):
    """motion_limits.motion_box with its limits and target motion given one by one."""
    target = None if goal is None else TargetMotion(
        goal, np.zeros(len(q)) if goal_velocity is None else goal_velocity)
    return motion_limits.motion_box(q, v0, dt, JointLimits(lower, upper, velocity, acceleration,
                                                           deceleration), target, leash)


def braked_distance(d: float, h: float) -> float:
    """Sum this period's d and every later period's braking by h, one period at a time."""
    total, k = d, 1
    while d - k * h > 0.0:
        total += d - k * h
        k += 1
    return total


def accelerations_allowed(v0, v1, acceleration, deceleration, dt):
    """Whether v0 -> v1 is within the limits: deceleration while slowing down, else accel."""
    # Slowing down includes stopping: a velocity of rounding size past zero is a stop.
    slowing = ((v0 * v1 >= 0.0) | (np.abs(v1) < 1e-9)) & (np.abs(v1) <= np.abs(v0))
    limit = np.where(slowing, deceleration, acceleration) * dt
    return np.abs(v1 - v0) <= limit * (1 + RELATIVE) + 1e-12


def can_stop_inside(q, v, dt, lower, upper, deceleration):
    """Simulate braking hardest from (q, v), period by period, and check the limits."""
    position, speed = q, v
    while speed != 0.0:
        speed = np.sign(speed) * max(0.0, abs(speed) - deceleration * dt)
        position += speed * dt
        if not lower - 1e-9 <= position <= upper + 1e-9:
            return False
    return True


steps = st.floats(0.0, 10.0)
units = st.floats(1e-3, 1.0)


@given(steps, units)
def test_stopping_distance_is_the_sum_of_the_braking_periods(d, h):
    assert np.isclose(stopping_distance(np.array([d]), np.array([h]))[0],
                      braked_distance(d, h), rtol=1e-9, atol=1e-12)


@given(st.floats(0.0, 10.0), units)
def test_braking_reach_is_the_largest_step_that_stops_in_time(r, h):
    d = braking_reach(r, h)
    assert 0.0 <= d <= r
    assert braked_distance(d, h) <= r * (1 + RELATIVE) + 1e-12
    longer = d + 1e-6 * max(d, h)
    assert braked_distance(longer, h) > r


def test_without_deceleration_limit_the_reach_is_the_distance():
    r = np.array([0.0, 0.3, 2.0])
    assert [braking_reach(distance, np.inf) for distance in r.tolist()] == r.tolist()
    assert np.array_equal(stopping_distance(r, np.full(3, np.inf)), r)


@given(st.floats(-5, 5), st.floats(0.1, 50), st.floats(0.1, 50), st.floats(1e-4, 0.1),
       st.floats(0, 1))
def test_every_velocity_of_the_window_is_allowed(v0, acceleration, deceleration, dt, u):
    lo, hi = velocity_window(v0, acceleration * dt, deceleration * dt)
    assert lo <= hi
    for v1 in (lo, hi, lo + u * (hi - lo)):
        assert accelerations_allowed(v0, v1, acceleration, deceleration, dt)


joints = 3
limits = st.tuples(
    st.lists(st.floats(-3, -0.01), min_size=joints, max_size=joints),
    st.lists(st.floats(0.01, 3), min_size=joints, max_size=joints),
    st.lists(st.floats(0.1, 7), min_size=joints, max_size=joints),
    st.lists(st.floats(0.5, 100), min_size=joints, max_size=joints),
    st.lists(st.floats(0.5, 100), min_size=joints, max_size=joints),
).map(lambda values: tuple(np.array(v) for v in values))


@settings(max_examples=200, deadline=None)
@given(limits, limits, st.sampled_from([1e-3, 2e-3, 1e-2, 0.05]),
       st.lists(st.floats(0, 1), min_size=3 * 60, max_size=3 * 60), st.integers(1, 59),
       st.lists(st.floats(-1, 1), min_size=2 * joints, max_size=2 * joints))
def test_the_box_is_never_empty_from_a_reachable_state(first, second, dt, choices, change,
                                                       goals):
    """
    A random walk from rest through the box, with a limit change accepted only if brakeable.

    Every period: the box is non-empty and holds the braking step; with a goal to brake
    towards (moving), it is still non-empty, and each point of it leads to a state inside the
    position, velocity and acceleration limits (checked independently).
    """
    goal, goal_velocity = np.array(goals[:joints]), 2 * np.array(goals[joints:])
    lower, upper, velocity, acceleration, deceleration = first
    q, v = np.zeros(joints), np.zeros(joints)
    for k in range(60):
        if k == change:
            candidate = second
            if not unbrakeable(q, v, dt, JointLimits(*candidate)).any():
                lower, upper, velocity, acceleration, deceleration = candidate
        for i in range(joints):
            assert can_stop_inside(q[i], v[i], dt, lower[i], upper[i], deceleration[i])
        lo, hi = motion_box(q, v, dt, lower, upper, velocity, acceleration, deceleration)
        lo, hi = np.maximum(lo, lower - q), np.minimum(hi, upper - q)
        assert np.all(lo <= hi)
        braked = braking_step(v, deceleration, dt) * dt
        assert np.all((lo - 1e-12 <= braked) & (braked <= hi + 1e-12))
        lo, hi = motion_box(q, v, dt, lower, upper, velocity, acceleration, deceleration,
                            goal - q, goal_velocity)
        lo, hi = np.maximum(lo, lower - q), np.minimum(hi, upper - q)
        assert np.all(lo <= hi)
        d = lo + np.array(choices[3 * k:3 * k + 3]) * (hi - lo)
        d = np.where(np.array(choices[3 * k:3 * k + 3]) > 0.9, hi, d)
        v1 = d / dt
        assert np.all(np.abs(v1) <= velocity * (1 + RELATIVE))
        assert np.all(accelerations_allowed(v, v1, acceleration, deceleration, dt))
        q, v = q + d, v1
        assert np.all((q >= lower - 1e-12) & (q <= upper + 1e-12))


def test_an_unbrakeable_state_is_refused_and_the_box_keeps_position_first():
    lower, upper = np.array([-1.0]), np.array([1.0])
    q, v, dt = np.array([0.99]), np.array([1.0]), 0.01
    slow = np.array([1.0])                    # stops in 0.5 rad: beyond the limit
    assert unbrakeable(q, v, dt, JointLimits(lower, upper, np.array([2.0]), slow, slow))[0]
    fast = np.array([1000.0])
    assert not unbrakeable(q, v, dt, JointLimits(lower, upper, np.array([2.0]), fast, fast))[0]
    lo, hi = motion_box(q, v, dt, lower, upper, np.array([2.0]), slow, slow)
    lo, hi = max(lo[0], -1.99), min(hi[0], 0.01)
    assert lo <= hi <= 0.01                   # never past the position limit


def reference_box(q, v0, dt, lower, upper, velocity, acceleration, deceleration, goal,
                  goal_velocity):
    """motion_box as whole-array numpy operations, interval by interval (the oracle)."""
    def narrow(box, bound):
        return np.clip(bound[0], *box), np.clip(bound[1], *box)

    def reach(r, h):
        r = np.maximum(r - BRAKING_MARGIN * (h < np.inf), 0.0)
        h = np.minimum(h, 1e300)        # no deceleration limit: m = 0 and the reach is r
        ratio = r / h
        m = np.floor((np.sqrt(1.0 + 8.0 * ratio) - 1.0) / 2.0)
        m -= m * (m + 1.0) / 2.0 > ratio
        m += (m + 1.0) * (m + 2.0) / 2.0 <= ratio
        return (r + m * (m + 1.0) / 2.0 * h) / (m + 1.0)

    position = lower - q, upper - q
    magnitude, sign = np.abs(v0), np.copysign(1.0, v0)
    towards = np.maximum(magnitude - deceleration * dt,
                         np.minimum(0.0, magnitude - acceleration * dt))
    window = sign * towards, sign * (magnitude + acceleration * dt)
    h = deceleration * dt * dt
    box = narrow(position, (-velocity * dt, velocity * dt))
    box = narrow(box, (np.minimum(*window) * dt, np.maximum(*window) * dt))
    lo, hi = narrow(box, (-reach(q - lower, h), reach(upper - q, h)))
    follow = goal_velocity * dt
    lo, hi = narrow((lo, hi), (np.where(goal < 0.0, follow - reach(-goal, h), -np.inf),
                               np.where(goal > 0.0, follow + reach(goal, h), np.inf)))
    return np.where(lo <= position[0], -np.inf, lo), np.where(hi >= position[1], np.inf, hi)


fractions = st.lists(st.floats(0, 1), min_size=joints, max_size=joints).map(np.array)
signed = st.lists(st.floats(-1, 1), min_size=joints, max_size=joints).map(np.array)
no_limit = st.lists(st.booleans(), min_size=joints, max_size=joints).map(np.array)


@st.composite
def box_states(draw):
    """motion_box's arguments at a random state: limits, q, v0, dt, a goal, maybe moving."""
    lower, upper, velocity, acceleration, deceleration = draw(limits)
    deceleration = np.where(draw(no_limit), np.inf, deceleration)
    q = lower + draw(fractions) * (upper - lower)
    v0 = 1.1 * draw(signed) * velocity
    dt = draw(st.sampled_from([1e-3, 2e-3, 1e-2, 0.05]))
    goal = draw(signed) * 10.0 ** draw(st.floats(-12, 0))
    goal_velocity = draw(signed) if draw(st.booleans()) else None
    return q, v0, dt, lower, upper, velocity, acceleration, deceleration, goal, goal_velocity


@settings(max_examples=300, deadline=None)
@given(box_states())
def test_the_box_is_the_whole_array_computation(state):
    """Joint by joint on floats, the box is exactly the vectorised one, at any state."""
    *arguments, goal, goal_velocity = state
    box = motion_box(*arguments, goal, goal_velocity)
    expected = reference_box(*arguments, goal,
                             np.zeros(joints) if goal_velocity is None else goal_velocity)
    assert np.array_equal(box[0], expected[0]) and np.array_equal(box[1], expected[1])
    without = motion_box(*arguments)
    expected = reference_box(*arguments, np.zeros(joints), np.zeros(joints))
    assert np.array_equal(without[0], expected[0]) and np.array_equal(without[1], expected[1])


@settings(max_examples=150, deadline=None)
@given(limits, st.sampled_from([1e-3, 1e-2, 0.05]), st.floats(1e-3, 0.5),
       st.lists(st.floats(0, 1), min_size=3 * 80, max_size=3 * 80),
       st.lists(st.floats(-1, 1), min_size=joints, max_size=joints))
def test_a_walk_through_the_box_never_leaves_a_leash_it_starts_in(
        bounds, dt, half, choices, goals):
    """
    From rest inside a band, every step of the box with the band as a leash stays in it.

    The leash only narrows the box, which stays non-empty; the band's edges are braked
    before as position limits are, so no walk, even towards a goal beyond, leaves the band.
    """
    lower, upper, velocity, acceleration, deceleration = bounds
    centre = 0.5 * (lower + upper)
    leash = Leash(centre.tolist(), half)
    q, v = centre.copy(), np.zeros(joints)
    goal = 10 * np.array(goals)                          # far beyond the band, both ways
    for k in range(80):
        free = motion_box(q, v, dt, lower, upper, velocity, acceleration, deceleration,
                          goal - q)
        lo, hi = motion_box(q, v, dt, lower, upper, velocity, acceleration, deceleration,
                            goal - q, leash=leash)
        assert np.all(lo >= free[0]) and np.all(hi <= free[1])      # it only narrows
        lo, hi = np.maximum(lo, lower - q), np.minimum(hi, upper - q)
        assert np.all(lo <= hi)
        fraction = np.array(choices[3 * k:3 * k + 3])
        d = np.where(fraction > 0.8, hi, np.where(fraction < 0.2, lo, lo + fraction * (hi - lo)))
        v1 = d / dt
        assert np.all(accelerations_allowed(v, v1, acceleration, deceleration, dt))
        q, v = q + d, v1
        assert np.all(np.abs(q - centre) <= half + 1e-9), (q, leash)


@settings(max_examples=2000, deadline=None)
@given(st.floats(1e-12, 1e3) | st.just(math.inf), st.floats(1e-15, 10.0), st.floats(-1e-5, 1e-5))
def test_a_room_just_beyond_the_stopping_distance_is_said_to_stop_short_only_surely(h, d, off):
    # At the stopping distance S(d) itself, within a few millionths either way.
    room = BRAKING_MARGIN + float(motion_limits.stopping_distance(np.array(d), np.array(h))) * (
        1.0 + off)
    if motion_limits._stops_within(room, h, d):
        assert braking_reach(room, h) > d * (1.0 + 1e-9)


@settings(max_examples=2000, deadline=None)
@given(st.floats(0.0, 1e6), st.floats(1e-12, 1e3) | st.just(math.inf), st.floats(1e-15, 10.0),
       st.floats(0.0, 4.0))
def test_a_room_said_to_stop_short_leaves_the_step_to_the_braking_bound(room, h, d, slack):
    # The motion box skips braking_reach where _stops_within says its bound cannot bind: it
    # must then reach d, also at the smallest room the test lets through.
    room = room if slack == 0.0 else BRAKING_MARGIN + 2.0 * d * (d / h + 1.0) * (1.0 + slack)
    if motion_limits._stops_within(room, h, d):
        assert braking_reach(room, h) >= d

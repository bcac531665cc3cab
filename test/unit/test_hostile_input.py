# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Requests of every magnitude: the core returns or refuses (RequestError), never overflows.

Warnings are errors here, so a RuntimeWarning (an overflow, an invalid value) fails a test.
"""

import dataclasses
from decimal import Decimal
import math
import warnings

from hypothesis import assume, given, HealthCheck, settings, strategies as st
import numpy as np
from pa10_active_set_ik import ActiveSetIK, PeriodBudget, quaternion_to_rotation, \
    RequestError, rotation_to_quaternion
from pa10_active_set_ik.ik.motion_limits import unbrakeable
from pa10_active_set_ik.ros.files import load_config
from pa10_active_set_ik.ros.paths import path_times, resample
import pytest

CONFIG = load_config(overrides={'posture_weight': 0.2})    # acceleration limits, posture on
MODEL = CONFIG.model
DT = CONFIG.period
SPECIAL = [math.nan, math.inf, -math.inf, 1e308, -1e308, 0.0, -0.0, 1e-300, -1e-300, 5.0, -5.0,
           100.0, 1e154, -1e155, 13.0, 14.0]
# Every sign and magnitude from 1e-300 to 1e308, the special values, and ordinary ones.
numbers = st.one_of(
    st.floats(-2, 2),
    st.sampled_from(SPECIAL),
    st.builds(lambda sign, exponent, mantissa: sign * mantissa * 10.0 ** exponent,
              st.sampled_from([-1.0, 1.0]), st.integers(-300, 307), st.floats(1, 9.99)))
vectors3 = st.lists(numbers, min_size=3, max_size=3).map(np.array)
matrices = st.one_of(st.none(), st.lists(numbers, min_size=9, max_size=9).map(
    lambda v: np.array(v).reshape(3, 3)), st.sampled_from([np.eye(3), -np.eye(3)]))
fractions = st.lists(st.floats(0, 1), min_size=MODEL.n, max_size=MODEL.n).map(np.array)
methods = st.sampled_from(['coupled', 'paper'])
weights = st.sampled_from([0.0, 0.5])


def moving_state(position_fraction, velocity_fraction):
    """Return a state inside the limits from which the arm can brake (as the node's can)."""
    q = MODEL.lower + position_fraction * (MODEL.upper - MODEL.lower)
    velocity = (2 * velocity_fraction - 1) * MODEL.velocity_limits
    assume(not unbrakeable(q, velocity, DT, MODEL.limits).any())
    return q, velocity


def solver(method, weight) -> ActiveSetIK:
    ik = CONFIG.make_solver()
    ik.settings = dataclasses.replace(ik.settings, method=method, orientation_weight=weight,
                                      max_iterations=60)
    return ik


def assert_inside(q, velocity=None):
    assert np.all(q >= MODEL.lower) and np.all(q <= MODEL.upper), q
    if velocity is not None:
        assert np.all(np.abs(velocity) <= MODEL.velocity_limits * (1 + 1e-9)), velocity


def refused_or(call):
    """Return call()'s result, or None if it raised RequestError; warnings raise."""
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        try:
            return call()
        except RequestError:
            return None


PROPERTY = settings(max_examples=150, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


@PROPERTY
@given(vectors3, matrices, fractions, fractions, methods, weights)
def test_a_control_period_returns_or_refuses_and_stays_inside(position, rotation, where, speed,
                                                              method, weight):
    q, velocity = moving_state(where, speed)
    result = refused_or(lambda: solver(method, weight).step_period(
        q, position, DT, rotation, velocity, PeriodBudget(0.002)))
    if result is not None:
        assert_inside(result.q, result.velocity)
        assert np.all(np.isfinite(result.acceleration))
    braked = refused_or(
        lambda: solver(method, weight).brake(q, velocity, DT, position, rotation))
    if braked is not None:
        assert_inside(braked.q, braked.velocity)


@PROPERTY
@given(vectors3, matrices, fractions, methods, weights)
def test_a_solve_returns_or_refuses_and_stays_inside(position, rotation, where, method, weight):
    seed = MODEL.lower + where * (MODEL.upper - MODEL.lower)
    result = refused_or(lambda: solver(method, weight).solve(position, seed, rotation,
                                                             time_budget=0.002))
    if result is not None:
        assert_inside(result.q)
        assert math.isfinite(result.position_error) and math.isfinite(result.orientation_error)


@PROPERTY
@given(st.lists(vectors3, min_size=1, max_size=3), matrices, fractions, fractions, methods)
def test_a_tracked_path_returns_or_refuses_and_every_period_stays_inside(
        points, rotation, where, speed, method):
    q, velocity = moving_state(where, speed)
    rotations = None if rotation is None else np.repeat(rotation[None], len(points), axis=0)
    ik = solver(method, 0.5)
    result = refused_or(lambda: ik.track(np.array(points), DT, q, rotations, velocity))
    if result is not None:
        for q_k, velocity_k in zip(result.q, result.velocity):
            assert_inside(q_k, velocity_k)


@PROPERTY
@given(st.lists(numbers, min_size=1, max_size=4), st.lists(vectors3, min_size=4, max_size=4),
       st.sampled_from([1e-3, 0.01, 1.0]))
def test_a_path_resamples_or_is_refused(stamps, positions, dt):
    def run():
        times = path_times(stamps, 0.01)
        return resample(times, np.array(positions[:len(times)]), None, dt)
    sampled = refused_or(run)
    if sampled is not None:
        assert np.all(np.isfinite(sampled[0]))


@pytest.mark.parametrize('dt', [0.0, -1.0, 1e-300, 1e308, math.nan, math.inf])
def test_an_absurd_period_is_refused(dt):
    with pytest.raises(RequestError, match='dt must be a number of seconds'):
        solver('coupled', 0.0).step_period(CONFIG.initial_positions, [0.4, 0.2, 0.6], dt)


@pytest.mark.parametrize('budget', [0.0, -1.0, math.nan])
def test_a_budget_that_is_not_positive_is_refused(budget):
    ik = solver('coupled', 0.0)
    with pytest.raises(RequestError, match='compute_budget must be a positive number'):
        ik.step_period(CONFIG.initial_positions, [0.4, 0.2, 0.6], DT,
                       budget=PeriodBudget(budget))
    with pytest.raises(RequestError, match='time_budget must be a positive number'):
        ik.solve([0.4, 0.2, 0.6], CONFIG.initial_positions, time_budget=budget)


HOME = list(CONFIG.initial_positions)
TARGET = [0.4, 0.2, 0.6]
# Each public entry with one value replaced: everything the Python API takes that is a number.
ENTRIES = {
    'solve target': lambda x: solver('coupled', 0.0).solve([x, 0.2, 0.6], HOME),
    'solve orientation': lambda x: solver('coupled', 0.5).solve(TARGET, HOME, [[x, 0, 0],
                                                                               [0, 1, 0],
                                                                               [0, 0, 1]]),
    'solve seed': lambda x: solver('coupled', 0.0).solve(TARGET, [x] + HOME[1:]),
    'solve time_budget': lambda x: solver('coupled', 0.0).solve(TARGET, HOME, time_budget=x),
    'period q': lambda x: solver('coupled', 0.0).step_period([x] + HOME[1:], TARGET, DT),
    'period dt': lambda x: solver('coupled', 0.0).step_period(HOME, TARGET, x),
    'period velocity': lambda x: solver('coupled', 0.0).step_period(
        HOME, TARGET, DT, velocity=[x] + [0.0] * (MODEL.n - 1)),
    'period budget': lambda x: solver('coupled', 0.0).step_period(HOME, TARGET, DT,
                                                                  budget=PeriodBudget(x)),
    'brake q': lambda x: solver('coupled', 0.0).brake([x] + HOME[1:], None, DT, TARGET),
    'track positions': lambda x: solver('coupled', 0.0).track([[0.4, x, 0.6]], DT, HOME),
    'track dt': lambda x: solver('coupled', 0.0).track([TARGET], x, HOME),
    'frame_state': lambda x: MODEL.frame_state([x] + HOME[1:]),
    'quaternion_to_rotation': lambda x: quaternion_to_rotation([x, 0.0, 0.0, 1.0]),
}
NO_NUMBERS = ['a', Decimal('sNaN'), object(), [1.0, 2.0], 1j]


@pytest.mark.parametrize('entry', ENTRIES)
@pytest.mark.parametrize('value', NO_NUMBERS + [Decimal('NaN')], ids=repr)
def test_what_is_no_number_is_refused_as_a_request_error(entry, value):
    """A string, an object, a Decimal NaN, a nested list: RequestError, not numpy's own errors."""
    with pytest.raises(RequestError):
        ENTRIES[entry](value)


@pytest.mark.parametrize('value', NO_NUMBERS, ids=repr)
def test_a_rotation_of_no_numbers_has_no_quaternion(value):
    with pytest.raises(RequestError, match='rotation must be numbers'):
        rotation_to_quaternion([[value, 0, 0], [0, 1, 0], [0, 0, 1]])


def test_numbers_of_other_types_are_taken_as_their_floats():
    ik = solver('coupled', 0.0)
    as_floats = ik.step_period(HOME, TARGET, DT, velocity=[0.0] * MODEL.n)
    as_others = ik.step_period([Decimal(float(value)) for value in HOME],   # the same values
                               [Decimal(value) for value in TARGET], Decimal(DT),
                               velocity=[0] * MODEL.n)
    np.testing.assert_array_equal(as_others.q, as_floats.q)

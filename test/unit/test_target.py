# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""A checked request and its cost J, against an independent axis-angle computation."""

import math
import sys

from hypothesis import assume, given, settings, strategies as st
import hypothesis.extra.numpy as hnp
import numpy as np
from pa10_active_set_ik import RequestError, SolverSettings
from pa10_active_set_ik.ik.settings import DEFAULT_ORIENTATION_WEIGHT
from pa10_active_set_ik.ik.target import bounded, checked_configuration, checked_target, \
    FEW_VALUES, finite
import pytest

SETTINGS = SolverSettings(orientation_weight=0.3, position_tolerance=1e-3,
                          orientation_tolerance=1e-2)


def rodrigues(axis, angle):
    """Rotation by ``angle`` about the unit ``axis``, written out (independent of Pinocchio)."""
    x, y, z = axis
    k = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


@settings(max_examples=200, deadline=None)
@given(hnp.arrays(float, 3, elements=st.floats(-1, 1)),
       hnp.arrays(float, 3, elements=st.floats(-0.01, 0.01)),
       hnp.arrays(float, 3, elements=st.floats(-1, 1)).filter(lambda a: np.linalg.norm(a) > .1),
       st.floats(0.0, 3.0))
def test_cost_is_half_the_weighted_squared_errors(position, offset, axis, angle):
    desired = rodrigues(axis / np.linalg.norm(axis), 0.7)
    target = checked_target(SETTINGS, position, desired)
    turned = desired @ rodrigues(axis / np.linalg.norm(axis), angle)   # R R_d^T: angle apart
    cost, reached, position_error, rotation_error = target.evaluate(position + offset, turned)
    expected = 0.5 * offset.dot(offset) + 0.5 * 0.3 * angle ** 2
    assert cost == pytest.approx(expected, rel=1e-9, abs=1e-12)
    np.testing.assert_allclose(position_error, offset, atol=1e-15)
    assert np.linalg.norm(rotation_error) == pytest.approx(angle, abs=1e-9)
    # Away from the tolerances' edges, where p + offset - p rounds to either side.
    assume(abs(np.linalg.norm(offset) - 1e-3) > 1e-12 and abs(angle - 1e-2) > 1e-12)
    assert reached == (np.linalg.norm(offset) <= 1e-3 and angle <= 1e-2)


def test_an_orientation_given_without_an_orientation_weight_is_weighted_by_the_default():
    """A given orientation always counts: with orientation_weight 0 it weighs 1 m^2/rad^2."""
    unweighted = SolverSettings(position_tolerance=1e-3, orientation_tolerance=1e-2)
    desired = rodrigues(np.array([0.0, 0.6, 0.8]), 0.7)
    target = checked_target(unweighted, [0, 0, 1], desired)
    turned = desired @ rodrigues(np.array([1.0, 0.0, 0.0]), 0.5)
    cost, reached, _, rotation_error = target.evaluate(np.array([0.0, 0.0, 1.0]), turned)
    assert DEFAULT_ORIENTATION_WEIGHT == 1.0
    assert cost == pytest.approx(0.5 * 1.0 * 0.5 ** 2, rel=1e-12) and not reached
    assert np.linalg.norm(rotation_error) == pytest.approx(0.5, abs=1e-12)
    position_only = checked_target(unweighted, [0, 0, 1], None)
    assert position_only.evaluate(np.array([0.0, 0.0, 1.0]), turned)[:2] == (0.0, True)
    with pytest.raises(RequestError, match='is not a rotation matrix'):
        checked_target(unweighted, [0, 0, 1], np.full((3, 3), 0.5))


@pytest.mark.parametrize('position, rotation, q, message', [
    ([0, 0], None, np.zeros(7), 'target position must have 3 values'),
    ([0, 0, math.inf], None, np.zeros(7), 'target position must be finite'),
    ([0, 0, 1], np.eye(2), np.zeros(7), 'finite 3x3 rotation matrix'),
    ([0, 0, 1], 2 * np.eye(3), np.zeros(7), 'is not a rotation matrix'),
    ([0, 0, 1], None, np.zeros(6), 'q must have 7 values'),
    ([0, 0, 1], None, np.full(7, np.nan), 'q must be finite'),
    ([0, 0, 1], None, np.full(7, 1e7), r'q must be within \+-1e\+06'),
    ([0, 0, 1e300], None, np.zeros(7), 'target position .* is farther than 1e\\+06 m'),
    ([0, 0, 1], np.full((3, 3), 1e308), np.zeros(7), 'is not a rotation matrix'),
    ([0, 0, 1], -np.eye(3), np.zeros(7), 'is not a rotation matrix'),              # det -1
    ([0, 0, 1], np.diag([1.0, 1.0, -1.0]), np.zeros(7), 'is not a rotation matrix'),  # mirror
])
def test_bad_requests_are_request_errors(position, rotation, q, message):
    with pytest.raises(RequestError, match=message):
        checked_target(SETTINGS, position, rotation)
        checked_configuration('q', q, 7)


@given(hnp.arrays(float, st.integers(0, 2 * FEW_VALUES + 2),
                  elements=st.floats(allow_nan=True, allow_infinity=True)),
       st.sampled_from([1.0, 1e6, sys.float_info.max]))
def test_bounded_is_every_value_finite_and_within_the_bound(values, bound):
    """On Python floats up to FEW_VALUES values, by numpy past them: the same answers."""
    with np.errstate(invalid='ignore'):
        inside = bool(np.isfinite(values).all() and (np.abs(values) <= bound).all())
    assert bounded(values, bound) == inside
    assert finite(values) == bool(np.isfinite(values).all())

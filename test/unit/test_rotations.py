# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""Quaternions (x, y, z, w), rotation matrices and rotation vectors."""

import math

from hypothesis import given, strategies as st
import numpy as np
from pa10_active_set_ik import quaternion_to_rotation, rotation_to_quaternion
from pa10_active_set_ik.ik.rotations import exp_rotations, log_rotations, \
    quaternions_to_rotations
import pinocchio as pin
import pytest


def test_quaternion_round_trip_and_validation():
    half = 0.3
    rotation = quaternion_to_rotation([0, 0, 2 * math.sin(half), 2 * math.cos(half)])
    np.testing.assert_allclose(rotation[:2, :2], [[math.cos(2 * half), -math.sin(2 * half)],
                                                  [math.sin(2 * half), math.cos(2 * half)]])
    np.testing.assert_allclose(rotation_to_quaternion(rotation),
                               [0, 0, math.sin(half), math.cos(half)])
    for bad in ([0, 0, 0, 0], [0, 0, float('nan'), 1], [1, 0, 0], [1e-7, 0, 0, 0]):
        with pytest.raises(ValueError, match='quaternion'):
            quaternion_to_rotation(bad)
    with pytest.raises(ValueError, match='non-zero norm'):
        quaternion_to_rotation([0, 0, 0, 0])
    with pytest.raises(ValueError, match='finite'):
        quaternion_to_rotation([0, 0, float('inf'), 1])


@given(st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(
    lambda q: np.linalg.norm(q) > 1e-3), st.floats(-2, 307))
def test_a_quaternion_of_any_finite_scale_gives_the_same_rotation(unit, exponent):
    # Beyond about 1e154 its norm overflows a float: it is normalised, not refused as zero.
    rotation = quaternion_to_rotation(unit)
    np.testing.assert_allclose(quaternion_to_rotation(np.array(unit) * 10.0 ** exponent),
                               rotation, atol=1e-12)
    np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)


def test_a_quaternion_whose_norm_overflows_is_normalised():
    rotation = quaternion_to_rotation([1e308, 1e308, 0, 0])
    np.testing.assert_allclose(rotation, quaternion_to_rotation([1, 1, 0, 0]))


@given(st.lists(st.tuples(*[st.floats(-4, 4)] * 3), min_size=1, max_size=20),
       st.floats(-12, 0))
def test_exp_rotations_is_pinocchios_exp3_for_every_vector(vectors, tiny):
    vectors = np.array(vectors)
    vectors[0] *= 10.0 ** tiny         # down to 1e-12 rad, where the formula's series matter
    expected = [pin.exp3(w) for w in vectors]
    np.testing.assert_allclose(exp_rotations(vectors), expected, rtol=0, atol=1e-14)


@given(st.lists(st.tuples(*[st.floats(-1, 1)] * 3).filter(lambda w: np.linalg.norm(w) > 1e-3),
                min_size=3, max_size=20), st.floats(-12, 0), st.floats(-12, 0),
       st.floats(0.0, math.pi))
def test_log_rotations_is_pinocchios_log3_for_every_rotation(directions, tiny, short, angle):
    """Angles of any size: down to 1e-12 rad, up to a half turn less 1e-12, and between."""
    units = np.array(directions) / np.linalg.norm(directions, axis=1)[:, None]
    vectors = units * np.array([10.0 ** tiny, math.pi - 10.0 ** short,
                                *[angle] * (len(units) - 2)])[:, None]
    rotations = np.array([pin.exp3(w) for w in vectors])
    logs = log_rotations(rotations)
    np.testing.assert_allclose(logs, [pin.log3(r) for r in rotations], rtol=0, atol=1e-12)
    # Relative to the angle where it is tiny: not rounded to 0 there.
    np.testing.assert_allclose(logs[0], vectors[0], rtol=0, atol=1e-9 * 10.0 ** tiny)


@given(st.lists(st.tuples(*[st.floats(-1, 1)] * 4).filter(lambda q: np.linalg.norm(q) > 1e-3),
                min_size=1, max_size=10), st.floats(-2, 307))
def test_quaternions_to_rotations_is_the_one_at_a_time_conversion(quaternions, exponent):
    scaled = np.array(quaternions) * 10.0 ** exponent
    np.testing.assert_allclose(quaternions_to_rotations(scaled),
                               [quaternion_to_rotation(q) for q in scaled], rtol=0, atol=1e-15)


def test_quaternions_to_rotations_names_the_first_bad_one():
    good = [0.0, 0.0, 0.0, 1.0]
    with pytest.raises(ValueError, match=r'pose 1: quaternion must have a non-zero norm'):
        quaternions_to_rotations([good, [0, 0, 0, 0], [0, math.nan, 0, 1]])
    with pytest.raises(ValueError, match=r'pose 2: quaternion must be 4 finite values'):
        quaternions_to_rotations([good, good, [0, math.inf, 0, 1], [0, 0, 0, 0]])

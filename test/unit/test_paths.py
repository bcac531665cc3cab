# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""Path timing and resampling to the control period."""

import math

from hypothesis import given, strategies as st
import numpy as np
from pa10_active_set_ik.ros.paths import path_times, resample
import pinocchio as pin
import pytest


def test_all_equal_stamps_use_the_default_period_and_decreasing_ones_fail():
    np.testing.assert_allclose(path_times([0, 0, 0], 0.02), [0.0, 0.02, 0.04])
    np.testing.assert_allclose(path_times([5.0, 5.0, 5.5, 6.0], 0.02), [0.0, 0.0, 0.5, 1.0])
    with pytest.raises(ValueError, match='pose 2 is 0.500000 s before pose 1'):
        path_times([0.0, 1.0, 0.5], 0.01)


def test_resampling_hits_both_ends_and_interpolates_orientation():
    rotations = np.array([np.eye(3), pin.exp3(np.array([0.0, 0.0, 1.0]))])
    positions, sampled = resample([0.0, 0.25], [[0, 0, 0], [1, 2, 3]], rotations, dt=0.1)
    np.testing.assert_allclose(positions[[0, -1]], [[0, 0, 0], [1, 2, 3]])
    assert len(positions) == 4                   # t = 0, 0.1, 0.2, 0.25
    np.testing.assert_allclose(pin.log3(sampled[2]), [0, 0, 0.8], atol=1e-12)
    single, turned = resample([0.0], [[1, 2, 3]], rotations[1:], dt=0.1)
    np.testing.assert_array_equal(single, [[1, 2, 3]])
    np.testing.assert_allclose(turned, rotations[1:])
    with pytest.raises(ValueError, match='finite'):
        resample([0.0, 1.0], [[0, 0, 0], [math.nan, 0, 0]], None, dt=0.1)
    with pytest.raises(ValueError, match='at most'):
        resample([0.0, 1e4], [[0, 0, 0], [1, 0, 0]], None, dt=0.01)


@given(st.lists(st.tuples(st.floats(0.0, 0.05), *[st.floats(-3, 3)] * 3), min_size=1,
                max_size=8), st.sampled_from([0.001, 0.01]))
def test_resampled_orientations_follow_the_geodesic_of_each_segment(poses, dt):
    """Oracle: each sample from its segment's start pose, one pin.exp3/log3 at a time."""
    times = np.cumsum([step for step, *_ in poses])
    times -= times[0]
    rotations = np.array([pin.exp3(np.array(w)) for _, *w in poses])
    _, sampled = resample(times, np.zeros((len(times), 3)), rotations, dt)
    for k, rotation in enumerate(sampled):
        t = min(k * dt, times[-1])
        i = max(int(np.searchsorted(times, t, side='right')) - 1, 0)
        j = min(i + 1, len(times) - 1)
        s = (t - times[i]) / (times[j] - times[i]) if times[j] > times[i] else 0.0
        expected = rotations[i] @ pin.exp3(s * pin.log3(rotations[i].T @ rotations[j]))
        np.testing.assert_allclose(rotation, expected, rtol=0, atol=1e-12)

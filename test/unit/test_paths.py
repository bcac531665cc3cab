# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""Path timing and resampling to the control period."""

import math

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

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""Quaternions (x, y, z, w) and rotation matrices."""

import math

import numpy as np
from pa10_active_set_ik import quaternion_to_rotation, rotation_to_quaternion
import pytest


def test_quaternion_round_trip_and_validation():
    half = 0.3
    rotation = quaternion_to_rotation([0, 0, 2 * math.sin(half), 2 * math.cos(half)])
    np.testing.assert_allclose(rotation[:2, :2], [[math.cos(2 * half), -math.sin(2 * half)],
                                                  [math.sin(2 * half), math.cos(2 * half)]])
    np.testing.assert_allclose(rotation_to_quaternion(rotation),
                               [0, 0, math.sin(half), math.cos(half)])
    for bad in ([0, 0, 0, 0], [0, 0, float('nan'), 1], [1, 0, 0]):
        with pytest.raises(ValueError, match='quaternion'):
            quaternion_to_rotation(bad)

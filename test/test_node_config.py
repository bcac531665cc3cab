# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The node's ROS-free parts: parameter validation and path sampling."""

import math
import re

import numpy as np
from pa10_active_set_ik.config import build_config, ConfigError, joint_specs, load_model, \
    ROBOT_SPECS, SETTINGS_SPECS
from pa10_active_set_ik.goals import path_times, resample, solution_errors
from pa10_active_set_ik.kinematics import ArmModel
import pinocchio as pin
import pytest

URDF = ArmModel.from_urdf()


def defaults(**changes) -> dict:
    values = {spec.name: spec.default for spec in ROBOT_SPECS + joint_specs(URDF) + SETTINGS_SPECS}
    return {**values, **{name.replace('__', '.'): value for name, value in changes.items()}}


def test_defaults_are_valid_and_keep_the_urdf_limits():
    config = build_config(defaults(), load_model(defaults()))
    np.testing.assert_array_equal(config.model.lower, URDF.lower)
    np.testing.assert_array_equal(config.model.velocity_limits, URDF.velocity_limits)
    assert config.period == pytest.approx(0.01)
    assert config.cycle_budget == pytest.approx(0.005)
    assert config.settings.q_gain == 1.0


def test_joint_limits_override_the_urdf_only_where_enabled():
    config = build_config(defaults(joint_limits__joint2__has_position_limits=True,
                                   joint_limits__joint2__min_position=-0.5,
                                   joint_limits__joint2__max_position=1.0,
                                   joint_limits__joint3__max_velocity=0.1), URDF)
    assert (config.model.lower[1], config.model.upper[1]) == (-0.5, 1.0)     # asymmetric
    assert config.model.velocity_limits[2] == URDF.velocity_limits[2]       # not enabled


@pytest.mark.parametrize('changes, message', [
    ({'joint_limits__joint1__has_velocity_limits': True,
      'joint_limits__joint1__max_velocity': -1.0}, 'joint_limits.joint1.max_velocity'),
    ({'joint_limits__joint1__has_position_limits': True,
      'joint_limits__joint1__min_position': math.nan}, 'both finite'),
    ({'q_gain': [1.0, math.inf]}, 'q_gain must be a list of finite numbers'),
    ({'q_gain': [0.0]}, 'q_gain must be positive'),
    ({'cycle_budget_fraction': 0.0}, 'cycle_budget_fraction must be in (0, 1]'),
    ({'path_default_period': 0.0}, 'path_default_period must be a positive'),
    ({'service_time_budget': -1.0}, 'service_time_budget must be a positive'),
    ({'max_iterations': 0}, 'max_iterations must be at least 1'),
    ({'orientation_weight': -0.1}, 'orientation_weight must be >= 0'),
])
def test_invalid_values_name_the_parameter(changes, message):
    with pytest.raises(ConfigError, match=re.escape(message)):
        build_config(defaults(**changes), URDF)


def test_unknown_tip_frame_is_a_config_error():
    with pytest.raises(ConfigError, match="unknown frame 'hand'"):
        load_model(defaults(tip_frame='hand'))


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


def test_solution_errors_by_forward_kinematics():
    q = np.array([0.1, 0.4, 0.0, 1.0, 0.0, 0.3, 0.2])
    pose = URDF.pose(q)
    assert solution_errors(URDF, q, pose[:3, 3]) == (0.0, 0.0)
    turned = pose[:3, :3] @ pin.exp3(np.array([0.0, 0.1, 0.0]))
    position_error, orientation_error = solution_errors(URDF, q, pose[:3, 3] + [0, 0, 0.01],
                                                        turned)
    assert position_error == pytest.approx(0.01) and orientation_error == pytest.approx(0.1)

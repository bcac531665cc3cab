# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The node's ROS-free parts: parameter validation and path sampling."""

import math
import re

import numpy as np
from pa10_active_set_ik import ArmModel, ConfigError
from pa10_active_set_ik.ros.config import build_config, joint_specs, load_model, POSTURE_SPECS, \
    ROBOT_SPECS, SETTINGS_SPECS
import pytest

URDF = ArmModel.from_urdf()


def defaults(**changes) -> dict:
    specs = ROBOT_SPECS + joint_specs(URDF) + SETTINGS_SPECS + POSTURE_SPECS
    values = {spec.name: spec.default for spec in specs}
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
    ({'posture_weight': 1.5}, 'posture_weight must be in [0, 1]'),
    ({'rest_positions': [0.0] * 6}, 'rest_positions must be empty or have 7 values'),
    ({'rest_positions': [0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0]},
     'rest_positions: joint2 = 2 rad is outside'),
    ({'rest_positions': [0.0] * 6 + [math.nan]}, 'rest_positions must be a list of finite'),
])
def test_invalid_values_name_the_parameter(changes, message):
    with pytest.raises(ConfigError, match=re.escape(message)):
        build_config(defaults(**changes), URDF)


def test_the_posture_rests_at_the_initial_positions_unless_given():
    config = build_config(defaults(posture_weight=0.2, initial_positions=[0.1] * 7), URDF)
    assert config.settings.posture_weight == 0.2
    assert config.settings.rest_positions == (0.1,) * 7
    given = build_config(defaults(rest_positions=[0, 0, 0, 1, 0, 0, 0]), URDF)    # integers
    assert given.settings.rest_positions == (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
    assert given.settings.posture_weight == 0.0          # off by default: the paper


def test_unknown_tip_frame_is_a_config_error():
    with pytest.raises(ConfigError, match="unknown frame 'hand'"):
        load_model(defaults(tip_frame='hand'))


def test_acceleration_limits_follow_ros2_control_and_are_validated():
    config = build_config(defaults(joint_limits__joint1__has_acceleration_limits=True,
                                   joint_limits__joint1__max_acceleration=4.0,
                                   joint_limits__joint2__has_acceleration_limits=True,
                                   joint_limits__joint2__max_acceleration=4.0,
                                   joint_limits__joint2__has_deceleration_limits=True,
                                   joint_limits__joint2__max_deceleration=9.0), URDF)
    assert config.model.acceleration_limits[:3].tolist() == [4.0, 4.0, math.inf]
    assert config.model.deceleration_limits[:3].tolist() == [4.0, 9.0, math.inf]
    for kind in ('acceleration', 'deceleration'):
        with pytest.raises(ConfigError, match=f'joint_limits.joint3.max_{kind} must be positive'):
            build_config(defaults(**{f'joint_limits__joint3__has_{kind}_limits': True,
                                     f'joint_limits__joint3__max_{kind}': 0.0}), URDF)
    with pytest.raises(ConfigError, match='period_stop must be one of'):
        build_config(defaults(period_stop='never'), URDF)

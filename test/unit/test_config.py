# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The node's ROS-free parts: parameter validation and path sampling."""

import array
import math
import re

from hypothesis import assume, given, strategies as st
import numpy as np
from pa10_active_set_ik import ArmModel, ConfigError
from pa10_active_set_ik.ros.config import build_config, joint_specs, load_model, NODE_SPECS, \
    ROBOT_SPECS, unknown_parameters
from pa10_active_set_ik.ros.files import load_config, packaged_parameters_file, \
    parameters_file_error, parameters_files_missing, read_parameters_file
import pytest
import yaml

URDF = ArmModel.from_urdf()


def defaults(**changes) -> dict:
    specs = ROBOT_SPECS + joint_specs(URDF) + NODE_SPECS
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


def test_a_run_time_array_within_its_range_is_taken():
    """A double array set at run time reaches the node as an array.array."""
    assert build_config(defaults(q_gain=array.array('d', [2.0])), URDF).settings.q_gain == 2.0


@pytest.mark.parametrize('changes, message', [
    ({'joint_limits__joint1__has_velocity_limits': True,
      'joint_limits__joint1__max_velocity': -1.0}, 'joint_limits.joint1.max_velocity'),
    ({'joint_limits__joint1__has_position_limits': True,
      'joint_limits__joint1__min_position': math.nan},
     'joint_limits.joint1.min_position = nan is outside'),
    ({'q_gain': [1.0, math.inf]}, 'q_gain = [1.0, inf] is outside [0, 1000000]'),
    # rclpy's run-time arrays
    ({'q_gain': array.array('d', [2.0, -1.0])}, 'q_gain = [2.0, -1.0] is outside [0, 1000000]'),
    ({'q_gain': np.array([-1.0])}, 'q_gain = [-1.0] is outside [0, 1000000]'),
    ({'q_gain': [0.0]}, 'q_gain must be positive'),
    ({'cycle_budget_fraction': 0.0}, 'cycle_budget_fraction must be in (0, 1]'),
    ({'path_default_period': 0.0}, 'path_default_period must be a positive'),
    ({'service_time_budget': -1.0}, 'service_time_budget = -1.0 is outside [0, 3600]'),
    ({'service_time_budget': 0.0}, 'service_time_budget must be a positive'),
    ({'max_iterations': 0}, 'max_iterations = 0 is outside [1, 1000000]'),
    ({'orientation_weight': -0.1}, 'orientation_weight = -0.1 is outside [0, 1000000]'),
    ({'learning_rate': 1.5}, 'learning_rate = 1.5 is outside [0, 1] (0 < value <= 1)'),
    ({'posture_weight': 1.5}, 'posture_weight = 1.5 is outside [0, 1]'),
    ({'rest_positions': [0.0] * 6}, 'rest_positions must be unset or have 7 values'),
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
        with pytest.raises(ConfigError, match=f'joint_limits.joint3.max_{kind} must be at least '):
            build_config(defaults(**{f'joint_limits__joint3__has_{kind}_limits': True,
                                     f'joint_limits__joint3__max_{kind}': 0.0}), URDF)
    with pytest.raises(ConfigError, match='period_stop must be one of'):
        build_config(defaults(period_stop='never'), URDF)


@pytest.mark.parametrize('changes, message', [
    ({'joint_limits__joint1__has_velocity_limits': True,
      'joint_limits__joint1__max_velocity': 5.0},
     "joint_limits.joint1.max_velocity = 5.0 is outside [0, 1] (0 < value; the top is joint1's "
     'URDF limit'),
    ({'joint_limits__joint4__has_position_limits': True,
      'joint_limits__joint4__min_position': -3.1, 'joint_limits__joint4__max_position': 3.1},
     'joint_limits.joint4.min_position = -3.1 is outside [-2.391101075, 2.391101075] '
     "(joint4's URDF limits: a configured limit may tighten them, not loosen them)"),
    ({'joint_limits__joint6__max_position': 3.0},       # checked even while not used
     'joint_limits.joint6.max_position = 3.0 is outside'),
])
def test_a_limit_looser_than_the_urdf_is_refused_naming_joint_value_and_urdf_limit(
        changes, message):
    with pytest.raises(ConfigError, match=re.escape(message)):
        build_config(defaults(**changes), URDF)


@given(st.integers(0, 6), st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.floats(0.01, 1.0))
def test_limits_within_the_urdf_are_taken_as_given(joint, low, high, fraction):
    assume(low + high < 1.99)     # a non-empty interval inside the URDF's
    name = f'joint_limits.{URDF.joint_names[joint]}.'
    lower = URDF.lower[joint] + low * (URDF.upper[joint] - URDF.lower[joint]) / 2
    upper = URDF.upper[joint] - high * (URDF.upper[joint] - URDF.lower[joint]) / 2
    velocity = fraction * URDF.velocity_limits[joint]
    values = {**defaults(), name + 'has_position_limits': True, name + 'min_position': lower,
              name + 'max_position': upper, name + 'has_velocity_limits': True,
              name + 'max_velocity': velocity}
    model = build_config(values, URDF).model
    assert (model.lower[joint], model.upper[joint]) == (lower, upper)
    assert model.velocity_limits[joint] == velocity


def test_a_limit_rounded_beyond_the_urdf_within_the_tolerance_is_the_urdfs():
    values = defaults(joint_limits__joint5__has_velocity_limits=True,
                      joint_limits__joint5__max_velocity=URDF.velocity_limits[4] * (1 + 1e-7))
    assert build_config(values, URDF).model.velocity_limits[4] == URDF.velocity_limits[4]


def test_unknown_names_are_named_with_the_closest_known_one(tmp_path):
    path = tmp_path / 'typos.yaml'
    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': {
        'learning_rat': 0.8, 'use_sim_time': False,
        'joint_limits': {'joint1': {'max_velocty': 0.1, 'max_acceleration': 5.0},
                         'jiont2': {'max_velocity': 0.1, 'max_position': 1.0}}}}}))
    with pytest.raises(ConfigError) as error:
        load_config(path)
    assert str(error.value) == (
        'unknown parameters: joint_limits.jiont2 (did you mean joint_limits.joint2?), '
        'joint_limits.joint1.max_velocty (did you mean joint_limits.joint1.max_velocity?), '
        'learning_rat (did you mean learning_rate?)')


def test_the_packaged_file_has_no_unknown_name():
    assert unknown_parameters(read_parameters_file(packaged_parameters_file()), URDF) == ''


def test_a_file_keyed_by_the_node_name_in_its_namespace_is_read_after_the_one_for_all(tmp_path):
    path = tmp_path / 'keyed.yaml'
    path.write_text(yaml.safe_dump({
        '/**': {'ros__parameters': {'learning_rate': 0.1, 'control_rate': 50.0}},
        '/arm1/pa10_ik': {'ros__parameters': {'learning_rate': 0.2}},
        'other_node': {'ros__parameters': {'control_rate': 10.0}}}))
    assert read_parameters_file(path, '/arm1') == {'learning_rate': 0.2, 'control_rate': 50.0}
    assert read_parameters_file(path, 'arm1/') == {'learning_rate': 0.2, 'control_rate': 50.0}
    assert read_parameters_file(path) == {'learning_rate': 0.1, 'control_rate': 50.0}


def test_malformed_yaml_is_one_line_with_its_position(tmp_path):
    path = tmp_path / 'bad.yaml'
    path.write_text('/**:\n  ros__parameters:\n    learning_rate: [0.5\n    method: coupled\n')
    message = parameters_file_error(['ik_node', '--ros-args', '--params-file', str(path)])
    assert message.startswith(f'--params-file {path}: while parsing') and 'line 3' in message
    assert '\n' not in message
    assert parameters_file_error(['ik_node', '--ros-args', '--params-file',
                                  str(packaged_parameters_file())]) == ''


def test_an_empty_list_is_refused_by_name_before_rcl_reads_it_as_unset(tmp_path):
    path = tmp_path / 'empty.yaml'
    path.write_text('pa10_ik:\n  ros__parameters:\n    rest_positions: []\n'
                    '    joint_limits:\n      joint1:\n        max_velocity: 0.5\n')
    message = parameters_file_error(['ik_node', '--ros-args', '--params-file', str(path)])
    assert message == (f'--params-file {path}: rest_positions: an empty list is no ROS '
                       'parameter value (rcl reads it as unset); leave the parameter out for '
                       'its default')
    assert parameters_file_error(['ik_node', '--ros-args', '-p', 'rest_positions:=[]']) \
        .startswith('-p rest_positions:=[]: an empty list')
    assert parameters_file_error(['ik_node', '--ros-args', '-p', 'rest_positions:=[0.1]']) == ''
    other = tmp_path / 'other.yaml'             # another node's empty list is not ours
    other.write_text('robot_state_publisher:\n  ros__parameters:\n    ignore: []\n')
    assert parameters_file_error(['ik_node', '--ros-args', '--params-file', str(other)]) == ''


@pytest.mark.parametrize('document, node, named', [
    # named: the sections a warning names, '' where one is taken
    ({'/**': None}, '/pa10_ik', ''),
    ({'/**': None}, '/a/b/pa10_ik', ''),
    ({'pa10_ik': None}, '/pa10_ik', ''),
    ({'pa10_ik': None}, '/arm/pa10_ik', '/pa10_ik'),     # the root namespace's node only
    ({'/**/pa10_ik': None}, '/arm/pa10_ik', ''),
    ({'/arm/*': None}, '/arm/pa10_ik', ''),
    ({'/*': None}, '/arm/pa10_ik', '/*'),
    ({'/arm/**/pa10_ik': None}, '/arm/left/pa10_ik', ''),
    ({'arm': {'pa10_ik': None}}, '/arm/pa10_ik', ''),    # a namespace holding its nodes
    ({'arm': {'pa10_ik': None}}, '/pa10_ik', '/arm/pa10_ik'),
    ({'pa10_k': None, 'robot_state_publisher': None}, '/pa10_ik',
     '/pa10_k, /robot_state_publisher'),
    ({'pa10.ik': None}, '/pa10_ik', '/pa10.ik'),          # no pattern but * and **
])
def test_a_file_is_named_where_no_section_names_the_node(tmp_path, document, node, named):
    def sections(level):
        return {key: sections(value) if value else {'ros__parameters': {'learning_rate': 0.4}}
                for key, value in level.items()}
    path = tmp_path / 'some.yaml'
    path.write_text(yaml.safe_dump(sections(document)))
    said = parameters_files_missing(['ik_node', '--ros-args', '--params-file', str(path)], node)
    assert said == ([f'--params-file {path} has no section for {node} (only {named}): its '
                     'parameters are not used'] if named else [])


@pytest.mark.parametrize('before, after', [([], []), (['--ros-args', '--'], []),
                                           (['--ros-args', '-p', 'a:=1', '--'], ['--ros-args'])],
                         ids=['no --ros-args', 'after --', 'between sections'])
def test_a_params_file_outside_ros_args_is_named_as_read_by_no_one(tmp_path, before, after):
    """A file rcl does not read: --params-file is read only after --ros-args, before --."""
    path = tmp_path / 'mine.yaml'
    path.write_text('/**:\n  ros__parameters:\n    learning_rate: []\n')     # rcl would fail
    args = ['ik_node', *before, '--params-file', str(path), *after]
    assert parameters_files_missing(args, '/pa10_ik') == [
        f'--params-file {path} is outside --ros-args: rcl does not read it, its parameters are '
        'not used']
    assert parameters_file_error(args) == ''


def test_a_continuous_joint_has_no_position_limits_unless_configured(tmp_path):
    urdf = tmp_path / 'wrist.urdf'
    urdf.write_text("""<robot name="wrist"><link name="base_link"/><link name="a"/>
      <link name="tool0"/>
      <joint name="lift" type="revolute"><parent link="base_link"/><child link="a"/>
        <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
        <limit lower="-1" upper="1" velocity="1" effort="1"/></joint>
      <joint name="spin" type="continuous"><parent link="a"/><child link="tool0"/>
        <origin xyz="0.2 0 0"/><axis xyz="1 0 0"/><limit velocity="3" effort="1"/></joint>
    </robot>""")

    def config(**spin):
        parameters = {'robot_description_file': str(urdf), 'initial_positions': [0.2, 9.0],
                      'joint_limits': {'spin': spin}}
        path = tmp_path / 'wrist.yaml'
        path.write_text(yaml.safe_dump({'/**': {'ros__parameters': parameters}}))
        return load_config(path)

    specs = {spec.name: spec for spec in joint_specs(config().model)}
    assert specs['joint_limits.spin.min_position'].default == -math.inf
    assert specs['joint_limits.spin.max_position'].bounds == (-math.inf, math.inf)
    free = config()
    assert free.model.lower[1] == -math.inf and free.model.upper[1] == math.inf
    assert free.outside_limits(np.array([0.2, 100.0])) == ''       # 100 rad: no limit
    bounded = config(has_position_limits=True, min_position=-10.0, max_position=10.0)
    assert (bounded.model.lower[1], bounded.model.upper[1]) == (-10.0, 10.0)
    assert bounded.outside_limits(np.array([0.0, 11.0])) == \
        'spin = 11 rad is outside [-10, 10]'
    with pytest.raises(ConfigError, match='joint_limits.spin.min_position .* both finite'):
        config(has_position_limits=True, max_position=10.0)


@pytest.mark.parametrize('changes, message', [
    ({'initial_positions': [2e6, 0.5, 0, 1.2, 0, 0.5, 0]}, r'within \+-1e\+06'),
    ({'joint_limits__joint1__has_acceleration_limits': True,
      'joint_limits__joint1__max_acceleration': 0.01}, 'joint1: max_deceleration'),
])
def test_values_a_period_cannot_compute_with_are_refused(changes, message):
    with pytest.raises(ConfigError, match=message):
        build_config(defaults(**changes), URDF)

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""ik_node parameters: a bad file stops start-up with one error line; run-time sets are checked."""

import copy
import math
import pathlib
import subprocess

from builtin_interfaces.msg import Duration
from geometry_msgs.msg import PoseStamped
import node_harness
from node_harness import assert_stream_within_limits, ik_client, IKNodeProcess, packaged_model, \
    packaged_parameters, point, pose, wait_until, write_parameters
import numpy as np
from pa10_active_set_ik import ArmModel, rotation_to_quaternion
from pa10_active_set_ik.ik.model import packaged_urdf
from pa10_active_set_ik_interfaces.msg import IKStatus
from pa10_active_set_ik_interfaces.srv import SolveIK
import pytest
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters
from sensor_msgs.msg import JointState
import yaml

MODEL = packaged_model()
PACKAGED = packaged_parameters()
client = node_harness.client     # the fixture: one ik_node with the packaged file per module


def changed(**changes) -> dict:
    """Return the packaged parameters with ``changes``; 'a.b' keys reach into joint_limits."""
    parameters = copy.deepcopy(PACKAGED)
    for key, value in changes.items():
        *path, name = key.split('__')
        target = parameters
        for part in path:
            target = target[part]
        target[name] = value
    return parameters


# name -> (parameter file contents, what the error line must say)
INVALID_FILES = {
    'lower_not_below_upper': (
        changed(joint_limits__joint2__min_position=1.0, joint_limits__joint2__max_position=0.5),
        'joint_limits.joint2.min_position (1.0) must be below joint_limits.joint2.max_position'),
    'initial_positions_length': (
        changed(initial_positions=[0.0] * 6), 'initial_positions must have 7 values'),
    'q_gain_length': (changed(q_gain=[1.0, 2.0]), 'q_gain must have 1 or 7 values'),
    'q_gain_not_positive': (changed(q_gain=[0.0]), 'q_gain must be positive'),
    'q_gain_range': (changed(q_gain=[-1.0]), 'q_gain = [-1.0] is outside [0, 1000000]'),
    'velocity_not_positive': (
        changed(joint_limits__joint3__max_velocity=0.0),
        'joint_limits.joint3.max_velocity must be positive'),
    'unknown_frame': (changed(tip_frame='tool9'), "unknown frame 'tool9'"),
    'missing_urdf': (
        changed(robot_description_file='/nonexistent/arm.urdf'),
        'URDF file not found: /nonexistent/arm.urdf'),
    'joint_names': (
        changed(joint_names=PACKAGED['joint_names'][:6]), "joint_names ['joint1'"),
    'learning_rate': (changed(learning_rate=0.0), 'learning_rate must be in (0, 1]'),
    'method': (changed(method='fastest'), 'method must be one of'),
    'control_rate_range': (changed(control_rate=5000.0), 'control_rate'),
    'initial_outside_limits': (
        changed(initial_positions=[0.0, 2.0, 0.0, 1.2, 0.0, 0.5, 0.0]),
        'initial_positions: joint2 = 2 rad is outside'),
    'integer_for_double': (changed(learning_rate=1), 'learning_rate'),
    'thread_priority_range': (changed(thread_priority=100), 'thread_priority'),
    'posture_weight_range': (changed(posture_weight=1.5), 'posture_weight'),
    'rest_positions_length': (
        changed(rest_positions=[0.0] * 3), 'rest_positions must be unset or have 7 values'),
    'robot_description_text': (
        changed(robot_description='<robot name="broken"><link name="a"></robot>'),
        'robot_description/base_frame/tip_frame: cannot parse the URDF text'),
    'velocity_looser_than_urdf': (
        changed(joint_limits__joint1__max_velocity=5.0),
        'joint_limits.joint1.max_velocity = 5.0 is outside [0, 1] (0 < value; the top is '
        "joint1's URDF limit: a configured limit may tighten it, not loosen it)"),
    'position_looser_than_urdf': (
        changed(joint_limits__joint4__min_position=-3.1, joint_limits__joint4__max_position=3.1),
        'joint_limits.joint4.min_position = -3.1 is outside [-2.391101075, 2.391101075] '
        "(joint4's URDF limits"),
    'unknown_names': (
        {**changed(learning_rat=0.8), 'joint_limits': {
            **PACKAGED['joint_limits'], 'jiont3': {'max_velocity': 1.0},
            'joint1': {**PACKAGED['joint_limits']['joint1'], 'max_velocty': 0.1}}},
        'unknown parameters: joint_limits.jiont3 (did you mean joint_limits.joint3?), '
        'joint_limits.joint1.max_velocty (did you mean joint_limits.joint1.max_velocity?), '
        'learning_rat (did you mean learning_rate?)'),
    'malformed_yaml': (
        '/**:\n  ros__parameters:\n    learning_rate: [0.5\n    method: coupled\n',
        'while parsing a flow sequence'),
    'empty_list': (changed(rest_positions=[]),
                   'rest_positions: an empty list is no ROS parameter value'),
}


STARTS_AT_ONCE = 4


@pytest.fixture(scope='module')
def failed_starts(tmp_path_factory):
    """
    Start ik_node once per invalid file; return name -> (exit code, output).

    STARTS_AT_ONCE at a time: each start costs a few CPU seconds, and two cores running all of
    them at once would keep the first from exiting within its timeout.
    """
    folder = tmp_path_factory.mktemp('invalid')
    names, results = list(INVALID_FILES), {}
    for first in range(0, len(names), STARTS_AT_ONCE):
        processes = {}
        try:
            for name in names[first:first + STARTS_AT_ONCE]:
                parameters = INVALID_FILES[name][0]
                path = folder / f'{name}.yaml'
                if isinstance(parameters, str):
                    path.write_text(parameters)
                else:
                    write_parameters(path, parameters)
                processes[name] = IKNodeProcess(folder / f'{name}.log', params_file=path)
            for name, process in processes.items():
                try:
                    results[name] = (process.wait(), process.output())
                except subprocess.TimeoutExpired:        # one start's failure, not all
                    results[name] = (None, process.output())
        finally:
            for process in processes.values():
                process.stop()
    return results


@pytest.mark.parametrize('name', INVALID_FILES)
def test_invalid_file_stops_start_up_with_one_clear_line(failed_starts, name):
    code, output = failed_starts[name]
    errors = [line for line in output.splitlines() if line.startswith(('[FATAL]', '[ERROR]'))]
    assert code is not None, f'still running {node_harness.STARTUP_TIMEOUT} s on:\n{output}'
    assert code != 0, output
    assert len(errors) == 1 and 'Traceback' not in output, output
    assert INVALID_FILES[name][1] in errors[0], errors[0]


def set_parameters(client, **values):
    """Set parameters on the running ik_node at once; 'a__b' stands for 'a.b'."""
    return client.set_parameters('pa10_ik', {k.replace('__', '.'): v for k, v in values.items()})


@pytest.mark.parametrize('values, reason', [
    ({'learning_rate': 1.5}, 'learning_rate out of range Min: 0.0, Max: 1.0, value: 1.5'),
    ({'learning_rate': 0.0}, 'learning_rate must be in (0, 1]'),
    ({'joint_limits__joint1__has_velocity_limits': True,
      'joint_limits__joint1__max_velocity': 5.0},
     'joint_limits.joint1.max_velocity out of range Min: 0.0, Max: 1.0, value: 5.0'),
    ({'joint_limits__joint4__has_position_limits': True,
      'joint_limits__joint4__min_position': -3.1},
     'joint_limits.joint4.min_position out of range Min: -2.3911010752, Max: 2.3911010752'),
    ({'q_gain': [1, 2, 3]}, 'q_gain must have 1 or 7 values'),
    ({'method': 'fastest'}, 'method must be one of'),
    ({'control_rate': 50.0}, 'read-only'),
    ({'initial_positions': [0.0] * 7}, 'read-only'),
    ({'joint_limits__joint2__has_position_limits': True,
      'joint_limits__joint2__min_position': 1.0,
      'joint_limits__joint2__max_position': 0.5}, 'must be below'),
    ({'joint_limits__joint4__has_position_limits': True,
      'joint_limits__joint4__min_position': 1.5,
      'joint_limits__joint4__max_position': 2.0},
     'the current joint state (move it first): joint4'),
    ({'position_tolerance': -1.0}, 'position_tolerance out of range Min: 0.0'),
    ({'position_tolerance': 0.0}, 'position_tolerance must be positive'),
    ({'rest_positions': [0.0] * 6}, 'rest_positions must be unset or have 7 values'),
    ({'rest_positions': [0.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0]}, 'rest_positions: joint4'),
])
def test_invalid_run_time_set_is_rejected_with_a_reason(client, values, reason):
    result = set_parameters(client, **values)
    assert not result.successful and reason in result.reason, result.reason


def test_a_double_array_set_at_run_time_is_range_checked_and_taken(client):
    """A double array set at run time reaches the node as an array.array."""
    result = set_parameters(client, q_gain=[-1.0])
    assert not result.successful and 'q_gain = [-1.0] is outside [0, 1000000]' in result.reason
    try:
        for gain in ([2.0], [1.5] * 7):
            result = set_parameters(client, q_gain=gain)
            assert result.successful, result.reason
    finally:
        assert set_parameters(client, q_gain=[1.0]).successful
    client.joint_states.clear()
    client.joint_states.wait_for()      # the node runs on


def test_integer_is_accepted_for_a_double(client):
    assert set_parameters(client, learning_rate=1).successful
    assert set_parameters(client, learning_rate=0.5).successful


def test_valid_velocity_limit_takes_effect_on_the_next_cycle(client):
    slow = 0.2
    result = set_parameters(client, joint_limits__joint1__has_velocity_limits=True,
                            joint_limits__joint1__max_velocity=slow)
    assert result.successful, result.reason
    client.joint_states.clear()
    q = np.array(client.joint_states.wait_for().position)
    q[0] += 1.0                                     # needs joint 1 to turn by 1 rad
    client.points.publish(point(MODEL.position(q)))
    client.status.wait_for(lambda s: s.mode == IKStatus.MODE_POINT)
    moving = [client.joint_states.wait_for() for _ in range(50)]
    speeds = np.abs([msg.velocity[0] for msg in moving])
    assert speeds.max() <= slow + 1e-9
    assert speeds.max() >= 0.9 * slow     # binding: the default 1 rad/s would be exceeded


def test_orientation_weight_set_at_run_time_makes_target_pose_6d(client):
    result = set_parameters(client, orientation_weight=0.5)
    assert result.successful, result.reason
    q = np.array([0.0, 0.5, 0.3, 1.1, -0.4, 0.6, 0.8])
    target = MODEL.pose(q)
    msg: PoseStamped = pose(target[:3, 3], frame_id='base_link')
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = (float(v) for v in rotation_to_quaternion(target[:3, :3]))
    client.poses.publish(msg)
    status = client.status.wait_for(
        lambda s: s.mode == IKStatus.MODE_POSE and s.converged, timeout=30.0)
    assert status.orientation_error <= PACKAGED['orientation_tolerance']
    assert not math.isnan(status.position_error)


def test_posture_set_at_run_time_turns_joint_7_to_its_rest_on_a_held_target(tmp_path):
    rest = list(PACKAGED['initial_positions'])
    rest[6] = 0.8
    # A namespace of its own: the module's node publishes joint_states too.
    process = IKNodeProcess(tmp_path / 'ik_node.log', '-r', '__ns:=/posture',
                            params_file=write_parameters(tmp_path / 'posture.yaml',
                                                         changed(rest_positions=rest)))
    client = ik_client(process, 'posture')
    try:
        start = np.array(client.joint_states.wait_for().position)
        target = MODEL.position(start)
        client.joint_states.clear()
        for _ in range(30):          # posture_weight 0 (the packaged default): joint 7 stays
            client.points.publish(point(target))
            assert client.joint_states.wait_for().position[6] == start[6]
        assert client.set_parameters('posture/pa10_ik', {'posture_weight': 0.3}).successful
        states = []
        while abs(client.joint_states.wait_for().position[6] - 0.8) > 1e-6:
            client.points.publish(point(target))
            states = client.joint_states.messages()
            assert len(states) < 2000, 'joint 7 did not reach its rest value'
        # Every message, recomputed here: on the target, and the stream (stamps, positions,
        # velocities, accelerations) inside the limits.
        for msg in states:
            q = np.array(msg.position)
            assert np.linalg.norm(MODEL.position(q) - target) <= PACKAGED['position_tolerance']
        assert_stream_within_limits(MODEL, states, 1.0 / PACKAGED['control_rate'])
        # solve_ik answers with the solution the posture prefers: joint 7 at its rest value.
        request = SolveIK.Request(target=pose(target), timeout=Duration(sec=2))
        request.seed = JointState(name=PACKAGED['joint_names'],
                                  position=list(PACKAGED['initial_positions']))
        response = client.call(SolveIK, 'posture/solve_ik', request)
        assert response.success, response.message
        assert abs(response.solution.position[6] - 0.8) < 1e-6
    finally:
        client.close()
        process.stop()


def fifo_threads(pid: int) -> dict:
    """Return thread id -> real-time priority of each SCHED_FIFO thread of a process (/proc)."""
    threads = {}
    for stat in pathlib.Path(f'/proc/{pid}/task').glob('*/stat'):
        try:
            fields = stat.read_text().rsplit(')', 1)[1].split()     # after the command name
        except FileNotFoundError:         # the thread ended meanwhile
            continue
        if int(fields[38]) == 1:          # policy (stat field 41): SCHED_FIFO
            threads[int(stat.parent.name)] = int(fields[37])     # rt_priority (field 40)
    return threads


@pytest.mark.parametrize('priority', [50, 0])
def test_thread_priority_puts_only_the_control_loop_under_sched_fifo(tmp_path, priority):
    process = IKNodeProcess(tmp_path / 'ik_node.log', params_file=write_parameters(
        tmp_path / 'priority.yaml', changed(thread_priority=priority)))
    client = ik_client(process)
    try:
        pid = process.process.pid
        if priority == 0:
            assert fifo_threads(pid) == {} and 'SCHED_FIFO' not in process.output()
        else:
            wait_until(lambda: 'SCHED_FIFO' in process.output(), what='the SCHED_FIFO line')
            output = process.output()
            if 'SCHED_FIFO refused' in output:   # no CAP_SYS_NICE here: said, still running
                assert fifo_threads(pid) == {}
            else:
                assert f'control loop thread: SCHED_FIFO priority {priority}' in output, output
                threads = fifo_threads(pid)
                # One thread, and not the main one (whose thread id is the process id).
                assert list(threads.values()) == [priority] and pid not in threads, threads
        count = len(client.joint_states.messages())
        client.joint_states.wait_for(lambda _: len(client.joint_states.messages()) > count + 5)
    finally:
        client.close()
        process.stop()


def test_robot_description_text_takes_precedence_over_the_file(tmp_path):
    # robot_state_publisher's way: the URDF itself as a string parameter.
    process = IKNodeProcess(tmp_path / 'ik_node.log', params_file=write_parameters(
        tmp_path / 'description.yaml',
        changed(robot_description=packaged_urdf().read_text(),
                robot_description_file='/nonexistent/arm.urdf')))
    client = ik_client(process)
    try:
        target = MODEL.position(np.array([0.3, 0.7, -0.2, 1.0, 0.4, 0.6, 0.0]))
        client.points.publish(point(target))
        client.status.wait_for(lambda status: status.converged
                               and status.mode == IKStatus.MODE_POINT)
    finally:
        client.close()
        process.stop()


def test_a_file_without_a_section_for_the_node_is_named_in_a_warning(tmp_path):
    """The files rcl takes no parameters from are those the node names: checked by their values."""
    sections = {'pa10_ik': ('learning_rate', 0.3),      # the root namespace's node, not /arm's
                '/arm/pa10_k': ('position_tolerance', 0.002),               # misspelt
                '/arm/*': ('service_time_budget', 0.02),
                '/**/pa10_ik': ('max_iterations', 77)}
    files = []
    for number, (key, (name, value)) in enumerate(sections.items()):
        files += ['--params-file', str(tmp_path / f'{number}.yaml')]
        (tmp_path / f'{number}.yaml').write_text(yaml.safe_dump({key: {'ros__parameters': {
            name: value}}}))
    process = IKNodeProcess(tmp_path / 'ik_node.log', *files, '-r', '__ns:=/arm')
    client = ik_client(process, '/arm')
    try:
        names = [name for name, _ in sections.values()]
        values = client.call(GetParameters, '/arm/pa10_ik/get_parameters',
                             GetParameters.Request(names=names)).values
        taken = {key: getattr(got, 'double_value' if isinstance(value, float) else
                              'integer_value') == value
                 for (key, (_, value)), got in zip(sections.items(), values)}
        assert taken == {'pa10_ik': False, '/arm/pa10_k': False, '/arm/*': True,
                         '/**/pa10_ik': True}
    finally:
        client.close()
        process.stop()
    warnings = [line for line in process.output().splitlines()
                if line.startswith('[WARN]') and '--params-file' in line]
    assert len(warnings) == 2, warnings
    for number, key in ((0, 'pa10_ik'), (1, '/arm/pa10_k')):
        assert f'{number}.yaml has no section for /arm/pa10_ik (only /{key.lstrip("/")})' in \
            ' '.join(line for line in warnings if f'{number}.yaml' in line)


def test_every_numeric_parameter_describes_its_range(client):
    names = client.call(ListParameters, 'pa10_ik/list_parameters',
                        ListParameters.Request()).result.names
    descriptors = client.call(DescribeParameters, 'pa10_ik/describe_parameters',
                              DescribeParameters.Request(names=names)).descriptors
    numeric = {d.name: d for d in descriptors
               if d.type in (ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_INTEGER)}
    assert 'learning_rate' in numeric and 'joint_limits.joint1.max_velocity' in numeric
    for name, descriptor in numeric.items():
        ranges = (descriptor.floating_point_range
                  if descriptor.type == ParameterType.PARAMETER_DOUBLE
                  else descriptor.integer_range)
        assert len(ranges) == 1, f'{name}: no range'
    urdf = ArmModel.from_urdf()          # the joint limits' ranges are the URDF's limits
    for i, joint in enumerate(urdf.joint_names):
        for key, (low, high) in {'min_position': (urdf.lower[i], urdf.upper[i]),
                                 'max_position': (urdf.lower[i], urdf.upper[i]),
                                 'max_velocity': (0.0, urdf.velocity_limits[i])}.items():
            (limits,) = numeric[f'joint_limits.{joint}.{key}'].floating_point_range
            assert (limits.from_value, limits.to_value) == (low, high)
    q_gain = next(d for d in descriptors if d.name == 'q_gain')
    assert len(q_gain.floating_point_range) == 1

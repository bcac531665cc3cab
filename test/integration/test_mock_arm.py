# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""mock_arm, the installed stand-in robot: each behaviour checked against its definition."""

import math
import subprocess
import time

import node_harness
from node_harness import Client, EXECUTABLE, wait_until
import numpy as np
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

MOCK_ARM = EXECUTABLE.parent / 'mock_arm'      # beside ik_node, where ros2 run looks
NAMES = [f'joint{i}' for i in range(1, 8)]
START = [0.1, 0.5, -0.1, 1.2, 0.0, 0.5, 0.2]
RATE = 50.0


@pytest.fixture
def mock(tmp_path, request):
    """mock_arm taking the interface of the test's parameter; yield a client talking to it."""
    interface = getattr(request, 'param', 'position')
    log = open(tmp_path / 'mock_arm.log', 'w')
    process = subprocess.Popen(
        [str(MOCK_ARM), '--ros-args', '-p', f'command_interface:={interface}',
         '-p', f'rate:={RATE}', '-p', f'initial_positions:={START}'],
        stdout=log, stderr=subprocess.STDOUT)
    client = Client('mock_client')
    client.states = client.subscribe(JointState, 'joint_states')
    client.commands = client.publisher(
        JointState if interface == 'joint_state' else Float64MultiArray, 'joint_command')
    try:
        client.states.wait_for(timeout=node_harness.STARTUP_TIMEOUT)
        client.wait_for_subscriber(client.commands)
        yield client
    finally:
        client.close()
        process.send_signal(2)
        assert process.wait(10) == 0
        log.close()


def positions(msg: JointState) -> np.ndarray:
    by_name = dict(zip(msg.name, msg.position))
    return np.array([by_name[name] for name in NAMES])


def configure(client, **values):
    """Set mock_arm's parameters at run time, as ros2 param set does."""
    assert client.set_parameters('/mock_arm', values).successful


def settle(client, command, predicate=lambda q: True, timeout=10.0):
    """Send ``command`` until a state satisfies ``predicate``; return that state."""
    def sent_and_seen():
        client.commands.publish(Float64MultiArray(data=list(command)))
        return predicate(positions(client.states.wait_for()))
    wait_until(sent_and_seen, timeout, 'mock_arm state')
    return positions(client.states.last())


def test_it_starts_where_it_is_told_and_follows_a_command_one_update_behind(mock):
    np.testing.assert_array_equal(positions(mock.states.last()), START)
    command = np.array(START) + 0.1
    mock.commands.publish(Float64MultiArray(data=command.tolist()))
    state = mock.states.wait_for(lambda m: not np.array_equal(positions(m), START))
    np.testing.assert_allclose(positions(state), command, atol=1e-12)   # GenericSystem
    np.testing.assert_allclose(state.velocity, 0.1 * RATE, rtol=1e-9)


def test_lags_offset_blocked_joints_silence_and_order_change_at_run_time(mock):
    target = np.array(START) + 0.2
    for lag, share in (({'lag': 'first_order', 'time_constant': 0.1},
                        1.0 - math.exp(-1.0 / (RATE * 0.1))),
                       ({'lag': 'proportional', 'position_proportional_gain': 0.3}, 0.3)):
        configure(mock, lag='none')
        settle(mock, START, lambda q: np.allclose(q, START, atol=1e-12))
        configure(mock, **lag)
        mock.commands.publish(Float64MultiArray(data=target.tolist()))
        first = mock.states.wait_for(lambda m: not np.allclose(positions(m), START, atol=1e-12))
        np.testing.assert_allclose(positions(first), START + share * (target - START),
                                   atol=1e-12)         # one update of the lag
    configure(mock, lag='none', position_offset=0.01, blocked_joints='joint3')
    held = settle(mock, target, lambda q: abs(q[0] - target[0] - 0.01) < 1e-12)
    np.testing.assert_allclose(np.delete(held, 2), np.delete(target, 2) + 0.01, atol=1e-12)
    assert held[2] != target[2] + 0.01                            # joint3 stays where it was
    configure(mock, shuffled=True, extra_joints='gripper')
    shuffled = mock.states.wait_for(lambda m: m.name[0] == 'gripper')
    assert list(shuffled.name) == ['gripper'] + NAMES[::-1]
    configure(mock, publish_states=False)
    time.sleep(0.2)                        # the states in flight before it went quiet
    mock.states.clear()
    with pytest.raises(AssertionError):
        mock.states.wait_for(timeout=0.5)                      # silent
    configure(mock, publish_states=True)
    mock.states.wait_for()
    assert not mock.set_parameters('/mock_arm', {'lag': 'sometimes'}).successful


@pytest.mark.parametrize('values', [
    {'position_offset': math.nan}, {'position_proportional_gain': 1.5},
    {'time_constant': math.inf}, {'blocked_joints': 'joint3, elbow'},
    {'extra_joints': 'gripper, joint1'}, {'publish_states': False, 'time_constant': -1.0}])
def test_bad_run_time_values_are_refused_and_change_nothing(mock, values):
    assert not mock.set_parameters('/mock_arm', values).successful
    state = mock.states.wait_for()
    assert list(state.name) == NAMES and np.all(np.isfinite(positions(state)))


@pytest.mark.parametrize('mock', ['velocity'], indirect=True)
def test_velocity_commands_are_integrated(mock):
    before = positions(mock.states.last())
    mock.commands.publish(Float64MultiArray(data=[0.5] * 7))
    moved = mock.states.wait_for(lambda m: positions(m)[0] > before[0] + 0.1)
    mock.commands.publish(Float64MultiArray(data=[0.0] * 7))
    # Each update moves it by 0.5 rad/s over 1 / RATE s: a whole number of them.
    steps = (positions(moved) - before) / (0.5 / RATE)
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-6)


@pytest.mark.parametrize('mock', ['joint_state'], indirect=True)
def test_joint_state_commands_are_taken_by_name(mock):
    command = JointState(name=NAMES[::-1], position=[float(k) / 10 for k in range(7)])
    mock.commands.publish(command)
    state = mock.states.wait_for(lambda m: abs(positions(m)[6]) < 1e-12)
    np.testing.assert_allclose(positions(state), [k / 10 for k in range(6, -1, -1)],
                               atol=1e-12)


def test_it_takes_ik_nodes_parameters_file_however_keyed_with_whole_numbers(tmp_path):
    """The launch file names ik_node's file; `[0, 1, ...]` are whole numbers there."""
    keyed, words = tmp_path / 'keyed.yaml', tmp_path / 'words.yaml'
    keyed.write_text('/**:\n  ros__parameters:\n    control_rate: 100.0\n'
                     '/arm1/pa10_ik:\n  ros__parameters:\n    joint_names: [a, b]\n'
                     '    initial_positions: [0, 1]\n')
    words.write_text('/**:\n  ros__parameters:\n    initial_positions: "home"\n')
    for path, reason in ((words, 'initial_positions must be numbers'),
                         (tmp_path / 'missing.yaml', 'node_parameters_file')):
        refused = subprocess.run([str(MOCK_ARM), '--ros-args', '-p',
                                  f'node_parameters_file:={path}'],
                                 capture_output=True, text=True, timeout=30)
        assert refused.returncode == 1 and reason in refused.stderr, refused.stderr
    process = subprocess.Popen([str(MOCK_ARM), '--ros-args', '-r', '__ns:=/arm1', '-p',
                                f'node_parameters_file:={keyed}'],
                               stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    client = Client('mock_client')
    states = client.subscribe(JointState, '/arm1/joint_states')
    try:
        state = states.wait_for(timeout=node_harness.STARTUP_TIMEOUT)
        assert list(state.name) == ['a', 'b'] and list(state.position) == [0.0, 1.0]
    finally:
        client.close()
        process.send_signal(2)
        assert process.wait(10) == 0

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""follow_path through a real rclpy ActionClient: success, rejection, cancel, preemption."""

import re
import time

from action_msgs.msg import GoalStatus
from builtin_interfaces.msg import Time
from nav_msgs.msg import Path
import node_harness
from node_harness import assert_stream_within_limits, packaged_model, packaged_parameters, \
    PARAMS_FILE, point, pose, result_of, SpunActionClient, stream_until_reached
import numpy as np
from pa10_active_set_ik.ros.files import load_config
from pa10_active_set_ik_interfaces.action import FollowPath
from pa10_active_set_ik_interfaces.msg import IKStatus
import pytest

MODEL = packaged_model()
CONFIG = load_config(PARAMS_FILE)
HOME = CONFIG.initial_positions
PARAMETERS = packaged_parameters()
TOLERANCE = PARAMETERS['position_tolerance']
PERIOD = 1.0 / PARAMETERS['control_rate']
START, END = np.array([-0.2, 0.2, 0.0]), np.array([0.4, 0.6, 0.5])     # the paper's line
client = node_harness.client     # the fixture: one ik_node with the packaged file per module


def stamped(position, seconds: float):
    msg = pose(position)
    msg.header.stamp = Time(sec=int(seconds), nanosec=round(seconds % 1 * 1e9))
    return msg


def line_goal(duration: float, poses: int = 41) -> FollowPath.Goal:
    path = Path()
    path.header.frame_id = 'base_link'
    path.poses = [stamped(START + s * (END - START), s * duration)
                  for s in np.linspace(0.0, 1.0, poses)]
    return FollowPath.Goal(path=path)


@pytest.fixture(scope='module')
def action(client):
    action = SpunActionClient(client, FollowPath, 'follow_path')
    assert action.wait_for_server(10.0)
    yield action
    action.destroy()


def send(action, goal, feedback=None):
    handle = result_of(action.send_goal_async(goal, feedback_callback=feedback))
    return handle, handle.get_result_async() if handle.accepted else None


def seconds(stamp) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def test_a_goal_succeeds_with_feedback_and_its_errors(client, action):
    stream_until_reached(client, MODEL, START, TOLERANCE)
    client.joint_states.clear()
    client.trajectories.clear()
    feedback = []
    handle, result = send(action, line_goal(2.0), lambda msg: feedback.append(msg.feedback))
    assert handle.accepted
    answer = result_of(result)
    assert answer.status == GoalStatus.STATUS_SUCCEEDED
    outcome = answer.result
    samples = round(2.0 / PERIOD) + 1      # the path's; then, with acceleration limits,
    assert outcome.outcome == FollowPath.Result.SUCCEEDED      # those that bring it to rest
    assert outcome.samples_played == outcome.samples >= samples
    # Feedback at about 10 Hz over the 2 s: in order, never ahead of the solver.
    assert len(feedback) >= 5
    assert all(samples <= f.samples <= outcome.samples and f.sample < f.solved <= f.samples
               for f in feedback)
    assert np.all(np.diff([f.sample for f in feedback]) >= 0)
    for f in feedback:
        assert seconds(f.time_from_start) == pytest.approx((f.sample + 1) * PERIOD, abs=1e-9)
    # The errors, recomputed by forward kinematics from the trajectory the node published.
    trajectory = client.trajectories.last()      # published once the path was solved
    planned = np.array([p.positions for p in trajectory.points])
    line = START + np.linspace(0, 1, samples)[:, None] * (END - START)
    line = np.vstack((line, np.repeat([END], len(planned) - samples, axis=0)))  # ramp: the end
    errors = np.linalg.norm([MODEL.position(q) - p for q, p in zip(planned, line)], axis=1)
    assert len(errors) == outcome.samples
    assert outcome.max_position_error == pytest.approx(errors.max(), abs=1e-9)
    assert outcome.rms_position_error == pytest.approx(np.sqrt(np.mean(errors**2)), abs=1e-9)
    assert outcome.periods_out_of_tolerance == np.count_nonzero(errors > TOLERANCE)
    assert_stream_within_limits(MODEL, client.joint_states.messages(), PERIOD)


def test_an_invalid_goal_is_rejected_with_the_reason_in_ik_status(client, action):
    handle, _ = send(action, FollowPath.Goal())
    assert not handle.accepted
    client.status.wait_for(lambda s: 'follow_path rejected: the path has no poses' in s.message)
    wrong_frame = line_goal(1.0)
    wrong_frame.path.poses[2].header.frame_id = 'odom'
    handle, _ = send(action, wrong_frame)
    assert not handle.accepted
    client.status.wait_for(lambda s: "'odom'" in s.message)


def test_a_goal_played_to_an_end_off_its_last_pose_is_aborted_with_the_reason(client, action):
    stream_until_reached(client, MODEL, START, TOLERANCE)
    goal = line_goal(0.5, poses=2)
    goal.path.poses[-1] = stamped(np.array([3.0, 0.0, 0.5]), 0.5)      # out of reach
    client.trajectories.clear()
    handle, result = send(action, goal)
    assert handle.accepted
    answer = result_of(result)
    assert answer.status == GoalStatus.STATUS_ABORTED
    outcome = answer.result
    assert outcome.outcome == FollowPath.Result.ABORTED
    assert outcome.samples_played == outcome.samples
    last = np.array(client.trajectories.last().points[-1].positions)   # sent before the result
    error = np.linalg.norm(MODEL.position(last) - [3.0, 0.0, 0.5])       # recomputed here
    assert outcome.message.startswith(f'path ended {error:.4g} m'), outcome.message
    assert 'out of reach' in outcome.message


def test_a_path_too_fast_for_the_limits_ends_saying_so(client, action):
    """Two poses a default period apart, joint 1 turned by 2.8 rad: more than 2 s at 1 rad/s."""
    home = stream_until_reached(client, MODEL, MODEL.position(HOME), TOLERANCE)
    turned = np.array(home.position) + [2.8, 0, 0, 0, 0, 0, 0]
    goal = FollowPath.Goal()
    goal.path.poses = [pose(MODEL.position(home.position)), pose(MODEL.position(turned))]
    handle, result = send(action, goal)
    assert handle.accepted
    answer = result_of(result)
    assert answer.result.outcome == FollowPath.Result.ABORTED
    message = answer.result.message
    assert 'it was too fast for the ' in message and 'limits of joint1' in message, message
    # The reason ends the message, but for the note a machine too busy for the solver adds.
    reason = re.fullmatch(r'(.*?)(; playback waited for the solver in \d+ periods)?',
                          message).group(1)
    assert reason.endswith('the pose is reachable from where the arm stopped'), message
    # Reachable indeed: from where the arm stopped, as the node's solver found.
    stopped = np.array(client.joint_states.last().position)
    assert CONFIG.make_solver().solve(MODEL.position(turned), stopped).converged


def test_cancel_brings_the_arm_to_rest_then_reports_canceled(client, action):
    client.joint_states.clear()
    handle, result = send(action, line_goal(20.0))
    client.status.wait_for(lambda s: s.mode == IKStatus.MODE_PATH and s.path_index > 20)
    result_of(handle.cancel_goal_async())
    answer = result_of(result)
    assert answer.status == GoalStatus.STATUS_CANCELED
    assert answer.result.outcome == FollowPath.Result.CANCELED
    assert 0 < answer.result.samples_played < answer.result.samples
    time.sleep(0.2)
    last = client.joint_states.last()
    assert not np.any(last.velocity)
    assert_stream_within_limits(MODEL, client.joint_states.messages(), PERIOD)


@pytest.mark.parametrize('newer', ['action', 'target_point'])
def test_a_canceled_goal_gets_its_result_when_a_newer_goal_keeps_the_arm_moving(
        client, action, newer):
    """A client that cancels to send another goal, or streams targets: the arm never rests."""
    client.joint_states.clear()
    handle, result = send(action, line_goal(20.0))
    client.status.wait_for(lambda s: s.mode == IKStatus.MODE_PATH and s.path_index > 20)
    result_of(handle.cancel_goal_async())
    if newer == 'action':
        second, second_result = send(action, line_goal(8.0))
        assert second.accepted
    deadline, k = time.monotonic() + 3.0, 0       # braking from full speed takes < 0.3 s
    while time.monotonic() < deadline and not result.done():
        if newer == 'target_point':        # back and forth between the line's ends
            client.points.publish(point(START if (k // 50) % 2 else END))
            k += 1
        time.sleep(0.01)
    assert result.done(), 'the canceled goal has no result 3 s after its cancel'
    answer = result.result()
    assert answer.status == GoalStatus.STATUS_CANCELED
    assert answer.result.outcome == FollowPath.Result.CANCELED
    if newer == 'action':
        result_of(second.cancel_goal_async())
        assert result_of(second_result).status == GoalStatus.STATUS_CANCELED
    assert_stream_within_limits(MODEL, client.joint_states.messages(), PERIOD)


@pytest.mark.parametrize('newer', ['action', 'target_path', 'target_point', 'target_pose'])
def test_a_newer_goal_of_any_kind_preempts_the_running_one(client, action, newer):
    client.joint_states.clear()
    handle, result = send(action, line_goal(20.0))
    client.status.wait_for(lambda s: s.mode == IKStatus.MODE_PATH and s.path_index > 10)
    here = MODEL.position(np.array(client.joint_states.last().position))
    if newer == 'action':
        second, second_result = send(action, line_goal(0.5, poses=3))
        assert second.accepted
    elif newer == 'target_path':
        client.paths.publish(line_goal(0.5, poses=3).path)
    elif newer == 'target_point':
        client.points.publish(point(here))
    else:
        client.poses.publish(pose(here))
    answer = result_of(result)
    assert answer.status == GoalStatus.STATUS_ABORTED
    assert answer.result.outcome == FollowPath.Result.PREEMPTED
    kind = {'action': 'path', 'target_path': 'path', 'target_point': 'point',
            'target_pose': 'pose'}[newer]
    assert f'preempted by a newer {kind} goal' in answer.result.message
    if newer == 'action':
        assert result_of(second_result).status == GoalStatus.STATUS_SUCCEEDED
    assert_stream_within_limits(MODEL, client.joint_states.messages(), PERIOD)


def test_a_100000_period_path_starts_in_the_first_period_after_acceptance(client, action):
    """Sample 0 plays in the period the acceptance falls in or the next (never later)."""
    stream_until_reached(client, MODEL, START, TOLERANCE)
    goal = line_goal(99_999 * PERIOD, poses=2)
    client.status.clear()
    client.joint_states.clear()
    handle, result = send(action, goal)
    assert handle.accepted
    accepted = seconds(handle.stamp)
    client.status.wait_for(lambda s: s.mode == IKStatus.MODE_PATH and s.path_index > 5)
    result_of(handle.cancel_goal_async())
    assert result_of(result).result.samples == 100_000
    statuses = client.status.messages()
    # A played sample reports the solver's time on it, a held period none; a status is
    # stamped at the end of its period, and periods the loop skipped (overruns) come on top.
    first = next(s for s in statuses if s.mode == IKStatus.MODE_PATH and s.compute_time > 0)
    skipped = first.overruns - statuses[0].overruns
    assert first.path_index == 0
    assert seconds(first.header.stamp) < accepted + (2 + skipped) * PERIOD, (
        seconds(first.header.stamp) - accepted, skipped)
    states = client.joint_states.messages()
    assert_stream_within_limits(MODEL, states, PERIOD)

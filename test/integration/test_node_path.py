# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""target_path: the paper's outer loop on a nav_msgs/Path; joint_trajectory for ros2_control."""

import math

from builtin_interfaces.msg import Time
from nav_msgs.msg import Path
import node_harness
from node_harness import assert_stream_within_limits, packaged_model, packaged_parameters, \
    point, pose, stream_until_reached
import numpy as np
from pa10_active_set_ik_interfaces.msg import IKStatus

MODEL = packaged_model()
PARAMETERS = packaged_parameters()
TOLERANCE = PARAMETERS['position_tolerance']
PERIOD = 1.0 / PARAMETERS['control_rate']
# The paper's first task (Section 5): a straight line from (-0.2, 0.2, 0) to (0.4, 0.6, 0.5) m.
LINE_START, LINE_END = np.array([-0.2, 0.2, 0.0]), np.array([0.4, 0.6, 0.5])
client = node_harness.client     # the fixture: one ik_node with the packaged file per module


def line_path(count, duration=None) -> Path:
    """Return the paper's line as ``count`` poses over ``duration`` s (None: unstamped)."""
    path = Path()
    path.header.frame_id = 'base_link'
    for s in np.linspace(0.0, 1.0, count):
        msg = pose(LINE_START + s * (LINE_END - LINE_START))
        if duration is not None:
            seconds = 100.0 + s * duration   # only the time from the first stamp counts
            msg.header.stamp = Time(sec=int(seconds), nanosec=round(seconds % 1 * 1e9))
        path.poses.append(msg)
    return path


def seconds(duration) -> float:
    return duration.sec + 1e-9 * duration.nanosec


def test_the_papers_straight_line_is_tracked_inside_the_limits(client):
    stream_until_reached(client, MODEL, LINE_START, TOLERANCE)
    client.joint_states.clear()
    client.paths.publish(line_path(41, duration=4.0))
    trajectory = client.trajectories.wait_for(timeout=30.0)
    path_samples = round(4.0 / PERIOD) + 1
    samples = len(trajectory.points)          # the path's, then the periods that stop the arm
    assert path_samples <= samples <= path_samples + 100
    assert list(trajectory.joint_names) == PARAMETERS['joint_names']
    times = np.array([seconds(p.time_from_start) for p in trajectory.points])
    assert np.all(np.diff(times) > 0)
    np.testing.assert_allclose(times, PERIOD * np.arange(1, samples + 1), atol=1e-9)
    planned = np.array([p.positions for p in trajectory.points])
    velocities = np.array([p.velocities for p in trajectory.points])
    accelerations = np.array([p.accelerations for p in trajectory.points])
    assert np.all(planned >= MODEL.lower) and np.all(planned <= MODEL.upper)
    # Velocities and accelerations are the differences of the points, from rest to rest.
    start = np.array(client.joint_states.messages()[0].position)
    differences = np.diff(np.vstack((start, planned)), axis=0) / PERIOD
    np.testing.assert_allclose(velocities, differences, atol=1e-9)
    changes = np.diff(np.vstack((np.zeros(MODEL.n), differences)), axis=0) / PERIOD
    np.testing.assert_allclose(accelerations, changes, atol=1e-6)
    assert np.all(np.abs(differences) <= MODEL.velocity_limits * (1 + 1e-9))
    assert np.all(np.abs(changes) <= MODEL.acceleration_limits * (1 + 1e-9) + 1e-6)
    np.testing.assert_array_equal(velocities[-1], np.zeros(MODEL.n))
    # Tracked to the paper's accuracy once the arm, starting from rest, is up to speed.
    line = LINE_START + np.linspace(0, 1, path_samples)[:, None] * (LINE_END - LINE_START)
    errors = np.linalg.norm([MODEL.position(q) - p for q, p in zip(planned, line)], axis=1)
    assert errors[50:].max() <= 2 * TOLERANCE, errors[50:].max()
    assert np.linalg.norm(MODEL.position(planned[-1]) - LINE_END) <= TOLERANCE
    # The node streams exactly the trajectory it published, one sample per period.
    client.status.wait_for(lambda s: s.mode == IKStatus.MODE_IDLE, timeout=20.0)
    received = client.joint_states.messages()
    assert_stream_within_limits(MODEL, received, PERIOD)
    streamed = np.array([msg.position for msg in received])
    assert any(np.array_equal(streamed[k:k + samples], planned) for k in range(len(streamed)))
    progress = [s.path_index for s in client.status.messages()
                if s.mode == IKStatus.MODE_PATH and s.path_length == samples]
    assert progress[-1] == samples - 1 and np.all(np.diff(progress) >= 0)


def test_unstamped_path_is_spaced_by_the_default_period(client):
    client.trajectories.clear()
    client.paths.publish(line_path(30))
    trajectory = client.trajectories.wait_for(timeout=30.0)
    step = PARAMETERS['path_default_period']
    samples = len(trajectory.points)      # the path's, then those that stop the arm at rest
    assert round(29 * step / PERIOD) + 1 <= samples <= round(29 * step / PERIOD) + 301
    assert not np.any(trajectory.points[-1].velocities)
    client.status.wait_for(lambda s: s.mode == IKStatus.MODE_PATH and s.path_length == samples
                           and s.path_index == samples - 1, timeout=20.0)
    client.status.wait_for(lambda s: s.mode == IKStatus.MODE_IDLE, timeout=20.0)


def test_poses_naming_the_base_frame_or_none_make_one_path(client):
    """Poses of two frame ids are read by rclpy, those of one as arrays: the same path."""
    for mixed in (False, True):
        stream_until_reached(client, MODEL, LINE_START, TOLERANCE)
        path = line_path(30, duration=1.0)
        for msg in path.poses[::2] if mixed else ():
            msg.header.frame_id = ''
        client.trajectories.clear()
        client.paths.publish(path)
        trajectory = client.trajectories.wait_for(timeout=30.0)
        assert len(trajectory.points) >= round(1.0 / PERIOD) + 1
        end = MODEL.position(np.array(trajectory.points[-1].positions))
        assert np.linalg.norm(end - LINE_END) <= TOLERANCE
        client.status.wait_for(lambda s: s.mode == IKStatus.MODE_IDLE, timeout=20.0)


def test_bad_paths_are_rejected_and_the_node_keeps_going(client):
    client.paths.publish(Path())
    client.status.wait_for(lambda s: 'target_path rejected: the path has no poses' in s.message)
    decreasing = line_path(5, duration=1.0)
    decreasing.poses.reverse()
    client.paths.publish(decreasing)
    client.status.wait_for(lambda s: 'must not decrease' in s.message)
    with_inf = line_path(5)
    with_inf.poses[2].pose.position.y = math.inf
    client.paths.publish(with_inf)
    client.status.wait_for(lambda s: 'finite' in s.message)
    wrong_frame = line_path(5)
    wrong_frame.poses[3].header.frame_id = 'odom'
    client.paths.publish(wrong_frame)
    status = client.status.wait_for(lambda s: "'odom'" in s.message)
    assert status.mode == IKStatus.MODE_IDLE


def test_a_streaming_target_replaces_a_running_path(client):
    client.paths.publish(line_path(41, duration=4.0))
    client.status.wait_for(lambda s: s.mode == IKStatus.MODE_PATH and s.path_index > 10,
                           timeout=30.0)
    here = MODEL.position(np.array(client.joint_states.last().position))
    client.points.publish(point(here))
    status = client.status.wait_for(lambda s: s.mode != IKStatus.MODE_PATH, timeout=5.0)
    assert status.mode == IKStatus.MODE_POINT


def test_a_path_that_ends_off_its_last_pose_says_why_in_ik_status(client):
    # The line, then 1 s at a point 3 m away: out of reach.
    path = line_path(11, duration=1.0)
    far = pose([3.0, 0.0, 0.5])
    far.header.stamp = Time(sec=102)
    path.poses.append(far)
    client.paths.publish(path)
    trajectory = client.trajectories.wait_for(timeout=30.0)
    status = client.status.wait_for(lambda s: s.mode == IKStatus.MODE_IDLE, timeout=20.0)
    last = np.array(trajectory.points[-1].positions)
    error = np.linalg.norm(MODEL.position(last) - [3.0, 0.0, 0.5])    # recomputed here
    assert status.message.startswith(f'path ended {error:.4g} m'), status.message
    assert status.message.endswith('it is out of reach; the arm is at the closest point found')

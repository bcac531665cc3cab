# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""Messages to arrays and back (needs the built interfaces, no ROS graph)."""

import math

from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import PoseStamped
from hypothesis import given, strategies as st
import numpy as np
from pa10_active_set_ik import ArmModel, RequestError
from pa10_active_set_ik.ros import conversions
from pa10_active_set_ik.ros.path_bytes import pose_values
from pa10_active_set_ik.ros.tracker import CycleReport, Mode
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

NAMES = [f'joint{i}' for i in range(1, 8)]
MODEL = ArmModel.from_urdf()


def pose(frame='', x=0.3, w=1.0, z_turn=0.0):
    msg = PoseStamped()
    msg.header.frame_id = frame
    msg.pose.position.x, msg.pose.position.z = x, 0.5
    msg.pose.orientation.z, msg.pose.orientation.w = math.sin(z_turn / 2), math.cos(z_turn / 2)
    msg.pose.orientation.w *= w
    return msg


def test_a_pose_in_the_base_frame_unpacks_to_a_position_and_a_rotation():
    position, rotation = conversions.unpack_pose(pose('base_link', z_turn=0.4), MODEL)
    np.testing.assert_array_equal(position, [0.3, 0.0, 0.5])
    np.testing.assert_allclose(rotation[:2, :2], [[math.cos(0.4), -math.sin(0.4)],
                                                  [math.sin(0.4), math.cos(0.4)]], atol=1e-15)
    conversions.unpack_pose(pose(''), MODEL)          # empty frame_id = the base frame
    with pytest.raises(RequestError, match="frame_id 'world' is not 'base_link'"):
        conversions.unpack_pose(pose('world'), MODEL)
    with pytest.raises(RequestError, match='target position must be finite'):
        conversions.unpack_pose(pose(x=math.nan), MODEL)


@pytest.mark.parametrize('x', [1e308, -1e30, 14.0])
def test_a_target_beyond_ten_times_the_reach_is_refused(x):
    assert 13.0 < MODEL.target_bound < 14.0           # the PA-10 reaches 1.317 m
    with pytest.raises(RequestError, match='farther than 13.17 m from the base frame'):
        conversions.unpack_pose(pose(x=x), MODEL)
    conversions.unpack_pose(pose(x=13.0), MODEL)


@given(st.lists(st.tuples(st.integers(0, 2**31 - 1), st.integers(0, 10**9 - 1),
                          *[st.floats(-7, 7)] * 3,
                          *[st.floats(-1, 1)] * 4).filter(lambda v: np.linalg.norm(v[5:]) > 1e-3),
                min_size=1, max_size=20))
def test_many_poses_unpack_as_each_one_does(values):
    poses = []
    for sec, nanosec, *numbers in values:
        msg = PoseStamped()
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        p, o = msg.pose.position, msg.pose.orientation
        p.x, p.y, p.z, o.x, o.y, o.z, o.w = numbers
        poses.append(msg)
    stamps, positions, rotations = conversions.unpack_poses(*pose_values(poses), MODEL)
    one_by_one = [conversions.unpack_pose(msg, MODEL) for msg in poses]
    np.testing.assert_array_equal(stamps, [sec + 1e-9 * nanosec for sec, nanosec, *_ in values])
    np.testing.assert_array_equal(positions, [position for position, _ in one_by_one])
    np.testing.assert_allclose(rotations, [rotation for _, rotation in one_by_one], atol=1e-15)


def test_many_poses_are_refused_by_the_first_bad_one():
    good = pose('base_link')
    for bad, message in ((pose('world'), "frame_id 'world' is not 'base_link'"),
                         (pose(x=math.inf), r'pose 1: target position must be finite'),
                         (pose(x=1e200), r'pose 1: target position \[1e\+200, 0.0, 0.5\] is '
                                         'farther than'),
                         (pose(w=0.0), 'pose 1: quaternion must have a non-zero norm')):
        with pytest.raises(RequestError, match=message):
            conversions.unpack_poses(*pose_values([good, bad, good]), MODEL)


def test_seeds_are_matched_by_name():
    seed = JointState(name=list(reversed(NAMES)), position=[float(i) for i in range(7)])
    np.testing.assert_array_equal(conversions.seed_positions(seed, NAMES), np.arange(7)[::-1])
    assert conversions.seed_positions(JointState(), NAMES) is None
    for bad, message in (
            (JointState(name=NAMES, position=[0.0] * 6), '7 names but 6 positions'),
            (JointState(name=NAMES[:6] + ['joint1'], position=[0.0] * 7), 'more than once'),
            (JointState(name=NAMES[:6] + ['elbow'], position=[0.0] * 7), "unknown \\['elbow'\\]"),
            (JointState(name=NAMES, position=[math.inf] + [0.0] * 6), 'must be finite')):
        with pytest.raises(RequestError, match=message):
            conversions.seed_positions(bad, NAMES)


def test_timeouts_keep_their_fractions_and_zero_means_the_default():
    assert conversions.time_budget(Duration(sec=1, nanosec=250_000_000)) == 1.25
    assert conversions.time_budget(Duration()) is None
    with pytest.raises(RequestError, match='non-negative Duration'):
        conversions.time_budget(Duration(sec=-1))


def test_times_are_to_the_nanosecond_up_to_the_latest_a_message_holds():
    assert conversions.time(1.25) == Time(sec=1, nanosec=250_000_000)
    assert conversions.time(math.nan) == Time()
    latest = 2**31 - 1 + 0.9999999999        # a measured stamp read back rounds past it
    assert conversions.time(latest) == Time(sec=2**31 - 1, nanosec=999_999_999)


def test_status_and_joint_state_messages_carry_the_report():
    report = CycleReport(q=np.arange(7.0), velocity=np.ones(7), acceleration=np.zeros(7),
                         position_error=1e-3, orientation_error=0.0, converged=False,
                         mode=Mode.PATH, path_index=4, path_length=9, iterations=3,
                         cases=np.array([0, 1, 2, 3, 0, 0, 0], np.int8), backtracked=False,
                         compute_time=0.0, message='why')
    header = Header(frame_id='base_link')
    status = conversions.ik_status(report, NAMES, header, overruns=2)
    assert (status.mode, status.path_index, status.path_length, status.iterations) == (3, 4, 9, 3)
    assert list(status.active_set) == [0, 1, 2, 3, 0, 0, 0] and status.overruns == 2
    assert conversions.joint_state(report, NAMES, header).position.tolist() == list(range(7))

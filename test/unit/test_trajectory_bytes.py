# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""joint_trajectory written as bytes: the CDR writer against the message rclpy serializes."""

from builtin_interfaces.msg import Duration
from hypothesis import given, settings, strategies as st
import numpy as np
from pa10_active_set_ik.ik.results import TrackResult
from pa10_active_set_ik.ros.trajectory_bytes import joint_trajectory_bytes
from rclpy.serialization import deserialize_message
from ros_strings import ros_strings
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

TEXT = ros_strings(11)
NUMBER = st.floats(allow_nan=True, allow_infinity=True)


def trajectory_message(plan: TrackResult, names, period: float, header: Header):
    """Make the message point by point, of Python objects (the independent computation)."""
    period_ns = round(period * 1e9)
    points = []
    for k, (q, v, a) in enumerate(zip(plan.q, plan.velocity, plan.acceleration)):
        end = (k + 1) * period_ns
        points.append(JointTrajectoryPoint(
            positions=q.tolist(), velocities=v.tolist(), accelerations=a.tolist(),
            time_from_start=Duration(sec=end // 10**9, nanosec=end % 10**9)))
    return JointTrajectory(header=header, joint_names=names, points=points)


@st.composite
def plans(draw):
    n, count = draw(st.integers(1, 8)), draw(st.integers(0, 6))
    arrays = [np.array(draw(st.lists(NUMBER, min_size=n * count, max_size=n * count)),
                       dtype=float).reshape(count, n) for _ in range(3)]
    zeros = np.zeros(count)
    return TrackResult(q=arrays[0], velocity=arrays[1], position_error=zeros,
                       orientation_error=zeros, converged=zeros > 0,
                       iterations=zeros.astype(int), cases=np.zeros((count, n), np.int8),
                       backtracked=zeros > 0, compute_time=zeros, acceleration=arrays[2])


@settings(max_examples=300, deadline=None)
@given(plans(), st.data(), st.sampled_from([0.001, 0.004, 0.01, 1 / 3, 2.5]))
def test_the_bytes_are_what_rclpy_serializes_of_the_message(plan, data, period):
    n = plan.q.shape[1]
    names = data.draw(st.lists(TEXT, min_size=n, max_size=n))
    header = Header(frame_id=data.draw(TEXT))
    header.stamp.sec = data.draw(st.integers(-2**31, 2**31 - 1))
    header.stamp.nanosec = data.draw(st.integers(0, 999_999_999))
    raw = joint_trajectory_bytes(plan, names, period, (header.stamp.sec, header.stamp.nanosec),
                                 header.frame_id)
    expected = trajectory_message(plan, names, period, header)
    assert_same(deserialize_message(raw, JointTrajectory), expected)


def assert_same(got: JointTrajectory, expected: JointTrajectory):
    assert got.header == expected.header and got.joint_names == expected.joint_names
    assert len(got.points) == len(expected.points)
    for point, sent in zip(got.points, expected.points):
        for name in ('positions', 'velocities', 'accelerations', 'effort'):
            np.testing.assert_array_equal(getattr(point, name), getattr(sent, name))
        assert point.time_from_start == sent.time_from_start


def test_a_long_trajectory_reads_back_as_written():
    count = 20_000
    rng = np.random.default_rng(3)
    q, velocity, acceleration = (rng.normal(size=(count, 7)) for _ in range(3))
    zeros = np.zeros(count)
    plan = TrackResult(q=q, velocity=velocity, position_error=zeros, orientation_error=zeros,
                       converged=zeros > 0, iterations=zeros.astype(int),
                       cases=np.zeros((count, 7), np.int8), backtracked=zeros > 0,
                       compute_time=zeros, acceleration=acceleration)
    msg = deserialize_message(joint_trajectory_bytes(plan, list('abcdefg'), 0.001, (5, 6)),
                              JointTrajectory)
    assert len(msg.points) == count and msg.joint_names == list('abcdefg')
    last = msg.points[-1]
    np.testing.assert_array_equal(last.positions, q[-1])
    np.testing.assert_array_equal(last.accelerations, acceleration[-1])
    assert (last.time_from_start.sec, last.time_from_start.nanosec) == (20, 0)

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""A measured JointState read from its bytes: the CDR reader against rclpy's deserializer."""

from hypothesis import given, settings, strategies as st
import numpy as np
from pa10_active_set_ik import RequestError
from pa10_active_set_ik.ros.cdr import CDR_LE
from pa10_active_set_ik.ros.joint_state_bytes import JointStateReader, read_deserialized
import pytest
from rclpy.serialization import serialize_message
from ros_strings import ros_strings
from sensor_msgs.msg import JointState

NAME = ros_strings(12)
VALUES = st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=9)


@st.composite
def joint_states(draw) -> JointState:
    msg = JointState(name=draw(st.lists(NAME, max_size=9)), position=draw(VALUES),
                     velocity=draw(VALUES), effort=draw(VALUES))
    msg.header.frame_id = draw(NAME)
    msg.header.stamp.sec = draw(st.integers(-2**31, 2**31 - 1))
    msg.header.stamp.nanosec = draw(st.integers(0, 999_999_999))
    return msg


def assert_same(fields, msg: JointState):
    names, positions, velocities, stamp = fields
    assert names == tuple(msg.name)
    for got, sent in ((positions, msg.position), (velocities, msg.velocity)):
        assert all(isinstance(value, float) for value in got)
        np.testing.assert_array_equal(np.array(got, dtype=float), np.array(sent))
    assert stamp == msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


@settings(max_examples=100, deadline=None)
@given(st.lists(joint_states(), min_size=1, max_size=4), st.lists(st.integers(0, 3), max_size=8))
def test_the_cdr_reader_reads_what_rclpy_deserializes(messages, repeats):
    """One reader, messages whose names change and repeat, as a robot's may."""
    reader = JointStateReader()
    for msg in messages + [messages[k % len(messages)] for k in repeats]:
        raw = serialize_message(msg)
        assert raw[:2] == CDR_LE        # the encoding every middleware here sends
        assert_same(reader.read_cdr(raw), msg)
        assert_same(read_deserialized(raw), msg)
        assert_same(reader.read(raw), msg)


@settings(max_examples=100, deadline=None)
@given(st.lists(NAME, max_size=9), st.lists(st.tuples(VALUES, VALUES, st.sampled_from(['', 'b'])),
                                            min_size=1, max_size=6))
def test_the_same_names_with_arrays_of_other_lengths_are_read_as_sent(names, arrays):
    """The kept layout never outlives the arrays it was found for."""
    reader = JointStateReader()
    for positions, velocities, frame in arrays:
        msg = JointState(name=names, position=positions, velocity=velocities)
        msg.header.frame_id = frame
        assert_same(reader.read(serialize_message(msg)), msg)


@settings(max_examples=100, deadline=None)
@given(joint_states(), st.data())
def test_bytes_cut_before_the_velocities_end_are_refused(msg, data):
    raw = serialize_message(msg)
    # The reader stops after the velocities. Without efforts, what follows them is the efforts'
    # count and the serializer's padding: 8 to 16 bytes (Fast DDS), so cut 17 short of that.
    msg.effort = []
    end = len(serialize_message(msg)) - 17
    cut = raw[:data.draw(st.integers(0, max(end, 0)))]
    with pytest.raises(RequestError, match='not a serialized JointState'):
        JointStateReader().read(cut)


@settings(max_examples=150, deadline=None)
@given(st.binary(max_size=200))
def test_any_bytes_give_fields_or_a_request_error(tail):
    reader = JointStateReader()
    for raw in (CDR_LE + tail, tail):
        try:
            names, positions, velocities, stamp = reader.read(raw)
        except RequestError:
            continue
        assert all(isinstance(name, str) for name in names)
        assert all(isinstance(value, float) for value in positions + velocities)
        assert isinstance(stamp, float)

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""Streamed targets read from their bytes: the CDR reader against rclpy's deserializer."""

import struct

from geometry_msgs.msg import Point, PoseStamped
from hypothesis import given, settings, strategies as st
import numpy as np
from pa10_active_set_ik import RequestError
from pa10_active_set_ik.ros.cdr import CDR_LE
from pa10_active_set_ik.ros.target_bytes import read_point, read_pose
import pytest
from rclpy.serialization import serialize_message
from ros_strings import ros_strings

NAME = ros_strings(12)
NUMBER = st.floats(allow_nan=True, allow_infinity=True)


def big_endian(numbers, frame_id: bytes | None = None) -> bytes:
    """Write a Point (no frame) or PoseStamped (a stamp of 0) in big-endian CDR, by hand."""
    if frame_id is None:
        return b'\x00\x00\x00\x00' + struct.pack('>3d', *numbers)
    head = struct.pack('>iII', 0, 0, len(frame_id) + 1) + frame_id + b'\x00'
    head += b'\x00' * (-len(head) % 8)
    return b'\x00\x00\x00\x00' + head + struct.pack(f'>{len(numbers)}d', *numbers)


@settings(max_examples=100, deadline=None)
@given(st.tuples(NUMBER, NUMBER, NUMBER))
def test_a_point_is_read_as_sent(xyz):
    raw = serialize_message(Point(x=xyz[0], y=xyz[1], z=xyz[2]))
    assert raw[:2] == CDR_LE        # the encoding every middleware here sends
    np.testing.assert_array_equal(read_point(raw), xyz)
    np.testing.assert_array_equal(read_point(big_endian(xyz)), xyz)


@settings(max_examples=100, deadline=None)
@given(NAME, st.lists(NUMBER, min_size=7, max_size=7), st.integers(-2**31, 2**31 - 1))
def test_a_pose_is_read_as_sent(frame_id, numbers, sec):
    msg = PoseStamped()
    msg.header.frame_id, msg.header.stamp.sec = frame_id, sec
    p, o = msg.pose.position, msg.pose.orientation
    p.x, p.y, p.z, o.x, o.y, o.z, o.w = numbers
    raw = serialize_message(msg)
    assert raw[:2] == CDR_LE
    for read in (read_pose(raw), read_pose(big_endian(numbers, frame_id.encode()))):
        assert read[0] == frame_id
        np.testing.assert_array_equal(read[1], numbers)


@settings(max_examples=100, deadline=None)
@given(NAME, st.data())
def test_bytes_cut_short_are_refused(frame_id, data):
    msg = PoseStamped()
    msg.header.frame_id = frame_id
    for raw, read, name in ((serialize_message(Point()), read_point, 'Point'),
                            (serialize_message(msg), read_pose, 'PoseStamped')):
        cut = raw[:data.draw(st.integers(0, len(raw) - 1))]
        with pytest.raises(RequestError, match=f'not a serialized {name}'):
            read(cut)


@settings(max_examples=150, deadline=None)
@given(st.binary(max_size=120))
def test_any_bytes_give_numbers_or_a_request_error(tail):
    for raw in (CDR_LE + tail, tail):
        for read, count in ((read_point, 3), (lambda b: read_pose(b)[1], 7)):
            try:
                numbers = read(raw)
            except RequestError:
                continue
            assert len(numbers) == count and all(isinstance(x, float) for x in numbers)


@given(st.binary(min_size=1, max_size=8).filter(lambda b: not _utf8(b)))
def test_a_frame_id_that_is_not_utf8_is_refused(frame):
    """The one ValueError of the little-endian path: a hostile frame_id must not escape."""
    msg = PoseStamped()
    msg.header.frame_id = 'a' * len(frame)
    raw = bytearray(serialize_message(msg))
    raw[16:16 + len(frame)] = frame                   # the frame's characters
    with pytest.raises(RequestError, match='not a serialized PoseStamped'):
        read_pose(bytes(raw))


def _utf8(data: bytes) -> bool:
    try:
        data.split(b'\x00', 1)[0].decode()
    except UnicodeDecodeError:
        return False
    return True

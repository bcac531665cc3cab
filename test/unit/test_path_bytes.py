# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""A target_path read from its bytes: the CDR reader against rclpy's deserializer."""

import struct

from geometry_msgs.msg import PoseStamped
from hypothesis import given, settings, strategies as st
from nav_msgs.msg import Path
import numpy as np
from pa10_active_set_ik import RequestError
from pa10_active_set_ik.ros import path_bytes
from pa10_active_set_ik.ros.cdr import align, CDR_LE
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from ros_strings import ros_strings

FRAME = ros_strings(11)
NUMBER = st.floats(allow_nan=True, allow_infinity=True)


@st.composite
def poses(draw, frames) -> PoseStamped:
    msg = PoseStamped()
    msg.header.frame_id = draw(frames)
    msg.header.stamp.sec = draw(st.integers(-2**31, 2**31 - 1))
    msg.header.stamp.nanosec = draw(st.integers(0, 2**32 - 1))
    p, o = msg.pose.position, msg.pose.orientation
    p.x, p.y, p.z, o.x, o.y, o.z, o.w = draw(st.lists(NUMBER, min_size=7, max_size=7))
    return msg


@st.composite
def paths(draw) -> Path:
    """Paths whose poses name one frame (most robots' paths), or several."""
    one = draw(FRAME)
    frames = st.just(one) if draw(st.booleans()) else FRAME
    msg = Path(poses=draw(st.lists(poses(frames), max_size=7)))
    msg.header.frame_id = draw(FRAME)
    return msg


def assert_same(fields: path_bytes.PathFields, msg: Path):
    expected = path_bytes.path_fields(msg)
    assert fields.frame_id == expected.frame_id
    assert fields.frames == expected.frames
    assert fields.values.shape == expected.values.shape == (len(msg.poses), 9)
    np.testing.assert_array_equal(fields.values, expected.values)      # NaN where NaN


@settings(max_examples=300, deadline=None)
@given(paths())
def test_the_cdr_reader_reads_what_rclpy_deserializes(msg):
    raw = serialize_message(msg)
    assert raw[:2] == CDR_LE        # the encoding every middleware here sends
    assert_same(path_bytes.read_path(raw), msg)
    assert_same(path_bytes.read_deserialized(raw), msg)


@settings(max_examples=100, deadline=None)
@given(paths())
def test_poses_of_one_frame_are_read_as_arrays_and_others_by_rclpy(msg):
    fields = path_bytes._read_cdr(serialize_message(msg))
    if len({pose.header.frame_id for pose in msg.poses}) <= 1:
        assert_same(fields, msg)
    else:
        assert fields is None


def test_a_long_path_is_read_as_sent():
    msg = Path()
    msg.header.frame_id = 'base_link'
    for k in range(1000):
        pose = PoseStamped()
        pose.header.frame_id = 'base_link'
        pose.header.stamp.sec, pose.header.stamp.nanosec = k // 100, (k % 100) * 10_000_000
        pose.pose.position.x, pose.pose.orientation.w = 0.001 * k, 1.0
        msg.poses.append(pose)
    fields = path_bytes.read_path(serialize_message(msg))
    np.testing.assert_array_equal(fields.values[:, 2], 0.001 * np.arange(1000))
    assert_same(fields, msg)


@settings(max_examples=100, deadline=None)
@given(paths(), st.data())
def test_cut_or_garbled_bytes_are_refused_or_read_as_some_path(msg, data):
    """Bytes that are no Path never raise anything but RequestError."""
    raw = serialize_message(msg)
    cut = raw[:data.draw(st.integers(0, len(raw)))]
    garbled = bytearray(raw)
    if garbled:
        garbled[data.draw(st.integers(0, len(raw) - 1))] = data.draw(st.integers(0, 255))
    for bad in (cut, bytes(garbled)):
        try:
            fields = path_bytes.read_path(bad)
        except RequestError as error:
            assert 'not a serialized Path' in str(error)
        else:
            assert fields.values.shape[1] == 9


@pytest.mark.parametrize('raw', [b'', b'\x00', CDR_LE, CDR_LE + b'\x00\x00' + b'\xff' * 12])
def test_bytes_too_short_for_a_path_are_refused(raw):
    with pytest.raises(RequestError, match='not a serialized Path'):
        path_bytes.read_path(raw)


def crafted_path(header_frame: bytes, pose_frame: bytes, count: int, claimed=None) -> bytes:
    """Return a Path's bytes with its frame ids' bytes as given, NUL or not."""
    data = bytearray(CDR_LE + b'\x00\x00') + struct.pack('<iI', 1, 2)

    def pad(size):
        data.extend(bytes(align(len(data), size) - len(data)))
    data += struct.pack('<I', len(header_frame)) + header_frame
    pad(4)
    data += struct.pack('<I', count if claimed is None else claimed)
    for k in range(count):
        pad(4)
        data += struct.pack('<iII', k, 0, len(pose_frame)) + pose_frame
        pad(8)
        data += struct.pack('<7d', 0.1 * k, 0.2, 0.3, 0.0, 0.0, 0.0, 1.0)
    return bytes(data)


@pytest.mark.parametrize('header_frame, pose_frame', [
    (b'base_linkX', b'\x00'), (b'\x00', b'base_linkX'), (b'X', b'X'),      # no NUL at the end
    (b'base_link\x00junk\x00', b'base_link\x00zz\x00'),                   # a NUL inside
    (b'', b'')])                                                          # no byte at all
def test_frame_ids_are_read_as_rclpy_reads_them(header_frame, pose_frame):
    """A frame is never read as the base frame where rclpy reads another."""
    raw = crafted_path(header_frame, pose_frame, 3)
    assert_same(path_bytes.read_path(raw), deserialize_message(raw, Path))


def test_a_pose_count_beyond_the_bytes_is_refused():
    for claimed in (5_000_000, 2**32 - 1):
        with pytest.raises(RequestError, match='not a serialized Path'):
            path_bytes.read_path(crafted_path(b'\x00', b'\x00', 1, claimed))

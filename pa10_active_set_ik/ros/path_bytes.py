# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
target_path read straight from its serialized bytes, without a Python object per pose.

rclpy makes some ten Python objects of each pose of a nav_msgs/Path, and frees them after the
callback, holding the interpreter that the control loop needs all the while (doc/design.md,
"Long paths arrive and leave as bytes"). Poses in little-endian CDR that all name one frame
are read as arrays; any other path goes through rclpy.
"""

from typing import NamedTuple

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
import numpy as np
from numpy.typing import NDArray
from rclpy.serialization import deserialize_message

from .cdr import align, CDR_LE, FRAME_ID_AT, HEADER, MALFORMED, POSE_NUMBERS, string_at, UINT32
from ..exceptions import RequestError


class PathFields(NamedTuple):
    """A path's frame ids and the numbers of its poses, as :func:`pose_values` gives them."""

    frame_id: str
    frames: frozenset[str]
    values: NDArray[np.float64]      # (N, 9)


def read_path(raw: bytes) -> PathFields:
    """Return the fields of a serialized Path; RequestError if it is not one."""
    try:
        fields = _read_cdr(raw) if raw[:2] == CDR_LE else None
        return read_deserialized(raw) if fields is None else fields
    except MALFORMED as error:
        raise RequestError(f'not a serialized Path ({error})') from None


def read_deserialized(raw: bytes) -> PathFields:
    """Return the fields of a serialized Path by rclpy's deserialization."""
    return path_fields(deserialize_message(raw, Path))


def path_fields(msg: Path) -> PathFields:
    """Return the fields of a Path message (a follow_path goal's)."""
    return PathFields(msg.header.frame_id, *pose_values(msg.poses))


def _read_cdr(raw: bytes) -> PathFields | None:
    """
    Return the fields of a Path in little-endian CDR, None if its poses name different frames.

    The first pose is read as it lies; past it every pose starts on an 8-byte boundary, so
    that poses of one frame are records of one size, read as an array. Each record's length
    and frame are checked: where they all match, each record lies where the previous one ends.
    """
    frame_id, at = string_at(raw, FRAME_ID_AT)
    at = align(at, 4)
    count, = UINT32.unpack_from(raw, at)
    if count == 0:
        return PathFields(frame_id, frozenset(), np.empty((0, 9)))
    at = align(at + 4, 4)
    sec, nanosec, length = HEADER.unpack_from(raw, at)
    frame = raw[at + 12:at + 12 + length]
    pose_frame, end = string_at(raw, at + 8)
    numbers = align(end, 8)
    first = np.frombuffer(raw, '<f8', POSE_NUMBERS, numbers)
    start = numbers + 8 * POSE_NUMBERS
    offset = align(start + 12 + length, 8) - start        # of a record's numbers
    size = offset + 8 * POSE_NUMBERS
    if len(raw) < start + (count - 1) * size:
        return None
    records = np.frombuffer(raw, np.uint8, (count - 1) * size, start).reshape(count - 1, size)
    lengths = records[:, 8:12].copy().view('<u4')[:, 0]
    if np.any(lengths != length) or np.any(records[:, 12:12 + length]
                                           != np.frombuffer(frame, np.uint8)):
        return None
    values = np.empty((count, 9))
    values[0] = (sec, nanosec, *first)
    values[1:, 0] = records[:, 0:4].copy().view('<i4')[:, 0]
    values[1:, 1] = records[:, 4:8].copy().view('<u4')[:, 0]
    values[1:, 2:] = records[:, offset:size].copy().view('<f8')
    return PathFields(frame_id, frozenset((pose_frame,)), values)


def pose_values(poses: list[PoseStamped]) -> tuple[frozenset[str], NDArray[np.float64]]:
    """
    Return the frame ids of many poses and their numbers (N, 9), read out in one pass.

    A row: header.stamp.sec, .nanosec, the position's x, y, z, the orientation's x, y, z, w.
    """
    values = np.array([(m.header.stamp.sec, m.header.stamp.nanosec, m.pose.position.x,
                        m.pose.position.y, m.pose.position.z, m.pose.orientation.x,
                        m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w)
                       for m in poses], dtype=float).reshape(-1, 9)
    return frozenset(pose.header.frame_id for pose in poses), values

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Streamed targets read straight from their serialized bytes, in the control loop's period.

rclpy's conversion of a PoseStamped into a Python message costs some five times what taking
its bytes costs; poses and points in little-endian CDR are read directly, others go through
rclpy (doc/design.md, "The control loop takes its own inputs").
"""

import struct

from geometry_msgs.msg import Point, PoseStamped
from rclpy.serialization import deserialize_message

from .cdr import align, CDR_LE, FRAME_ID_AT, MALFORMED, POSE_NUMBERS, string_at
from ..exceptions import RequestError

POINT = struct.Struct('<3d')        # x, y, z
POSE = struct.Struct(f'<{POSE_NUMBERS}d')


def read_point(raw: bytes) -> tuple[float, ...]:
    """Return a serialized Point's x, y, z; RequestError if it is not one."""
    try:
        if raw[:2] == CDR_LE:
            return POINT.unpack_from(raw, 4)
        msg = deserialize_message(raw, Point)
    except MALFORMED as error:
        raise RequestError(f'not a serialized Point ({error})') from None
    return msg.x, msg.y, msg.z


def read_pose(raw: bytes) -> tuple[str, tuple[float, ...]]:
    """Return a serialized PoseStamped's frame id and its seven numbers (:data:`POSE`)."""
    try:
        if raw[:2] == CDR_LE:
            frame_id, at = string_at(raw, FRAME_ID_AT)
            return frame_id, POSE.unpack_from(raw, align(at, 8))
        msg = deserialize_message(raw, PoseStamped)
    except MALFORMED as error:
        raise RequestError(f'not a serialized PoseStamped ({error})') from None
    p, o = msg.pose.position, msg.pose.orientation
    return msg.header.frame_id, (p.x, p.y, p.z, o.x, o.y, o.z, o.w)

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""What the readers and writers of serialized messages share: little-endian CDR's layout."""

import struct

CDR_LE = b'\x00\x01'        # the encapsulation of plain little-endian CDR
UINT32 = struct.Struct('<I')
HEADER = struct.Struct('<iII')      # header.stamp.sec, .nanosec, frame_id's length
FRAME_ID_AT = 12    # header.frame_id's length, in a message that starts with its header
POSE_NUMBERS = 7    # a pose's position x, y, z and orientation x, y, z, w (float64 each)
# What reading a malformed message raises: struct's (too short), bad UTF-8's (a ValueError)
# and rclpy's deserializer's.
MALFORMED = (struct.error, ValueError, RuntimeError)


def align(offset: int, size: int) -> int:
    """Return ``offset`` aligned to ``size``, counted from the end of the encapsulation header."""
    return offset + (-(offset - 4) % size)


def string_at(raw: bytes, at: int) -> tuple[str, int]:
    """
    Return the string whose length is at ``at`` and the offset past it.

    Read as rclpy reads one: up to its first NUL, or all of it where none ends it.
    """
    length, = UINT32.unpack_from(raw, at)
    if at + 4 + length > len(raw):
        raise struct.error(f'a string of {length} bytes at {at}')
    return raw[at + 4:at + 4 + length].split(b'\x00', 1)[0].decode(), at + 4 + length

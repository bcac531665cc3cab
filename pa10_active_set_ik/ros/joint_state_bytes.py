# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Measured JointStates read straight from their serialized bytes, in the control loop's period.

rclpy's conversion of a JointState into a Python message costs several times what reading the
fields the loop needs from little-endian CDR costs (which every ROS 2 middleware sends here);
other encodings go through rclpy (doc/design.md, "The control loop takes its own inputs").
"""

import struct
from typing import NamedTuple

from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from .cdr import align, CDR_LE, HEADER, MALFORMED, string_at, UINT32
from ..exceptions import RequestError

# names, positions, velocities (as sent, empty if none), header stamp (s)
Fields = tuple[tuple[str, ...], tuple[float, ...], tuple[float, ...], float]


class _Arrays(NamedTuple):
    """Where a JointState's positions and velocities are: both counts and arrays in one unpack."""

    at: int                 # the offset past the names
    positions: int          # how many
    velocities: int
    layout: struct.Struct   # from ``at``: positions' count, positions, velocities' count, ...

    @classmethod
    def read(cls, raw: bytes, at: int) -> '_Arrays':
        """
        Find the arrays of ``raw`` from ``at``.

        Alignment counts from the end of the 4-byte encapsulation header; a sequence of
        doubles is aligned to 8 only when it has an element.
        """
        start, layout, counts = at, '<', []
        for _ in range(2):                        # position, velocity; effort is not read
            pad = align(at, 4) - at
            count, = UINT32.unpack_from(raw, at + pad)
            at += pad + 4
            layout += f'{pad}xI'
            if count:
                layout += f'{align(at, 8) - at}x'
                at = align(at, 8)
            layout += f'{count}d'
            at += 8 * count
            counts.append(count)
        return cls(start, *counts, struct.Struct(layout))

    def values(self, raw: bytes) -> tuple[tuple[float, ...], tuple[float, ...]] | None:
        """Return the positions and velocities, None if ``raw`` has others than these."""
        try:
            values = self.layout.unpack_from(raw, self.at)
        except struct.error:
            return None
        n = self.positions
        if values[0] != n or values[n + 1] != self.velocities:
            return None
        return values[1:n + 1], values[n + 2:]


class JointStateReader:
    """
    Reads serialized JointStates; keeps the last one's layout, which a robot sends every time.

    One thread's: the control loop's.
    """

    def __init__(self):
        self._names_bytes = b''
        self._names: tuple[str, ...] = ()
        self._arrays: _Arrays | None = None

    def read(self, raw: bytes) -> Fields:
        """Return a serialized JointState's fields; RequestError if it is not one."""
        try:
            return self.read_cdr(raw) if raw[:2] == CDR_LE else read_deserialized(raw)
        except MALFORMED as error:
            raise RequestError(f'not a serialized JointState ({error})') from None

    def read_cdr(self, raw: bytes) -> Fields:
        """Return the fields of a JointState in little-endian CDR (alignment: _Arrays.read)."""
        sec, nanosec, length = HEADER.unpack_from(raw, 4)
        start = align(16 + length, 4)            # past header.frame_id
        if self._names_bytes and raw.startswith(self._names_bytes, start):
            names, at = self._names, start + len(self._names_bytes)
        else:
            names, at = _read_names(raw, start)
            self._names_bytes, self._names = raw[start:at], names
        arrays = self._arrays
        values = None if arrays is None or arrays.at != at else arrays.values(raw)
        if values is None:
            arrays = self._arrays = _Arrays.read(raw, at)
            values = arrays.values(raw)
            if values is None:
                raise struct.error('the arrays end beyond the message')
        return names, values[0], values[1], _seconds(sec, nanosec)


def read_deserialized(raw: bytes) -> Fields:
    """Return the fields of a serialized JointState by rclpy's deserialization."""
    msg = deserialize_message(raw, JointState)
    stamp = msg.header.stamp
    return (tuple(msg.name), tuple(msg.position), tuple(msg.velocity),
            _seconds(stamp.sec, stamp.nanosec))


def _read_names(raw: bytes, at: int) -> tuple[tuple[str, ...], int]:
    """Return the sequence of strings at ``at`` and the offset past it."""
    count, = UINT32.unpack_from(raw, at)
    at += 4
    names = []
    for _ in range(count):
        name, at = string_at(raw, align(at, 4))
        names.append(name)
    return tuple(names), at


def _seconds(sec: int, nanosec: int) -> float:
    return sec + 1e-9 * nanosec

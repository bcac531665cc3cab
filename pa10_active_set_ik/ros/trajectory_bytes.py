# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
joint_trajectory written straight to its serialized bytes, without a Python object per point.

A solved path of 100,000 periods as a JointTrajectory message is 100,000 Python points to build,
convert and free while the control loop waits for the interpreter (doc/design.md, "Long paths
arrive and leave as bytes"); as little-endian CDR it is a few array copies.
"""

import struct

import numpy as np
from numpy.typing import NDArray

from .cdr import align, CDR_LE, UINT32
from ..ik.results import TrackResult

_STAMP = struct.Struct('<iI')


def joint_trajectory_bytes(plan: TrackResult, names: list[str], period: float,
                           stamp: tuple[int, int], frame_id: str = '') -> bytes:
    """
    Return a solved path as a serialized trajectory_msgs/JointTrajectory, stamped ``stamp``.

    Point k ends period k + 1: positions q, velocities that period's dq / dt, accelerations
    the change from the previous point's velocity, no efforts. ``stamp``: (sec, nanosec).
    """
    head = bytearray(CDR_LE + b'\x00\x00') + _STAMP.pack(*stamp)
    _append_string(head, frame_id)
    _append_count(head, len(names))
    for name in names:
        _append_string(head, name)
    _append_count(head, len(plan.q))
    return bytes(head) + _points(plan, period, pad=(len(head) - 4) % 8 == 0)


def _append_count(data: bytearray, count: int) -> None:
    data += bytes(align(len(data), 4) - len(data)) + UINT32.pack(count)


def _append_string(data: bytearray, text: str) -> None:
    encoded = text.encode() + b'\x00'
    _append_count(data, len(encoded))
    data += encoded


def _points(plan: TrackResult, period: float, pad: bool) -> bytes:
    """
    Return the points, the first starting 8-byte aligned if ``pad`` (else 4 past it).

    Every point but the first starts 4 past an 8-byte boundary (a point is a whole number of
    8-byte words and 4 bytes), so that all of them but the first share one layout.
    """
    count, n = plan.q.shape
    if count == 0:
        return b''
    nanoseconds = np.arange(1, count + 1, dtype=np.int64) * round(period * 1e9)
    columns = {'positions': plan.q, 'velocities': plan.velocity,
               'accelerations': plan.acceleration, 'sec': nanoseconds // 10**9,
               'nanosec': nanoseconds % 10**9}
    return (_filled(_layout(n, pad), columns, slice(0, 1)).tobytes()
            + _filled(_layout(n, False), columns, slice(1, None)).tobytes())


def _layout(n: int, pad: bool) -> np.dtype:
    """Return one point's layout: three arrays of ``n`` doubles, no efforts, time_from_start."""
    first = 8 if pad else 4                 # the positions' doubles, past their count
    array = 8 + 8 * n                       # count, 4 bytes to the boundary, the doubles
    fields = [('positions_count', '<u4', 0), ('positions', ('<f8', n), first),
              ('velocities_count', '<u4', first + 8 * n),
              ('velocities', ('<f8', n), first + 8 * n + 8),
              ('accelerations_count', '<u4', first + 8 * n + array),
              ('accelerations', ('<f8', n), first + 8 * n + array + 8),
              ('effort_count', '<u4', first + 8 * n + 2 * array),
              ('sec', '<i4', first + 8 * n + 2 * array + 4),
              ('nanosec', '<u4', first + 8 * n + 2 * array + 8)]
    return np.dtype({'names': [f[0] for f in fields], 'formats': [f[1] for f in fields],
                     'offsets': [f[2] for f in fields],
                     'itemsize': first + 8 * n + 2 * array + 12})


def _filled(layout: np.dtype, columns: dict, rows: slice) -> NDArray:
    """Return ``rows`` of ``columns`` as points of ``layout``, each array after its count."""
    points = np.zeros(len(columns['sec'][rows]), layout)
    for name, column in columns.items():
        points[name] = column[rows]
        if column.ndim == 2:
            points[f'{name}_count'] = column.shape[1]
    return points

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Path goals without ROS: the timing of a nav_msgs/Path and its resampling to the control period.

A ``nav_msgs/Path`` is timed by its stamps; the control loop takes one target per control
period (the paper's outer loop), so the path is resampled at the control period: positions
linearly, orientations along the geodesic between neighbouring poses.
"""

import numpy as np

from ..exceptions import RequestError
from ..ik.rotations import exp_rotations, log_rotations
from ..ik.target import bounded, MAX_COORDINATE


MAX_PATH_SAMPLES = 100_000   # control periods of one path (1000 s at 100 Hz)
MAX_STAMP = 1e10             # s; a builtin_interfaces/Time is at most 2^31 s + 2^32 ns


def path_times(stamps, default_period: float) -> np.ndarray:
    """
    Seconds of each pose from the first, from header stamps in seconds.

    Stamps must be non-decreasing. When they are all equal (typically all zero: an untimed
    path) the poses are spaced evenly by ``default_period``.
    """
    stamps = np.asarray(stamps, dtype=float)
    if not bounded(stamps, MAX_STAMP):
        raise RequestError(f'path stamps must be finite seconds within +-{MAX_STAMP:g}')
    if np.all(stamps == stamps[0]):
        return default_period * np.arange(len(stamps), dtype=float)
    steps = np.diff(stamps)
    if np.any(steps < 0):
        i = int(np.flatnonzero(steps < 0)[0]) + 1
        raise RequestError(f'path stamps must not decrease: pose {i} is {-steps[i - 1]:.6f} s '
                           f'before pose {i - 1}')
    return stamps - stamps[0]


def resample(times, positions, rotations, dt: float):
    """
    Targets at t = 0, dt, 2 dt, ..., the last one at the last pose's time.

    ``rotations`` (N, 3, 3) or None; returns (positions (K, 3), rotations (K, 3, 3) or None).
    """
    times = np.asarray(times, dtype=float)
    positions = np.asarray(positions, dtype=float)
    if not bounded(positions.ravel(), MAX_COORDINATE):
        raise RequestError(f'path positions must be finite and within +-{MAX_COORDINATE:g} m')
    # Compared before the periods are counted, which would overflow for absurd times.
    count = int(np.ceil(times[-1] / dt - 1e-9)) + 1 if times[-1] <= MAX_PATH_SAMPLES * dt \
        else MAX_PATH_SAMPLES + 1
    if count > MAX_PATH_SAMPLES:
        raise RequestError(f'path lasts {times[-1]:.1f} s, more than {MAX_PATH_SAMPLES} control '
                           f'periods; at most {MAX_PATH_SAMPLES} are accepted')
    t = np.minimum(dt * np.arange(count), times[-1])
    sampled = np.column_stack([np.interp(t, times, positions[:, k]) for k in range(3)])
    if rotations is None:
        return sampled, None
    # Segment of each sample: times[i] <= t < times[i + 1] (the last pose for t = end).
    index = np.clip(np.searchsorted(times, t, side='right') - 1, 0, len(times) - 1)
    span = times[np.minimum(index + 1, len(times) - 1)] - times[index]
    fraction = np.divide(t - times[index], span, out=np.zeros_like(t), where=span > 0)
    # One logarithm per segment a sample falls in (the last pose's is zero: its own), one
    # batched exponential per sample: a path of many more poses than periods has few such.
    segments, of_sample = np.unique(index, return_inverse=True)
    following = np.minimum(segments + 1, len(rotations) - 1)
    steps = log_rotations(rotations[segments].transpose(0, 2, 1) @ rotations[following])
    return sampled, rotations[index] @ exp_rotations(fraction[:, None] * steps[of_sample])

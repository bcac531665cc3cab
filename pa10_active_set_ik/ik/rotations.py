# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""Quaternions (x, y, z, w), as geometry_msgs orders them, rotation matrices, rotation vectors."""

import numpy as np
from numpy.typing import ArrayLike, NDArray
import pinocchio as pin

from .target import as_floats
from ..exceptions import RequestError


NORM_FLOOR = 1e-6       # a quaternion shorter than this has no direction to normalise
# rad: past this angle the skew part of a rotation fixes its axis too coarsely for
# log_rotations, which hands the matrix to pin.log3.
NEAR_HALF_TURN = 3.0


def quaternion_to_rotation(xyzw: ArrayLike) -> NDArray[np.float64]:
    """
    Return the rotation matrix of a quaternion, normalised.

    Parameters
    ----------
    xyzw
        The quaternion (x, y, z, w), in geometry_msgs' order.

    Returns
    -------
    NDArray[np.float64]
        The rotation matrix (3, 3).

    Raises
    ------
    RequestError
        Not 4 finite values, or a norm too small to normalise.

    """
    values = as_floats('quaternion', xyzw)
    if values.shape != (4,):
        raise RequestError(f'quaternion must be 4 finite values, got {values}')
    unit, bad = _unit_quaternions(values[None])
    if bad:
        raise RequestError(f'quaternion must {bad[0][1]}, got {values}{bad[0][2]}')
    x, y, z, w = unit[0]
    return pin.Quaternion(w, x, y, z).toRotationMatrix()


def quaternions_to_rotations(xyzw: ArrayLike) -> NDArray[np.float64]:
    """
    Return the rotation matrices (N, 3, 3) of quaternions (N, 4), each normalised.

    The same rotations as :func:`quaternion_to_rotation` one at a time, for a whole path at
    once; a bad quaternion is refused by its index.
    """
    values = as_floats('quaternions', xyzw).reshape(-1, 4)
    unit, bad = _unit_quaternions(values)
    if bad:
        i, reason, detail = bad[0]
        raise RequestError(f'pose {i}: quaternion must {reason}, got {values[i]}{detail}')
    x, y, z, w = unit.T
    return np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
                     2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
                     2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
                    axis=1).reshape(-1, 3, 3)


def _unit_quaternions(values: NDArray[np.float64]) -> tuple[NDArray[np.float64], list]:
    """Normalise (N, 4) quaternions; also return (index, reason, detail) of the bad ones."""
    finite = np.all(np.isfinite(values), axis=1)
    safe = np.where(finite[:, None], values, 0.0)
    # Scaled by its largest component first: the norm of a finite quaternion can overflow.
    largest = np.max(np.abs(safe), axis=1)
    scaled = safe / np.where(largest > 0, largest, 1.0)[:, None]
    length = np.linalg.norm(scaled, axis=1)
    norm = length * largest
    bad = [(int(i), 'be 4 finite values', '') for i in np.flatnonzero(~finite)]
    bad += [(int(i), 'have a non-zero norm', f' (norm {norm[i]:.3g})')
            for i in np.flatnonzero(finite & (norm < NORM_FLOOR))]
    return scaled / np.where(length > 0, length, 1.0)[:, None], sorted(bad)


def rotation_to_quaternion(rotation: ArrayLike) -> NDArray[np.float64]:
    """
    Return the unit quaternion (x, y, z, w) of a rotation matrix (3, 3), not checked.

    The caller checks the matrix (a target orientation is, on intake).
    """
    return pin.Quaternion(as_floats('rotation', rotation)).coeffs().copy()


def exp_rotations(vectors: ArrayLike) -> NDArray[np.float64]:
    """
    Return the rotation matrices (K, 3, 3) of rotation vectors (K, 3): pin.exp3 for many at once.

    Rodrigues' formula with its coefficients written as sinc, sin(t)/t = sinc(t/pi) and
    (1 - cos t)/t^2 = sinc(t/(2 pi))^2 / 2, which stay exact at and near t = 0.
    """
    w = np.asarray(vectors, dtype=float)
    angle = np.linalg.norm(w, axis=1)
    cross = np.zeros((len(w), 3, 3))
    cross[:, 0, 1], cross[:, 0, 2], cross[:, 1, 2] = -w[:, 2], w[:, 1], -w[:, 0]
    cross -= cross.transpose(0, 2, 1)
    first = np.sinc(angle / np.pi)[:, None, None]
    second = (0.5 * np.sinc(angle / (2.0 * np.pi)) ** 2)[:, None, None]
    return np.eye(3) + first * cross + second * (cross @ cross)


def log_rotations(matrices: ArrayLike) -> NDArray[np.float64]:
    """
    Return the rotation vectors (K, 3) of rotation matrices (K, 3, 3): pin.log3 for many at once.

    The angle atan2(|v| / 2, (tr R - 1) / 2), v the skew part's vector (no clipping of a trace
    rounded past its range), and the vector v / (2 sinc(angle / pi)), which is v / 2 at 0.
    Past NEAR_HALF_TURN, pin.log3 one matrix at a time.
    """
    r = np.asarray(matrices, dtype=float)
    v = np.stack((r[:, 2, 1] - r[:, 1, 2], r[:, 0, 2] - r[:, 2, 0], r[:, 1, 0] - r[:, 0, 1]),
                 axis=1)
    angle = np.arctan2(0.5 * np.linalg.norm(v, axis=1),
                       0.5 * (np.trace(r, axis1=1, axis2=2) - 1.0))
    vectors = (0.5 / np.sinc(angle / np.pi))[:, None] * v
    for k in np.flatnonzero(angle > NEAR_HALF_TURN).tolist():
        vectors[k] = pin.log3(r[k])
    return vectors

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""Quaternions (x, y, z, w), as geometry_msgs orders them, rotation matrices, rotation vectors."""

import numpy as np
from numpy.typing import ArrayLike, NDArray
import pinocchio as pin

from ..exceptions import RequestError


def quaternion_to_rotation(xyzw: ArrayLike) -> NDArray[np.float64]:
    """Return the rotation matrix of a quaternion (x, y, z, w), as in geometry_msgs, normalised."""
    values = np.asarray(xyzw, dtype=float)
    if values.shape != (4,) or not np.all(np.isfinite(values)):
        raise RequestError(f'quaternion must be 4 finite values, got {values}')
    # Scaled by its largest component first: the norm of a finite quaternion can overflow.
    largest = np.max(np.abs(values))
    scaled = values / largest if largest > 0 else values
    norm = np.linalg.norm(scaled) * largest
    if norm < 1e-6:
        raise RequestError(f'quaternion must have a non-zero norm, got {values} '
                           f'(norm {norm:.3g})')
    x, y, z, w = scaled / np.linalg.norm(scaled)
    return pin.Quaternion(w, x, y, z).toRotationMatrix()


def rotation_to_quaternion(rotation: ArrayLike) -> NDArray[np.float64]:
    """Return the quaternion (x, y, z, w) of a rotation matrix."""
    return pin.Quaternion(np.asarray(rotation, dtype=float)).coeffs().copy()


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

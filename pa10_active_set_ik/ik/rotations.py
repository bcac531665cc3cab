# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""Quaternions (x, y, z, w), as geometry_msgs orders them, and rotation matrices."""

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

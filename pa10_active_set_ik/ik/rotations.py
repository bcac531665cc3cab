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
    norm = np.linalg.norm(values) if values.shape == (4,) else np.nan
    if not np.isfinite(norm) or norm < 1e-6:
        raise RequestError(f'quaternion must be 4 finite values with a non-zero norm, '
                           f'got {values}')
    x, y, z, w = values / norm
    return pin.Quaternion(w, x, y, z).toRotationMatrix()


def rotation_to_quaternion(rotation: ArrayLike) -> NDArray[np.float64]:
    """Return the quaternion (x, y, z, w) of a rotation matrix."""
    return pin.Quaternion(np.asarray(rotation, dtype=float)).coeffs().copy()

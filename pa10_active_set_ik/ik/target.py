# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
r"""
A checked target and its cost J (Eq. 1, with an optional orientation term beyond the paper).

    J(theta) = 1/2 ||p(theta) - p_d||^2 + 1/2 w ||log(R(theta) R_d^T)||^2
"""

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
import pinocchio as pin

from .settings import DEFAULT_ORIENTATION_WEIGHT, SolverSettings
from ..exceptions import RequestError

Array = NDArray[np.float64]
Evaluation = tuple[float, bool, Array, Array | None]
_EYE3 = np.eye(3)
_ROTATION_TOLERANCE = 1e-6 + 1e-5 * _EYE3   # np.allclose(R R^T, I, atol=1e-6), elementwise
SETTLED_FRACTION = 0.01     # of the tolerances: where a continuous period has nothing to gain


class Target:
    """A target pose with its tolerances: the cost, errors and convergence at a tip pose."""

    def __init__(self, position: Array, rotation: Array | None, settings: SolverSettings):
        """Take a position (3,) and a rotation or None, both checked; see orientation_weight."""
        self.position = position
        self.rotation = rotation
        self.weight = settings.orientation_weight or (
            0.0 if rotation is None else DEFAULT_ORIENTATION_WEIGHT)
        self._half_weight = 0.5 * self.weight
        # The rotation error's product runs every evaluation: a C-ordered transpose, once.
        self._rotation_t = None if rotation is None else np.ascontiguousarray(rotation.T)
        self._position_tolerance = settings.position_tolerance ** 2
        self._orientation_tolerance = settings.orientation_tolerance ** 2
        # PeriodStop.CONTINUOUS ends a period below this cost: well inside the tolerances.
        self.settled_cost = 0.5 * SETTLED_FRACTION ** 2 * (
            self._position_tolerance
            + (0.0 if rotation is None else self.weight * self._orientation_tolerance))

    def key(self) -> bytes:
        """Return the target's bytes (position, and rotation when used), to seed restarts."""
        rotation = b'' if self.rotation is None else self.rotation.tobytes()
        return self.position.tobytes() + rotation

    def evaluate(self, position: Array, rotation: Array) -> Evaluation:
        """
        Return the cost J, whether the tolerances are met, p - p_d and log(R R_d^T) (or None).

        ``position`` and ``rotation`` are the tip's (views are fine: nothing keeps them).
        """
        position_error = position - self.position
        squared = position_error.dot(position_error)
        cost = 0.5 * squared
        if self._rotation_t is None:
            return cost, squared <= self._position_tolerance, position_error, None
        rotation_error = pin.log3(rotation.dot(self._rotation_t))
        rotation_squared = rotation_error.dot(rotation_error)
        cost += self._half_weight * rotation_squared
        reached = (squared <= self._position_tolerance
                   and rotation_squared <= self._orientation_tolerance)
        return cost, reached, position_error, rotation_error

    def cost(self, position_error: float, orientation_error: float) -> float:
        """Return twice the cost J of a pose with these error norms."""
        return position_error ** 2 + self.weight * orientation_error ** 2


def checked_request(settings: SolverSettings, position: ArrayLike, rotation: ArrayLike | None,
                    name: str, q: ArrayLike, n: int) -> tuple[Target, Array]:
    """
    Return the checked target and configuration ``q`` (called ``name``) of one request.

    Raises RequestError for wrong shapes, non-finite numbers or a target orientation that
    is not a rotation matrix.
    """
    position = np.asarray(position, dtype=float)
    if position.shape != (3,):
        raise RequestError(f'target position must have 3 values, got shape {position.shape}')
    require_finite('target position', position)
    if rotation is None:
        matrix = None
    else:
        matrix = np.asarray(rotation, dtype=float)
        # All 9 entries of R R^T within the tolerance of I; nan or inf fail this test too.
        if matrix.shape != (3, 3) or np.count_nonzero(
                abs(matrix.dot(matrix.T) - _EYE3) <= _ROTATION_TOLERANCE) != 9:
            if matrix.shape != (3, 3) or not np.isfinite(matrix).all():
                raise RequestError(f'target orientation must be a finite 3x3 rotation matrix, '
                                   f'got shape {matrix.shape}')
            raise RequestError('target orientation is not a rotation matrix')
    configuration = np.asarray(q, dtype=float)
    if configuration.shape != (n,):
        raise RequestError(f'{name} must have {n} values, got shape {configuration.shape}')
    require_finite(name, configuration)
    return Target(position, matrix, settings), configuration


def require_finite(name: str, values: Array) -> None:
    """Raise RequestError unless every value is finite."""
    if not finite(values):
        raise RequestError(f'{name} must be finite, got {values.tolist()}')


def finite(values: Array) -> bool:
    """Return whether no value of a float vector is infinite or NaN (on every request)."""
    # v.v is finite only if every v_i is (and cheaper than isfinite().all()); it also
    # overflows for entries beyond 1e154, so the exact test decides whenever it is not.
    return math.isfinite(values.dot(values)) or bool(np.isfinite(values).all())

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
A checked target and its cost J(theta) = 1/2 ||p - p_d||^2 + 1/2 w ||log(R R_d^T)||^2 (Eq. 1).

What a request may be: doc/design.md, "What a request may be".
"""

import sys

import numpy as np
from numpy.typing import ArrayLike
import pinocchio as pin

from .numerics import Array
from .settings import DEFAULT_ORIENTATION_WEIGHT, SolverSettings
from ..exceptions import RequestError

Evaluation = tuple[float, bool, Array, Array | None]
_EYE3 = np.eye(3)
_ROTATION_TOLERANCE = 1e-6 + 1e-5 * _EYE3   # np.allclose(R R^T, I, atol=1e-6), elementwise
_ROTATION_SLACK = 1e-5      # how far past 1 the entries of a rotation within that test can be
# rad, m, rad/s: no joint coordinate or velocity of a request is larger (MAX_COORDINATE m is
# also the farthest any target may be).
MAX_COORDINATE = 1e6
# A vector up to this long is checked on Python floats, which beat numpy's passes over it.
FEW_VALUES = 64
SETTLED_FRACTION = 0.01     # of the tolerances: where a continuous period has nothing to gain


class Target:
    """
    A target pose with its tolerances: the cost, errors and convergence at a tip pose.

    Parameters
    ----------
    position
        The checked target position (3,), m.
    rotation
        The checked target rotation (3, 3), or None.
    settings
        The tolerances and ``orientation_weight``.

    """

    def __init__(self, position: Array, rotation: Array | None, settings: SolverSettings):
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
        # The squared norms on Python floats, added in order as numpy's dot adds three values,
        # at half its cost: this runs for every trial.
        x, y, z = position_error.tolist()
        squared = x * x + y * y + z * z
        cost = 0.5 * squared
        if self._rotation_t is None:
            return cost, squared <= self._position_tolerance, position_error, None
        rotation_error = pin.log3(rotation.dot(self._rotation_t))
        x, y, z = rotation_error.tolist()
        rotation_squared = x * x + y * y + z * z
        cost += self._half_weight * rotation_squared
        reached = (squared <= self._position_tolerance
                   and rotation_squared <= self._orientation_tolerance)
        return cost, reached, position_error, rotation_error

    def cost(self, position_error: float, orientation_error: float) -> float:
        """Return twice the cost J of a pose with these error norms."""
        return position_error ** 2 + self.weight * orientation_error ** 2


def checked_target(settings: SolverSettings, position: ArrayLike, rotation: ArrayLike | None,
                   reach: float = MAX_COORDINATE) -> Target:
    """
    Return the checked target of one request.

    Parameters
    ----------
    settings
        The solver's settings (tolerances, orientation weight).
    position
        The target position (3,), m.
    rotation
        The target rotation (3, 3), or None.
    reach
        m; the farthest a target may be from the base.

    Returns
    -------
    Target
        The target.

    Raises
    ------
    RequestError
        Wrong shapes, non-finite or absurd numbers, or an orientation that is not a rotation.

    """
    position = as_floats('target position', position)
    if position.shape != (3,):
        raise RequestError(f'target position must have 3 values, got shape {position.shape}')
    check_position(position, reach)
    return Target(position, None if rotation is None else checked_rotation(rotation), settings)


def checked_rotation(rotation: ArrayLike) -> Array:
    """Return ``rotation`` as a float array; RequestError unless it is a rotation matrix."""
    matrix = as_floats('target orientation', rotation)
    # A rotation's entries are within [-1, 1]: checked first, so that R R^T cannot overflow;
    # then all 9 entries of R R^T within the tolerance of I.
    if matrix.shape != (3, 3) or not bounded(matrix.ravel(), 1.0 + _ROTATION_SLACK):
        if matrix.shape != (3, 3) or not np.isfinite(matrix).all():
            raise RequestError(f'target orientation must be a finite 3x3 rotation matrix, '
                               f'got shape {matrix.shape}')
        raise RequestError('target orientation is not a rotation matrix')
    # R R^T = I within the tolerance, and det R = +1: a reflection is no rotation.
    (a, b, c), (d, e, f), (g, h, i) = matrix.tolist()
    if (np.count_nonzero(abs(matrix.dot(matrix.T) - _EYE3) <= _ROTATION_TOLERANCE) != 9
            or not a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g) > 0.0):
        raise RequestError('target orientation is not a rotation matrix')
    return matrix


def checked_configuration(name: str, q: ArrayLike, n: int) -> Array:
    """
    Return the configuration ``q`` of a request as a float array.

    Raises
    ------
    RequestError
        Not ``n`` finite values within +-MAX_COORDINATE; ``name`` ('seed', 'q') says which.

    """
    configuration = as_floats(name, q)
    if configuration.shape != (n,):
        raise RequestError(f'{name} must have {n} values, got shape {configuration.shape}')
    require_bounded(name, configuration)
    return configuration


def check_position(position: Array, reach: float) -> None:
    """Raise RequestError unless ``position`` (3,) is finite and within ``reach`` of the base."""
    x, y, z = position.tolist()
    # Each coordinate first (NaN fails every comparison), so that the norm cannot overflow.
    if not (abs(x) <= reach and abs(y) <= reach and abs(z) <= reach
            and x * x + y * y + z * z <= reach * reach):
        if not finite(position):
            raise RequestError(f'target position must be finite, got {position.tolist()}')
        raise RequestError(f'target position {position.tolist()} is farther than {reach:.4g} m '
                           'from the base frame: beyond any pose this arm can approach')


def as_floats(name: str, values: ArrayLike) -> Array:
    """Return ``values`` as a float array; RequestError if they are no numbers."""
    try:
        return np.asarray(values, dtype=float)
    except (TypeError, ValueError, ArithmeticError):   # a string, a ragged list, a Decimal sNaN
        raise RequestError(f'{name} must be numbers, got {values!r:.100}') from None


def as_float(name: str, value: float) -> float:
    """Return ``value`` as a float; RequestError if it is no number."""
    try:
        return float(value)
    except (TypeError, ValueError, ArithmeticError):
        raise RequestError(f'{name} must be a number, got {value!r:.100}') from None


def require_bounded(name: str, values: Array, bound: float = MAX_COORDINATE) -> None:
    """Raise RequestError unless every value is finite and within +-``bound``."""
    if not bounded(values, bound):
        if not finite(values):
            raise RequestError(f'{name} must be finite, got {values.tolist()}')
        raise RequestError(f'{name} must be within +-{bound:g}, got {values.tolist()}')


def bounded(values: Array, bound: float) -> bool:
    """Return whether every value of a float vector is within [-bound, bound] (NaN is not)."""
    if len(values) > FEW_VALUES:
        return bool(np.all(np.abs(np.asarray(values, dtype=float)) <= bound))
    return all(-bound <= value <= bound for value in values.tolist())


def finite(values: Array) -> bool:
    """Return whether no value of a float vector is infinite or NaN."""
    return bounded(values, sys.float_info.max)

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
One joint-level active-set step: the paper's Kuhn-Tucker cases, Eqs. (3)-(15).

Two-sided bounds instead of the paper's linearisation, and its slips corrected:
doc/design.md, "The paper's per-joint step".
"""

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .bounds import Case
from .numerics import Array, clip


@dataclass(frozen=True)
class JointSteps:
    """
    Solution of the n joint problems with its KKT certificate, one entry per joint.

    Slacks and multipliers belong to the constraints s_i d <= r_i on the step's side
    (s_i = sign(-c_i)), as in Eqs. (6)-(7).
    """

    step: Array
    case: NDArray[np.int8]
    multiplier_position: Array
    multiplier_velocity: Array
    slack_position: Array
    slack_velocity: Array


def joint_steps(c: ArrayLike, q: ArrayLike, position_lower: ArrayLike, position_upper: ArrayLike,
                velocity_lower: ArrayLike, velocity_upper: ArrayLike) -> JointSteps:
    """
    Solve min 1/2 q_i d_i^2 + c_i d_i under both bounds for every joint at once.

    All bounds must contain zero (lower <= 0 <= upper); use +-inf for an absent bound.
    """
    c = np.asarray(c, dtype=float)
    side = np.where(c > 0.0, -1.0, 1.0)                        # E_1i = E_2i = sign(-c_i)
    r_position = np.where(side > 0, position_upper, -np.asarray(position_lower))   # Eq. (18)
    r_velocity = np.where(side > 0, velocity_upper, -np.asarray(velocity_lower))
    free = -c / q                                                                 # Eq. (8)
    position_violated = r_position - side * free < 0.0                            # Eq. (9)
    velocity_violated = r_velocity - side * free < 0.0
    limited = position_violated | velocity_violated
    bound = np.minimum(r_position, r_velocity)     # the bound closest to zero, Eqs. (10)/(12)
    step = np.where(limited, side * bound, free)
    position_active = limited & (r_position <= r_velocity)
    velocity_active = limited & (r_velocity <= r_position)
    push = side * (-c - q * step)                  # E_i (lambda_1 + lambda_2), Eq. (15)
    share = np.where(position_active & velocity_active, 0.5, 1.0)
    case = (velocity_active * Case.VELOCITY + position_active * Case.POSITION).astype(np.int8)
    return JointSteps(
        step=step,
        case=case,
        multiplier_position=np.where(position_active, share * push, 0.0),         # Eq. (13)
        multiplier_velocity=np.where(velocity_active, share * push, 0.0),         # Eq. (11)
        slack_position=np.where(position_active, 0.0, r_position - side * step),
        slack_velocity=np.where(velocity_active, 0.0, r_velocity - side * step))


def clipped_step(c: Array, q: Array | float, lower: Array, upper: Array) -> Array:
    """
    Return the step of :func:`joint_steps` in closed form, for the solver's hot loop.

    The minimiser of a convex 1-D quadratic over the interval [lower, upper] (the
    intersection of both bounds) is its free minimiser -c/q (Eq. 8) clipped to the interval;
    the four cases only tell which end, if any, is active.
    """
    return clip(-c / q, lower, upper)

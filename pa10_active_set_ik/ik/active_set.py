# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
r"""
One joint-level active-set step: the paper's Kuhn-Tucker cases, Eqs. (3)-(15).

For every joint i the paper solves the 1-D quadratic program (3)

    min_d  1/2 q_i d^2 + c_i d,        c_i = dJ/dtheta_i (Eq. 20), q_i > 0,

under one position and one velocity constraint. This module writes both as two-sided bounds
on the step d = dtheta_i:

    position:  theta_min_i - theta_i  <=  d  <=  theta_max_i - theta_i
    velocity:  lo_v_i                 <=  d  <=  hi_v_i      (lo_v_i <= 0 <= hi_v_i)

where the velocity bound is what is left of theta_dot_max_i * dt in the current control period
(the paper compares rad/s with a step in rad, Eq. 17-18; its Delta t is the control period).

Why two-sided instead of the paper's |theta_i| <= theta_max_i with E_1i = sign(theta_i) (Eqs.
16, 19): that linearisation assumes symmetric limits and bounds only the side of zero that
theta_i is on, so a step that crosses zero is not bounded at all. The 1-D problem's minimiser
moves towards -c_i, so only the bound on that side can be active. Taking E_1i = E_2i = s_i =
sign(-c_i) and r_i = the distances to the two bounds on that side turns the paper's cases into
an exact KKT analysis, valid for asymmetric limits:

    FREE      Eq. (8)-(9):   d = -c_i/q_i, both slacks s = r - E d >= 0
    VELOCITY  Eq. (10)-(11): d = r_2i/E_2i, lambda_2 = (-c_i - q_i d)/E_2i >= 0, s_1 >= 0
    POSITION  Eq. (12)-(13): d = r_1i/E_1i, lambda_1 = (-c_i - q_i d)/E_1i >= 0, s_2 >= 0
    BOTH      Eq. (14)-(15): r_1i = r_2i, lambda_1 + lambda_2 = (-c_i - q_i d)/E_i

Corrections of the paper's slips: a multiplier is zero for an *inactive* constraint (Section 2
says active); its pseudo-code swaps Eqs. (10) and (12) between the branches; when both
unconstrained slacks are negative the solution is the bound closest to zero on the step's side
(the signed minimum of Eqs. (10)/(12) picks the looser bound for a negative step), and the
active constraint is then the tighter one alone unless both bounds coincide.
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

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""One solve_ik request and its checked answer, without ROS: what a solver worker computes."""

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .config import NodeConfig, outside_limits
from ..ik.loop import ShouldStop
from ..ik.model import pose_errors
from ..ik.solver import ActiveSetIK

STOPPING = 'the node is stopping'      # why a request or a path is refused or ended

Array = NDArray[np.float64]


@dataclass(frozen=True)
class SolveRequest:
    """A checked solve_ik request, as a worker takes it."""

    position: Array
    rotation: Array | None        # None: position only
    seed: Array
    time_budget: float            # s


@dataclass(frozen=True)
class SolveOutcome:
    """The answer to one solve_ik request, checked by forward kinematics and the limits."""

    success: bool
    message: str
    q: Array
    position_error: float
    orientation_error: float
    iterations: int


def answer(config: NodeConfig, ik: ActiveSetIK, request: SolveRequest,
           should_stop: ShouldStop | None = None) -> SolveOutcome:
    """
    Solve ``request`` with ``ik`` (``config``'s solver) and check the answer.

    Trusts nothing: a success is a solution checked by forward kinematics against the
    tolerances and against the position limits. ``should_stop()`` ends the search early.
    """
    settings = config.settings
    ik.settings = settings
    position, rotation = request.position, request.rotation
    result = ik.solve(position, request.seed, rotation, time_budget=request.time_budget,
                      should_stop=should_stop)
    position_error, orientation_error = pose_errors(ik.model, result.q, position, rotation)
    reached = position_error <= settings.position_tolerance and (
        rotation is None or orientation_error <= settings.orientation_tolerance)
    outside = outside_limits(config.model, result.q)
    success = bool(reached and not outside)
    if success:
        message = f'reached in {result.iterations} iterations'
    elif outside:
        message = f'solution outside the limits: {outside}'
    else:
        message = (f'not reached ({result.status} after {result.iterations} iterations): '
                   f'closest point found is {position_error:.4g} m'
                   + (f', {orientation_error:.4g} rad' if rotation is not None else '')
                   + ' away')
    if result.seed_clamped:
        message += '; the seed was outside the limits and was clamped'
    return SolveOutcome(success, message, result.q, position_error, orientation_error,
                        int(result.iterations))


def failed(request: SolveRequest, message: str) -> SolveOutcome:
    """Return the outcome of a request that could not be solved: its seed, and why."""
    return SolveOutcome(False, message, request.seed, float('nan'), float('nan'), 0)

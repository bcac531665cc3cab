# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The contract between the shared iteration loop (:mod:`.loop`) and a step rule."""

from typing import Protocol

import numpy as np
from numpy.typing import NDArray

# A step shorter than this (2-norm, rad) is a (constrained) stationary point: both rules stop.
MIN_STEP = 1e-14
MIN_STEP_SQUARED = MIN_STEP ** 2
NOTHING: NDArray[np.float64] = np.empty(0)    # a rule's state before its first proposal


class StepRule(Protocol):
    """
    How one loop turns the current iterate into a trial configuration within its bounds.

    The loop calls :meth:`propose` once per iteration (:meth:`refine` once the target is met,
    see :func:`.loop.iterate`), :meth:`retry` after each trial that would raise the cost, and
    :meth:`accepted` when it takes a trial.
    """

    held: NDArray[np.int8] | None
    """The bounds (Side per joint) held at the last accepted step, or None if none were."""

    def propose(self, q: NDArray[np.float64], jacobian: NDArray[np.float64], cost: float,
                position_error: NDArray[np.float64],
                rotation_error: NDArray[np.float64] | None) -> NDArray[np.float64] | None:
        """Return the trial q + d, d within the bounds, or None at a stationary point."""
        ...

    def refine(self, q: NDArray[np.float64], jacobian: NDArray[np.float64], cost: float,
               position_error: NDArray[np.float64],
               rotation_error: NDArray[np.float64] | None) -> NDArray[np.float64] | None:
        """Return a trial from a converged ``q`` towards the posture, or None if none is left."""
        ...

    def retry(self) -> NDArray[np.float64] | None:
        """Return a safer trial after a cost rise, or None to give up."""
        ...

    def accepted(self) -> None:
        """Record that the loop took the last trial."""
        ...

    def cases(self, q: NDArray[np.float64]) -> NDArray[np.int8]:
        """Return the Case of each joint at the last step proposed from ``q``."""
        ...

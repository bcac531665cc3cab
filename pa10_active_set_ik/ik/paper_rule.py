# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The paper's step rule: per-joint KKT steps (Eqs. 8-15) along -c, backtracked on eta (Eq. 4).

With a posture, a step from a converged point also carries the null-space posture step
(doc/design.md, "The posture").
"""

import numpy as np
from numpy.typing import NDArray

from .active_set import clipped_step, joint_steps
from .bounds import StepBounds
from .numerics import Array
from .posture import Posture, PostureStage, PostureSteps
from .rule import MIN_STEP_SQUARED, NOTHING
from .settings import SolverSettings
from ..exceptions import ConfigError

MIN_ETA = 1e-10     # backtracking stops here: no descent along this step


class PaperRule(PostureSteps):
    """
    The paper's per-joint step rule (:class:`.rule.StepRule`).

    Parameters
    ----------
    settings
        ``q_gain`` and ``learning_rate``.
    weight
        The target's orientation weight w.
    n
        The number of joints.
    bounds
        The loop's step bounds.
    posture
        The posture objective of :meth:`refine`, or None.

    Raises
    ------
    ConfigError
        A ``q_gain`` of neither one value nor n.

    """

    # Per-joint steps: no working set to carry into the next period.
    held: NDArray[np.int8] | None = None

    def __init__(self, settings: SolverSettings, weight: float, n: int, bounds: StepBounds,
                 posture: Posture | None = None):
        self.gain = np.asarray(settings.q_gain, dtype=float)
        if self.gain.ndim and self.gain.shape != (n,):
            raise ConfigError(f'q_gain must be one value or {n}, got {self.gain.shape[0]}')
        self.learning_rate = settings.learning_rate
        self.weight = weight
        self.bounds = bounds
        # The last proposal: c, its per-joint steps dtheta, and where it was proposed from.
        self.gradient = self.direction = self.q = NOTHING
        self.eta = self.learning_rate
        self._posture = None if posture is None else PostureStage(posture)
        self._primary: Array | None = None    # the trial under a posture trial
        self._posture_part = False
        self._refining = False

    def propose(self, q: Array, jacobian: Array, cost: float, position_error: Array,
                rotation_error: Array | None) -> Array | None:
        gradient = jacobian[:3].T @ position_error                                 # Eq. (20)
        if rotation_error is not None:
            gradient += self.weight * (jacobian[3:].T @ rotation_error)
        self.gradient = gradient
        self.direction = clipped_step(gradient, self.gain, *self.bounds.step(q))   # Eqs. 8-15
        self.q, self.eta = q, self.learning_rate
        return (None if self.direction.dot(self.direction) < MIN_STEP_SQUARED
                else self.bounds.clamp(q + self.eta * self.direction))             # Eq. (4)

    def refine(self, q: Array, jacobian: Array, cost: float, position_error: Array,
               rotation_error: Array | None) -> Array | None:
        """Return the paper's step plus the posture step from a converged q, or None."""
        if self._posture is None:
            return None
        trial = self.propose(q, jacobian, cost, position_error, rotation_error)
        self._refining = True
        return self._with_posture(jacobian, rotation_error, trial)

    def retry(self) -> Array | None:
        posture, trial = self._posture_retry()
        if posture:
            return trial
        self.eta *= 0.5
        if self.eta < MIN_ETA:
            return None
        return self.bounds.clamp(self.q + self.eta * self.direction)

    def accepted(self) -> None:
        self._posture_accepted()

    def _with_posture(self, jacobian: Array, rotation_error: Array | None,
                      trial: Array | None) -> Array | None:
        """Return ``trial`` (None: from q) moved by the posture step, or ``trial`` without one."""
        assert self._posture is not None
        q = self.q
        task = jacobian[:3] if rotation_error is None else jacobian
        held = self.direction != -self.gradient / self.gain        # clipped by a bound
        moved = self._posture.propose(task, q, q if trial is None else trial, held,
                                      *self.bounds.box(q))
        self._primary, self._posture_part = trial, moved is not None
        if moved is not None:
            return moved
        # At a converged point, the primary step alone only if it does not undo the posture.
        return self._posture.closer(trial)

    def cases(self, q: Array) -> NDArray[np.int8]:
        position, velocity = self.bounds.at(q)
        return self.bounds.labelled(
            joint_steps(self.gradient, self.gain, *position, *velocity).case,
            np.where(self.gradient > 0.0, -1, 1).astype(np.int8))      # the side -c points to

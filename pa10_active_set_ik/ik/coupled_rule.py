# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The step rule of ``method='coupled'``: Levenberg-Marquardt damping around the exact step."""

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from .bounds import StepBounds
from .box_qp import CoupledStepSolver, LOWER, step_solver, UPPER
from .numerics import Array, clip, concatenate, solve
from .posture import Posture, PostureStage, PostureSteps
from .rule import MIN_STEP_SQUARED, NOTHING


class CoupledRule(PostureSteps):
    """
    The step rule of ``method='coupled'`` (:class:`.rule.StepRule`): damped exact steps.

    Each iteration solves the coupled step of :mod:`.box_qp` with damping
    mu = mu_k + CHAN_FACTOR * cost (POSITION_CHAN_FACTOR for a position target); a cost rise
    multiplies mu_k by DAMPING_UP and re-solves, an accepted step divides it by DAMPING_DOWN
    and warm-starts the next solve from its held bounds (doc/design.md, "The coupled step").
    With ``task_error``, a free step on the floor of a valley gets its second-order
    (geodesic) correction (doc/design.md, "Restarts, plateau stop and damping on several
    arms").

    Parameters
    ----------
    orientation_weight
        The target's orientation weight w (0: a position target).
    n
        The number of joints.
    bounds
        The loop's step bounds.
    held
        The held bounds of the previous control period's last step, or None.
    posture
        The posture objective of :meth:`refine`, or None.
    task_error
        The task error e(q) (position error, then rotation error with an orientation) at a
        configuration inside the bounds, for the curvature correction; None: none.

    """

    INITIAL_DAMPING = 1e-3
    MIN_DAMPING = 1e-12
    MAX_DAMPING = 1e3          # past this the rule gives up: the loop reports a stall
    CHAN_FACTOR = 0.1
    POSITION_CHAN_FACTOR = 0.2
    DAMPING_UP = 10.0
    DAMPING_DOWN = 3.0
    HELD_CROSSINGS = 2         # fast path 2 only when the free step crosses at most this many
    # The curvature correction: on a valley floor (the cost under VALLEY_DEPTH of the loop's
    # first, the last step gaining under VALLEY_PROGRESS of it), the free step d gets a / 2,
    # a from the second derivative of e along d, by a difference over CURVATURE_PROBE d, if
    # |a| <= CURVATURE_RATIO |d|.
    VALLEY_DEPTH = 1e-3
    VALLEY_PROGRESS = 0.5
    CURVATURE_PROBE = 0.1
    CURVATURE_RATIO = 0.75

    def __init__(self, orientation_weight: float, n: int, bounds: StepBounds,
                 held: NDArray[np.int8] | None = None, posture: Posture | None = None,
                 task_error: Callable[[Array], Array] | None = None):
        self._position = step_solver(0.0)
        self._pose = step_solver(orientation_weight) if orientation_weight else self._position
        self._n = n
        self._bounds = bounds
        self.damping = self.INITIAL_DAMPING
        self.held = held                # the held bounds of the last accepted step; None: none
        self._trial_held: NDArray[np.int8] | None = None    # those of the last trial's step
        # The problem of the current iteration, set by propose().
        self._solver: CoupledStepSolver = self._position
        self._jacobian = self._error = self._q = NOTHING
        self._cost_damping = 0.0
        self._posture = None if posture is None else PostureStage(posture)
        # The primary trial under a posture trial (None: a stationary point), if it has one.
        self._primary: Array | None = None
        self._posture_part = False
        self._refining = False
        self._task_error = task_error
        self._first_cost = self._last_cost = -1.0      # the costs of the first and last problem
        self._on_floor = False

    def propose(self, q: Array, jacobian: Array, cost: float, position_error: Array,
                rotation_error: Array | None) -> Array | None:
        """Return q + d for the coupled step d within the bounds, or None if d < MIN_STEP."""
        self._problem(q, jacobian, cost, position_error, rotation_error)
        return self._trial()

    def refine(self, q: Array, jacobian: Array, cost: float, position_error: Array,
               rotation_error: Array | None) -> Array | None:
        """Return the coupled step plus the posture step from a converged q, or None."""
        if self._posture is None:
            return None
        self._problem(q, jacobian, cost, position_error, rotation_error)
        self._refining = True
        return self._with_posture(self._trial())

    def _problem(self, q: Array, jacobian: Array, cost: float, position_error: Array,
                 rotation_error: Array | None) -> None:
        """Set the step problem of one iteration at q."""
        if rotation_error is None:
            self._solver, self._jacobian = self._position, jacobian[:3]
            self._error, factor = position_error, self.POSITION_CHAN_FACTOR
        else:
            self._solver, self._jacobian = self._pose, jacobian
            self._error = concatenate((position_error, rotation_error))
            factor = self.CHAN_FACTOR
        self._q, self._cost_damping = q, factor * cost
        if self._task_error is not None:
            if self._first_cost < 0.0:
                self._first_cost = cost
            self._on_floor = (cost < self.VALLEY_DEPTH * self._first_cost
                              and cost > self.VALLEY_PROGRESS * self._last_cost)
            self._last_cost = cost

    def retry(self) -> Array | None:
        """Return the trial re-solved with more damping after a cost rise, or None to give up."""
        posture, trial = self._posture_retry()
        if posture:
            return trial
        self.damping *= self.DAMPING_UP
        return None if self.damping > self.MAX_DAMPING else self._trial()

    def accepted(self) -> None:
        """Record an accepted step: less damping, and its held bounds as the next warm start."""
        damping = self.damping / self.DAMPING_DOWN
        self.damping = damping if damping > self.MIN_DAMPING else self.MIN_DAMPING
        self.held = self._trial_held
        if self._refining:
            self._posture_accepted()

    def cases(self, q: Array) -> NDArray[np.int8]:
        """Return the active constraint of each joint at the last step (from q), as ``Case``."""
        return self._bounds.cases(self._trial_held, q)

    def _with_posture(self, trial: Array | None) -> Array | None:
        """Return ``trial`` (None: from q) moved by the posture step, or ``trial`` without one."""
        assert self._posture is not None
        q = self._q
        primary = q if trial is None else trial
        held = None if self._trial_held is None else self._trial_held != 0
        moved = self._posture.propose(self._jacobian, q, primary, held, *self._bounds.box(q))
        self._primary, self._posture_part = trial, moved is not None
        if moved is not None:
            return moved
        # At a converged point, the primary step alone only if it does not undo the posture.
        return self._posture.closer(trial)

    def _trial(self) -> Array | None:
        """
        Return q + d for the current damping, or None if d < MIN_STEP.

        Two fast paths come before the exact solver, each the exact step where its KKT
        conditions hold (doc/design.md, "The coupled step"): the unconstrained step if it
        stays in the box, else the bounds it crosses held (:meth:`_held_at_bounds`).
        """
        damping = self.damping + self._cost_damping
        q, solver, start = self._q, self._solver, self.held
        lower, upper = self._bounds.fixed_box or self._bounds.box(q)
        if start is None or self._bounds.motion is None:
            v, gram = solver.unconstrained(self._jacobian, self._error, damping)
            trial = q - v
            clamped = clip(trial, lower, upper)
            if clamped.tobytes() == trial.tobytes():              # fast path 1
                self._trial_held = None
                if v.dot(v) < MIN_STEP_SQUARED:
                    return None
                return self._curved(v, gram, trial, lower, upper) if self._on_floor else trial
            held = self._held_at_bounds(v, gram, trial, clamped, lower, upper)  # fast path 2
            if held is not None:
                d = held - q
                return held if d.dot(d) >= MIN_STEP_SQUARED else None
            # +1 past the upper bound, -1 past the lower: the exact solver's first working set.
            start = np.sign(trial - clamped).astype(np.int8)
        result = solver.solve(self._jacobian, self._error, damping, *self._bounds.step(q),
                              start)
        self._trial_held = result.held if np.count_nonzero(result.held) else None
        d = result.step
        # The bounds of held joints are differences to the box: q + d can round outside.
        return clip(q + d, lower, upper) if d.dot(d) >= MIN_STEP_SQUARED else None

    def _curved(self, v: Array, gram: Array, trial: Array, lower: Array, upper: Array) -> Array:
        """
        Return the free step's trial q - v with its curvature correction, or as it is.

        With d = -v, e(q + h d) = e + h J d + h^2/2 e'' gives the second derivative e'' of the
        task error along d; a minimises the damped ||J a + e''||_W^2 as d does for e
        (a = -J^T G^-1 e'', the same G), and q + d + a / 2 is the step to second order. Kept
        if |a| <= CURVATURE_RATIO |d| and q + d + a / 2 stays in the box [lower, upper].
        """
        assert self._task_error is not None
        q, jacobian, h = self._q, self._jacobian, self.CURVATURE_PROBE
        along = (2.0 / h) * ((self._task_error(q - h * v) - self._error) / h + jacobian.dot(v))
        half = 0.5 * jacobian.T.dot(solve(gram, along))         # -a / 2
        if not 4.0 * half.dot(half) <= self.CURVATURE_RATIO ** 2 * v.dot(v):
            return trial
        curved = trial - half
        return curved if clip(curved, lower, upper).tobytes() == curved.tobytes() else trial

    def _held_at_bounds(self, v: Array, gram: Array, trial: Array, clamped: Array, lower: Array,
                        upper: Array) -> Array | None:
        """
        Return q + d with joints held at bounds the free step q - v crosses (fast path 2), or None.

        First the joint whose bound the step meets first ((bound - q) / d smallest), then, if
        the re-solved step leaves the box [lower, upper] at other joints, those too (once). The
        result is the coupled step whenever it is a KKT point: the free joints inside the box
        and every held bound's multiplier non-negative (the bound holds its joint back).
        Otherwise (None) the exact solver decides. ``clamped`` is ``trial`` clamped to the box.
        """
        q = self._q
        crossing = (clamped != trial).nonzero()[0]
        if len(crossing) > self.HELD_CROSSINGS:
            return None
        if len(crossing) == 1:
            first = crossing.item(0)
        else:
            # A joint outside the box that the step leaves where it is (v = 0: a measured state
            # beyond a limit), or one of a step too small to divide by, gives +-inf; the KKT
            # check below decides either way.
            with np.errstate(divide='ignore', over='ignore'):
                first = int(crossing[((clamped - q)[crossing] / v[crossing]).argmax()])
        joints: list[int] = [first]
        held_at: list[float] = [clamped.item(first)]
        for _ in range(2):
            held = self._solver.hold(self._jacobian, self._error, gram, joints,
                                     [bound - q.item(k) for k, bound in zip(joints, held_at)])
            if held is None:
                return None
            sides = [UPPER if bound == upper.item(k) else LOWER
                     for k, bound in zip(joints, held_at)]
            # lambda = -side r < 0: that bound would pull its joint back inside.
            if any(side * gradient > 0.0 for side, gradient in zip(sides, held[1])):
                return None
            trial = q - held[0]
            for k, bound in zip(joints, held_at):       # one or a few: item by item
                trial[k] = bound
            clamped = clip(trial, lower, upper)
            outside = (clamped != trial).nonzero()[0].tolist()
            if not outside:
                self._trial_held = np.zeros(self._n, np.int8)
                for k, side in zip(joints, sides):
                    self._trial_held[k] = side
                return trial
            joints += outside
            held_at += [clamped.item(k) for k in outside]
        return None

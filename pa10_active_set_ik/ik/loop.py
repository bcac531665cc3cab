# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The iteration loops of the paper's Section 3, "repeat ... until Error < eps", one per job.

:func:`search` solves one IK query, :func:`period` runs one control period and
:func:`settle` slides a solution towards the rest posture; doc/design.md, "One loop per
job", says how each ends.
"""

from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum
import math
import time
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from .bounds import Case, velocity_held
from .numerics import Array
from .results import Status
from .rule import StepRule
from .target import Target

TipState = Callable[[Array], tuple[Array, Array, Array]]
ShouldStop = Callable[[], bool]

# How the loops stop (doc/design.md, "One loop per job").
PERIOD_PROGRESS = 1e-4      # a held period ends on a step gaining under this of the cost ...
PERIOD_GAIN = 1e-3          # ... or, for ProgressStop.GAIN, of the period's gain so far
PLATEAU_FRACTION = 0.5      # a search stalls when its cost has not fallen by this ...
PLATEAU_ITERATIONS = 3      # ... over this many iterations
SEED_HELD_FRACTION = 0.85   # the first attempt stalls on a held step not below this of the cost
ATTEMPT_ITERATIONS = 30     # the iterations of one attempt of a restarted search
POSTURE_CORRECTIONS = 2     # primary iterations that may correct a period's posture step
COST_FLOOR = 5e-7           # a period's posture step may raise J to this times tolerance^2


class ProgressStop(Enum):
    """What ends a control period held short of its target by a velocity (motion) bound."""

    COST = 'cost'      # a step gaining under PERIOD_PROGRESS of the cost (the coupled steps)
    GAIN = 'gain'      # a step gaining under PERIOD_GAIN of the period's gain so far


class PeriodBudget(NamedTuple):
    """
    What each control period may spend.

    Attributes
    ----------
    seconds
        Compute time per period, s, or None.
    should_stop
        Asked before every iteration; True ends the period (INTERRUPTED), or None.

    """

    seconds: float | None = None
    should_stop: ShouldStop | None = None


class Plateau(NamedTuple):
    """
    When a search gives up (STALLED) while it still descends, too slowly.

    Attributes
    ----------
    iterations
        STALLED once the cost has not fallen by PLATEAU_FRACTION over this many iterations.
    held
        Also STALLED after a step that a joint limit held and that left the cost above this
        fraction of the cost before it (PLATEAU_FRACTION from a restart seed,
        SEED_HELD_FRACTION from the caller's), or None: no such stop (doc/design.md,
        "Restarts, plateau stop and damping on several arms").

    """

    iterations: int = PLATEAU_ITERATIONS
    held: float | None = None


class Budget(NamedTuple):
    """
    What a loop may spend: iterations, time and the caller's patience.

    Attributes
    ----------
    iterations
        The most iterations the loop may take.
    deadline
        ``time.perf_counter()`` at which it must stop, or None.
    should_stop
        Asked before each iteration; True stops the loop, or None.

    """

    iterations: int
    deadline: float | None = None
    should_stop: ShouldStop | None = None

    def spent(self, iterations: int) -> Status | None:
        """Return the status that ends a loop after ``iterations``, or None to go on."""
        if iterations >= self.iterations:
            return Status.MAX_ITERATIONS
        if self.deadline is not None and time.perf_counter() >= self.deadline:
            return Status.TIME_BUDGET
        if self.should_stop is not None and self.should_stop():
            return Status.INTERRUPTED
        return None

    def out_of_time(self) -> bool:
        """Return whether the deadline has passed or the caller asks to stop."""
        return ((self.deadline is not None and time.perf_counter() >= self.deadline)
                or (self.should_stop is not None and self.should_stop()))


class PeriodRules(NamedTuple):
    """
    How a control period ends, from the solver's settings.

    Attributes
    ----------
    velocity_held
        A stall with a velocity or motion bound holding the step is
        VELOCITY_LIMITED (the limits are enforced).
    progress
        What ends a period that such a bound holds short of its target, or None.
    continuous
        Met tolerances do not end the period; a cost below
        ``Target.settled_cost`` or a step gaining under PERIOD_PROGRESS of it does.
    posture
        The period ends with one posture step (:meth:`.rule.StepRule.refine`).
    ceiling
        How high that step may raise the cost J without corrections.

    """

    velocity_held: bool
    progress: ProgressStop | None
    continuous: bool
    posture: bool
    ceiling: float


@dataclass
class Run:
    """
    Outcome of one loop.

    Attributes
    ----------
    q
        The last iterate.
    cases
        The ``Case`` of each joint at the last step.
    status
        How the loop ended.
    iterations
        Steps proposed, retries not counted.
    backtracks
        Trials refused (each followed by a retry).
    position_error
        |p - p_d| at ``q``, m.
    orientation_error
        |log(R R_d^T)| at ``q``, rad (0 without an orientation).
    held
        The rule's held bounds at the last accepted step, or None.

    """

    q: Array
    cases: NDArray[np.int8]
    status: Status
    iterations: int
    backtracks: int
    position_error: float
    orientation_error: float
    held: NDArray[np.int8] | None = None


def search(rule: StepRule, tip_state: TipState, target: Target, q: Array, budget: Budget,
           plateau: Plateau | None = None) -> Run:
    """
    Iterate from ``q`` until the target's tolerances are met: one IK query.

    Parameters
    ----------
    rule
        The step rule, fresh for this loop.
    tip_state
        ``tip_state(q)`` -> (Jacobian, position, rotation) of the tip.
    target
        The target and its tolerances.
    q
        The start, inside the rule's bounds.
    budget
        Iterations, deadline and ``should_stop``.
    plateau
        When to give up a slow descent, or None: never.

    Returns
    -------
    Run
        The run: CONVERGED, STALLED (no descent left, or a plateau), MAX_ITERATIONS,
        TIME_BUDGET or INTERRUPTED.

    """
    loop = _Loop(rule, tip_state, target, q)
    costs = [loop.cost]
    while not loop.reached:
        status = budget.spent(loop.iterations)
        if status is not None:
            return loop.run(status)
        if not loop.take(loop.propose()):
            return loop.run(Status.STALLED)
        if plateau is not None and not loop.reached:
            costs.append(loop.cost)
            span = plateau.iterations
            if loop.iterations >= span and loop.cost > PLATEAU_FRACTION * costs[-1 - span]:
                return loop.run(Status.STALLED)
            if (plateau.held is not None and loop.cost > plateau.held * costs[-2]
                    and _limit_held(loop)):
                return loop.run(Status.STALLED)
    return loop.run(Status.CONVERGED)


def period(rule: StepRule, tip_state: TipState, target: Target, q: Array, budget: Budget,
           rules: PeriodRules) -> Run:
    """
    Iterate from ``q`` within one control period's bounds, then take its posture step.

    Parameters
    ----------
    rule
        The step rule, fresh for this period, its bounds the period's.
    tip_state
        ``tip_state(q)`` -> (Jacobian, position, rotation) of the tip.
    target
        The period's target and its tolerances.
    q
        The start, inside the rule's bounds.
    budget
        Iterations, deadline and ``should_stop``.
    rules
        How the period ends.

    Returns
    -------
    Run
        The run: CONVERGED, VELOCITY_LIMITED (held short of the target by a velocity or
        motion bound), STALLED, MAX_ITERATIONS, TIME_BUDGET or INTERRUPTED.

    """
    loop = _Loop(rule, tip_state, target, q, rules.ceiling)
    start_cost = loop.cost
    while not (loop.reached and (not rules.continuous or loop.cost <= target.settled_cost)):
        status = budget.spent(loop.iterations)
        if status is not None:
            return _period_end(loop, status, rules)
        cost = loop.cost
        if not loop.take(loop.propose()):
            return _period_end(loop, Status.CONVERGED if loop.reached else Status.STALLED, rules)
        gain = cost - loop.cost
        small = gain < PERIOD_PROGRESS * cost
        if small and rules.continuous and loop.reached:
            return loop.run(Status.CONVERGED)
        if rules.progress is not None and not loop.reached and (
                small if rules.progress is ProgressStop.COST
                else gain < PERIOD_GAIN * (start_cost - loop.cost)):
            cases = loop.cases()
            if velocity_held(cases):
                return loop.run(Status.VELOCITY_LIMITED, cases)
    if rules.posture and not budget.out_of_time():
        _posture_step(loop, budget)
    return loop.run(Status.CONVERGED)


def settle(rule: StepRule, tip_state: TipState, target: Target, q: Array,
           budget: Budget) -> Run:
    """
    Slide a converged ``q`` by posture steps that keep it within the tolerances.

    Parameters
    ----------
    rule
        A step rule with a posture, fresh for this loop.
    tip_state
        ``tip_state(q)`` -> (Jacobian, position, rotation) of the tip.
    target
        The target, whose tolerances ``q`` meets.
    q
        The converged configuration.
    budget
        Iterations (posture steps), deadline and ``should_stop``.

    Returns
    -------
    Run
        The run, CONVERGED: at the last posture step taken, until none is left or the budget
        is spent.

    """
    loop = _Loop(rule, tip_state, target, q)
    while budget.spent(loop.iterations) is None and loop.take(loop.refine(), posture=True):
        pass
    return loop.run(Status.CONVERGED)


class _Loop:
    """The iterate of one loop, its evaluation and its counts: what the loops share."""

    __slots__ = ('rule', 'tip_state', 'evaluate', 'ceiling', 'q', 'jacobian', 'cost',
                 'reached', 'position_error', 'rotation_error', 'iterations', 'backtracks',
                 'proposed_at')

    def __init__(self, rule: StepRule, tip_state: TipState, target: Target, q: Array,
                 ceiling: float = 0.0):
        self.rule, self.tip_state, self.evaluate = rule, tip_state, target.evaluate
        self.ceiling = ceiling
        self.jacobian, position, rotation = tip_state(q)
        self.q = q
        self.cost, self.reached, self.position_error, self.rotation_error = self.evaluate(
            position, rotation)
        self.iterations = self.backtracks = 0
        self.proposed_at: Array | None = None

    def propose(self) -> Array | None:
        """Return the rule's trial from the iterate, counting one iteration."""
        return self._counted(self.rule.propose)

    def refine(self) -> Array | None:
        """Return the rule's posture trial from the iterate, counting one iteration."""
        return self._counted(self.rule.refine)

    def _counted(self, trial_of: Callable[..., Array | None]) -> Array | None:
        """Return ``trial_of``'s trial from the iterate (a rule's method), counting it."""
        trial = trial_of(self.q, self.jacobian, self.cost, self.position_error,
                         self.rotation_error)
        self.iterations += 1
        self.proposed_at = self.q
        return trial

    def take(self, trial: Array | None, posture: bool = False) -> bool:
        """
        Move to ``trial``, or to the first of the rule's retries that may be taken.

        A primary trial may be taken if its cost is no higher (and, from an iterate that
        meets the tolerances, it meets them too, or its cost is below the ceiling); a
        posture trial if it meets the tolerances. Returns False when the rule gives up.
        """
        while trial is not None:
            jacobian, position, rotation = self.tip_state(trial)
            cost, reached, position_error, rotation_error = self.evaluate(position, rotation)
            if reached if posture else (
                    (cost <= self.cost and (reached or not self.reached))
                    or (self.reached and reached and cost <= self.ceiling)):
                self.rule.accepted()
                self.q, self.jacobian, self.cost, self.reached = trial, jacobian, cost, reached
                self.position_error, self.rotation_error = position_error, rotation_error
                return True
            self.backtracks += 1
            trial = self.rule.retry()
        return False

    def cases(self) -> NDArray[np.int8]:
        """Return the Case of each joint at the last step proposed (none: all free)."""
        if self.proposed_at is None:
            return np.zeros(len(self.q), np.int8)
        return self.rule.cases(self.proposed_at)

    def run(self, status: Status, cases: NDArray[np.int8] | None = None) -> Run:
        """Return the loop's outcome at the iterate."""
        rotation_error = self.rotation_error
        return Run(self.q, self.cases() if cases is None else cases, status, self.iterations,
                   self.backtracks,
                   math.sqrt(self.position_error.dot(self.position_error)),
                   0.0 if rotation_error is None else math.sqrt(rotation_error.dot(
                       rotation_error)), self.rule.held)


def _limit_held(loop: _Loop) -> bool:
    """Return whether a joint limit held the step to the iterate (not a motion bound)."""
    if loop.rule.held is None:
        return False
    cases = loop.cases().tolist()
    return Case.POSITION in cases or Case.BOTH in cases


def _period_end(loop: _Loop, status: Status, rules: PeriodRules) -> Run:
    """Return a period's outcome when it ends before its tolerances are settled."""
    if rules.continuous and loop.reached:
        status = Status.CONVERGED
    cases = loop.cases()
    if rules.velocity_held and status is Status.STALLED and velocity_held(cases):
        status = Status.VELOCITY_LIMITED        # no descent left within the period's budget
    return loop.run(status, cases)


def _posture_step(loop: _Loop, budget: Budget) -> None:
    """
    Take one posture step, corrected or undone where it raised the cost past the ceiling.

    The task moves by a posture step only to first order: up to POSTURE_CORRECTIONS primary
    iterations follow one that raised the cost, and if they do not bring it back to where
    the step started (or below the ceiling), the loop goes back there.
    """
    q, cost, position_error, rotation_error = (loop.q, loop.cost, loop.position_error,
                                               loop.rotation_error)
    bound = max(cost, loop.ceiling)
    if not loop.take(loop.refine(), posture=True) or loop.cost <= bound:
        return
    for _ in range(POSTURE_CORRECTIONS):
        if budget.spent(loop.iterations) is not None or not loop.take(loop.propose()):
            break
        if loop.cost <= bound:
            return
    loop.q, loop.cost, loop.position_error, loop.rotation_error = (q, cost, position_error,
                                                                   rotation_error)

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The iteration of the paper's Section 3, shared by both step rules: "repeat ... until Error < eps".

Each iteration asks the rule for a trial, accepts it only if the cost J does not rise (the
rule retries with a safer step otherwise) and stops when the tolerances are met, at a
(constrained) stationary point, at the iteration limit or at the deadline.
"""

from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum
import math
import time

import numpy as np
from numpy.typing import NDArray

from .bounds import velocity_held
from .results import Status
from .rule import StepRule
from .target import Target

Array = NDArray[np.float64]
TipState = Callable[[Array], tuple[Array, Array, Array]]
ShouldStop = Callable[[], bool]
# A coupled control period whose step is held by a velocity bound ends when a step lowers the
# cost by less than this fraction: little is left to gain within the period's velocity budget.
PERIOD_PROGRESS = 1e-4
# A paper-method period under acceleration limits ends, held so, when a step gains less than
# this fraction of what the period has gained: the paper's steps close on a bound geometrically.
PERIOD_GAIN = 1e-3
# A solve attempt whose cost has not halved over its last ``plateau`` iterations has stalled
# (typically at a local minimum with joints at their limits): a restart gets there sooner.
PLATEAU_FRACTION = 0.5
# Enum members bound once: a class attribute lookup on an Enum costs more than the test it is for.
_CONVERGED, _MAX_ITERATIONS, _TIME_BUDGET, _STALLED, _VELOCITY_LIMITED, _INTERRUPTED = (
    Status.CONVERGED, Status.MAX_ITERATIONS, Status.TIME_BUDGET, Status.STALLED,
    Status.VELOCITY_LIMITED, Status.INTERRUPTED)


class ProgressStop(Enum):
    """What ends a control period held short of its target by a velocity (motion) bound."""

    COST = 'cost'      # a step gaining under PERIOD_PROGRESS of the cost (the coupled steps)
    GAIN = 'gain'      # a step gaining under PERIOD_GAIN of the period's gain so far


_COST = ProgressStop.COST


@dataclass
class Run:
    """Outcome of one loop (one solve attempt or one control period)."""

    q: Array
    cases: NDArray[np.int8]
    status: Status
    iterations: int
    backtracks: int
    position_error: float
    orientation_error: float
    held: NDArray[np.int8] | None = None     # the rule's held bounds at the last step


def iterate(rule: StepRule, tip_state: TipState, target: Target, q: Array,
            deadline: float | None, limit: int, period: bool = False,
            progress_stop: ProgressStop | None = None, continuous: bool = False,
            plateau: int = 0, refine: int = 0, ceiling: float = 0.0, correct: int = 0,
            should_stop: ShouldStop | None = None) -> Run:
    """
    Up to ``limit`` iterations of ``rule`` from ``q``; ``tip_state(q)`` -> (J, p, R).

    A trial is accepted only if its cost is no higher than the current one; otherwise the rule
    retries with a safer step. The loop ends when the target's tolerances are met
    (CONVERGED), at the deadline (TIME_BUDGET), when ``should_stop()`` is true before an
    iteration (INTERRUPTED: a caller shutting down), at a stationary point or when no retry
    lowers the cost (STALLED), or after ``limit`` iterations (MAX_ITERATIONS). ``period``: the
    bounds hold a control period's velocity budget, and a stop at a velocity bound is
    VELOCITY_LIMITED; ``progress_stop`` then also ends the period by PERIOD_PROGRESS (COST) or
    PERIOD_GAIN (GAIN) as VELOCITY_LIMITED.
    ``continuous``: met tolerances do not end the loop, a cost below ``target.settled_cost``
    (well inside them) or a step gaining under PERIOD_PROGRESS of the cost does; the status is
    CONVERGED whenever the tolerances are met at the end.
    ``plateau`` > 0: also STALLED once the cost has not fallen by PLATEAU_FRACTION over that
    many iterations.

    ``refine``: once the loop meets the tolerances (settled, if ``continuous``), at whatever
    iteration, it goes on with up to ``refine`` of the rule's posture steps
    (:meth:`.rule.StepRule.refine`): the primary iterations before it are those of a loop
    without them. A posture trial is taken only if it still meets the tolerances and its cost
    is no higher than the current one or than ``ceiling``; the loop is CONVERGED when the rule
    has none left (or at the deadline). ``correct`` > 0: a posture trial that meets the
    tolerances but raises the cost past both (the task moves by the posture step only to first
    order) is taken, followed by up to ``correct`` primary iterations; if they do not bring the
    cost back to no more than before it (or ``ceiling``), the loop ends where it was before it.
    """
    evaluate, clock = target.evaluate, time.perf_counter
    jacobian, position, rotation = tip_state(q)
    cost, reached, position_error, rotation_error = evaluate(position, rotation)
    status, iterations, backtracks, refined = _MAX_ITERATIONS, 0, 0, 0
    proposed_at: Array | None = None
    cases: NDArray[np.int8] | None = None
    history = [cost]                 # the cost after each iteration, for the plateau stop
    # The converged state before a posture step that raised the cost, until it is corrected.
    before: tuple[Array, float, Array, Array | None] | None = None
    corrections = 0
    while True:
        if before is not None:
            if cost <= max(before[1], ceiling):
                before = None
            elif corrections >= correct:
                break
            else:
                corrections += 1
        posturing = reached and before is None and (not continuous
                                                    or cost <= target.settled_cost)
        if posturing:                                                     # checked first:
            if (refined >= refine or (deadline is not None and clock() >= deadline)
                    or (should_stop is not None and should_stop())):
                status = _CONVERGED                         # the last allowed step may reach it
                break
            trial = rule.refine(q, jacobian, cost, position_error, rotation_error)
            refined += 1
        else:
            if iterations >= limit:
                break
            if deadline is not None and clock() >= deadline:
                status = _TIME_BUDGET
                break
            if should_stop is not None and should_stop():
                status = _INTERRUPTED
                break
            trial = rule.propose(q, jacobian, cost, position_error, rotation_error)
        iterations += 1
        proposed_at = q
        while trial is not None:
            trial_jacobian, position, rotation = tip_state(trial)
            trial_cost, trial_reached, trial_position_error, trial_rotation_error = (
                evaluate(position, rotation))
            if trial_cost <= cost and (trial_reached or not reached):
                break
            if reached and trial_reached and (trial_cost <= ceiling or (posturing and correct)):
                break
            backtracks += 1
            trial = rule.retry()
        if trial is None:        # a (constrained) stationary point, or no descent left
            status = _CONVERGED if reached else _STALLED
            break
        rule.accepted()
        if posturing and trial_cost > max(cost, ceiling):
            before, corrections = (q, cost, position_error, rotation_error), 0
        gain = cost - trial_cost
        small = gain < PERIOD_PROGRESS * cost
        q, jacobian, cost, reached = trial, trial_jacobian, trial_cost, trial_reached
        position_error, rotation_error = trial_position_error, trial_rotation_error
        if plateau and not reached:
            history.append(cost)
            if iterations >= plateau and cost > PLATEAU_FRACTION * history[-1 - plateau]:
                status = _STALLED
                break
        if small and continuous and reached and before is None:
            break
        if progress_stop is not None and not reached and (
                small if progress_stop is _COST
                else gain < PERIOD_GAIN * (history[0] - trial_cost)):
            cases = rule.cases(proposed_at)
            if velocity_held(cases):
                status = _VELOCITY_LIMITED      # see PERIOD_PROGRESS
                break
    if before is not None:          # not corrected: back to where the posture step started
        q, cost, position_error, rotation_error = before
        status = _CONVERGED
    if continuous and reached:
        status = _CONVERGED
    if status is not _VELOCITY_LIMITED:
        cases = np.zeros(len(q), np.int8) if proposed_at is None else rule.cases(proposed_at)
    assert cases is not None
    if period and status is _STALLED and velocity_held(cases):
        status = _VELOCITY_LIMITED          # no descent left within this period's budget
    return Run(q, cases, status, iterations, backtracks,
               math.sqrt(position_error.dot(position_error)),
               0.0 if rotation_error is None else math.sqrt(rotation_error.dot(rotation_error)),
               rule.held)

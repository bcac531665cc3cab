# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The iteration loops' contracts, driven by small step rules on a linear arm p = A q."""

from hypothesis import given, settings, strategies as st
import hypothesis.extra.numpy as hnp
import numpy as np
from pa10_active_set_ik import Case, SolverSettings, Status
from pa10_active_set_ik.ik.loop import Budget, period, PERIOD_GAIN, PERIOD_PROGRESS, \
    PeriodRules, Plateau, PLATEAU_FRACTION, ProgressStop, search, SEED_HELD_FRACTION
from pa10_active_set_ik.ik.target import checked_target
import pytest

A = np.array([[1.0, 0.5, 0.0], [0.0, 1.0, 0.5], [0.2, 0.0, 1.0]])
JACOBIAN = np.vstack((A, np.zeros((3, 3))))
SETTINGS = SolverSettings(position_tolerance=1e-6)


def held_period(progress=None):
    """Return the rules of a period with the limits enforced, no posture, tolerance stop."""
    return PeriodRules(True, progress, False, False, 0.0)


def tip_state(q):
    return JACOBIAN, A @ q, np.eye(3)


class Gradient:
    """A StepRule: a fixed step along -c, halved on a cost rise; records what the loop did."""

    held = None

    def __init__(self, step, velocity_case=False):
        self.step, self.velocity_case = step, velocity_case
        self.proposed, self.accepted_costs = 0, []

    def propose(self, q, jacobian, cost, position_error, rotation_error):
        self.q, self.eta, self.proposed = q, self.step, self.proposed + 1
        self.direction = -jacobian[:3].T @ position_error
        return None if not self.direction.any() else q + self.eta * self.direction

    def retry(self):
        self.eta *= 0.5
        return None if self.eta < 1e-12 else self.q + self.eta * self.direction

    def accepted(self):
        pass

    def cases(self, q):
        return np.full(3, Case.VELOCITY if self.velocity_case else Case.FREE, np.int8)


class Stationary(Gradient):
    """A rule at a (constrained) stationary point: no step to propose."""

    def propose(self, q, jacobian, cost, position_error, rotation_error):
        self.proposed += 1
        return None


def cost_at(q, target):
    error = A @ q - target
    return 0.5 * error.dot(error)


@settings(max_examples=200, deadline=None)
@given(hnp.arrays(float, 3, elements=st.floats(-1, 1)),
       hnp.arrays(float, 3, elements=st.floats(-1, 1)), st.floats(0.1, 5.0), st.integers(1, 60))
def test_an_accepted_step_never_raises_the_cost_whatever_the_rule_proposes(
        target, q0, step, limit):
    # Steps up to 5 overshoot (the Hessian's largest eigenvalue is about 2.5): the loop must
    # take retries until the cost does not rise, and count them.
    request, q = checked_target(SETTINGS, target, None), np.asarray(q0, dtype=float)
    costs = []

    def recording(q):
        costs.append(cost_at(q, target))
        return tip_state(q)

    run = search(Gradient(step), recording, request, q, Budget(limit))
    assert run.iterations <= limit
    assert cost_at(run.q, target) <= cost_at(q0, target)
    accepted = [costs[0]]
    for cost in costs[1:]:
        if cost <= accepted[-1]:
            accepted.append(cost)
    assert accepted[-1] == cost_at(run.q, target)
    assert run.backtracks == len(costs) - 1 - (len(accepted) - 1)
    assert run.status in (Status.CONVERGED, Status.MAX_ITERATIONS, Status.STALLED)
    assert (run.status == Status.CONVERGED) == (
        np.linalg.norm(A @ run.q - target) <= SETTINGS.position_tolerance)


def test_each_way_to_stop_has_its_status():
    target = np.array([0.3, -0.2, 0.4])
    request, q = checked_target(SETTINGS, target, None), np.zeros(3)
    assert search(Gradient(0.3), tip_state, request, q, Budget(1000)).status == \
        Status.CONVERGED
    assert search(Gradient(0.3), tip_state, request, q, Budget(3)).status == \
        Status.MAX_ITERATIONS
    assert search(Gradient(0.3), tip_state, request, q, Budget(1000, 0.0)).status == \
        Status.TIME_BUDGET
    assert search(Gradient(0.3), tip_state, request, q, Budget(1000, None, lambda: True)
                  ).status == Status.INTERRUPTED
    at_target = np.linalg.solve(A, target)
    run = search(Gradient(0.3), tip_state, request, at_target, Budget(1000))
    assert run.status == Status.CONVERGED and run.iterations == 0
    stationary = Stationary(0.3)
    assert search(stationary, tip_state, request, q, Budget(1000)).status == Status.STALLED
    assert stationary.proposed == 1
    held = period(Stationary(0.3, velocity_case=True), tip_state, request, q, Budget(1000),
                  held_period())
    assert held.status == Status.VELOCITY_LIMITED
    assert search(Stationary(0.3, velocity_case=True), tip_state, request, q, Budget(1000)
                  ).status == Status.STALLED       # outside a control period a stall is a stall


class Crawl(Gradient):
    """A rule that creeps: each accepted step removes only a twentieth of the error."""

    def propose(self, q, jacobian, cost, position_error, rotation_error):
        self.proposed += 1
        return q + 0.05 * np.linalg.solve(A, -position_error)


def test_the_plateau_stop_ends_an_attempt_whose_cost_stops_halving():
    target = np.array([0.3, -0.2, 0.4])
    request, q = checked_target(SETTINGS, target, None), np.zeros(3)
    # The crawl lowers the cost by 1 - 0.95^2 ~ 10 % per iteration: below half over 3.
    run = search(Crawl(0.0), tip_state, request, q, Budget(1000), Plateau(3))
    assert run.status == Status.STALLED and run.iterations == 3
    assert search(Crawl(0.0), tip_state, request, q, Budget(50)).status == Status.MAX_ITERATIONS
    # Steepest descent with a good step more than halves the cost every 3 iterations here:
    # the plateau stop leaves it to converge.
    descent = search(Gradient(0.3), tip_state, request, q, Budget(1000), Plateau(3))
    assert descent.status == Status.CONVERGED


class HeldStride(Gradient):
    """A rule whose steps remove ``stride`` of the error, joint 0 held by a bound of ``case``."""

    def __init__(self, case, stride=0.25):
        super().__init__(0.0)
        self.case, self.stride = case, stride
        self.held = None if case == Case.FREE else np.array([1, 0, 0], np.int8)

    def propose(self, q, jacobian, cost, position_error, rotation_error):
        self.proposed += 1
        return q + self.stride * np.linalg.solve(A, -position_error)

    def cases(self, q):
        return np.array([self.case, Case.FREE, Case.FREE], np.int8)


@pytest.mark.parametrize('case', list(Case))
def test_a_step_a_joint_limit_holds_ends_a_held_stop_attempt_unless_it_halves_the_cost(case):
    target = np.array([0.3, -0.2, 0.4])
    request, q = checked_target(SETTINGS, target, None), np.zeros(3)
    # Each step lowers the cost by 1 - 0.75^2 ~ 44 %: not half, but more than half over 3.
    run = search(HeldStride(case), tip_state, request, q, Budget(1000),
                 Plateau(3, held=PLATEAU_FRACTION))
    if case in (Case.POSITION, Case.BOTH):
        assert run.status == Status.STALLED and run.iterations == 1
    else:       # free, or held by a motion bound only: the descent goes on
        assert run.status == Status.CONVERGED and run.iterations > 3
    for plateau in (Plateau(3), Plateau(3, held=SEED_HELD_FRACTION), None):
        assert search(HeldStride(case), tip_state, request, q, Budget(1000),
                      plateau).status == Status.CONVERGED


@pytest.mark.parametrize('case', list(Case))
def test_the_seeds_attempt_ends_on_a_held_step_only_if_it_gains_under_its_fraction(case):
    target = np.array([0.3, -0.2, 0.4])
    request, q = checked_target(SETTINGS, target, None), np.zeros(3)
    # Each step lowers the cost by 1 - 0.95^2 ~ 10 %, under 1 - SEED_HELD_FRACTION.
    run = search(HeldStride(case, 0.05), tip_state, request, q, Budget(1000),
                 Plateau(3, held=SEED_HELD_FRACTION))
    if case in (Case.POSITION, Case.BOTH):
        assert run.status == Status.STALLED and run.iterations == 1
    else:       # the three-iteration plateau ends it
        assert run.status == Status.STALLED and run.iterations == 3


def test_a_held_period_ends_by_its_progress_stop_where_an_independent_count_says():
    # Crawl removes 5 % of the error per step: the cost falls by 9.75 % of itself each time,
    # so the COST test (a gain under PERIOD_PROGRESS of the cost) never ends it, while the
    # gains shrink geometrically against the period's total, which the GAIN test ends.
    target = np.array([0.3, -0.2, 0.4])
    request, q = checked_target(SETTINGS, target, None), np.zeros(3)
    costs = [cost_at(q, target)]
    while True:
        costs.append(cost_at(q + (1.0 - 0.95 ** len(costs)) * np.linalg.solve(A, target),
                             target))
        gain = costs[-2] - costs[-1]
        assert gain >= PERIOD_PROGRESS * costs[-2]
        if gain < PERIOD_GAIN * (costs[0] - costs[-1]):
            break
    expected = len(costs) - 1
    assert 5 < expected < 100
    held = period(Crawl(0.0, velocity_case=True), tip_state, request, q, Budget(1000),
                  held_period(ProgressStop.GAIN))
    assert held.status == Status.VELOCITY_LIMITED and held.iterations == expected
    for stop, velocity_case in ((ProgressStop.COST, True), (ProgressStop.GAIN, False),
                                (None, True)):
        run = period(Crawl(0.0, velocity_case=velocity_case), tip_state, request, q,
                     Budget(expected + 20), held_period(stop))
        assert run.status == Status.MAX_ITERATIONS and run.iterations == expected + 20

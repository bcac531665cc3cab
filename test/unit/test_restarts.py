# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The restart attempts' rule: the curvature correction of its steps on a valley floor."""

from hypothesis import given, settings, strategies as st
from hypothesis.extra import numpy as hnp
import numpy as np
from pa10_active_set_ik import ActiveSetIK, ArmModel, SolverSettings
from pa10_active_set_ik.ik.bounds import StepBounds
from pa10_active_set_ik.ik.coupled_rule import CoupledRule
from pa10_active_set_ik.ik.paper_rule import PaperRule
from pa10_active_set_ik.ik.target import Target

N, M = 4, 3                    # a synthetic task: 4 joints, a 3-D position error

entries = st.floats(-1.0, 1.0)
matrices = hnp.arrays(float, (M, N), elements=entries)
curvatures = hnp.arrays(float, (M, N, N), elements=entries)
vectors = hnp.arrays(float, M, elements=st.floats(-0.1, 0.1))
starts = hnp.arrays(float, N, elements=st.floats(-0.5, 0.5))


class QuadraticTask:
    """e(q) = e0 + J (q - q0) + 1/2 [(q - q0)^T H_k (q - q0)]_k: its second derivative is known."""

    def __init__(self, jacobian, curvature, e0, q0):
        self.jacobian, self.curvature, self.e0, self.q0 = jacobian, curvature, e0, q0

    def __call__(self, q):
        dq = q - self.q0
        second = np.einsum('kij,i,j->k', self.curvature, dq, dq)
        return self.e0 + self.jacobian @ dq + 0.5 * second


def proposals(rule, task, costs):
    """Return the rule's trials from task.q0, one problem per cost (the last one's cost)."""
    return [rule.propose(task.q0, np.vstack((task.jacobian, np.zeros((3, N)))), cost,
                         task.e0, None) for cost in costs]


def box(half_width):
    return StepBounds(np.full(N, -half_width), np.full(N, half_width))


# Two problems: the second one has the cost far under the first (the valley floor) and above
# half the previous one (a step that gained little): the correction applies to the second.
FLOOR = (1.0, 1e-4, 0.8e-4)


@settings(max_examples=200, deadline=None)
@given(matrices, curvatures, vectors, starts)
def test_a_free_step_on_a_valley_floor_gets_the_second_order_term_of_the_normal_equations(
        jacobian, curvature, e0, q0):
    task = QuadraticTask(jacobian, curvature, e0, q0)
    rule = CoupledRule(0.0, N, box(10.0), task_error=task)
    trial = proposals(rule, task, FLOOR)[-1]
    # Independently: the damped normal equations (n x n) for d, then for a with the
    # second derivative d^T H d that a quadratic error has exactly.
    mu = CoupledRule.INITIAL_DAMPING + CoupledRule.POSITION_CHAN_FACTOR * FLOOR[-1]
    normal = jacobian.T @ jacobian + mu * np.eye(N)
    d = -np.linalg.solve(normal, jacobian.T @ e0)
    a = -np.linalg.solve(normal, jacobian.T @ np.einsum('kij,i,j->k', curvature, d, d))
    if np.linalg.norm(d) < 1e-4 or not np.all(np.abs(q0 + d) < 9.9):
        return                  # too small a step, or one the box holds: not this rule
    expected = q0 + d + 0.5 * a if np.linalg.norm(a) <= 0.75 * np.linalg.norm(d) and np.all(
        np.abs(q0 + d + 0.5 * a) <= 10.0) else q0 + d
    np.testing.assert_allclose(trial, expected, rtol=1e-6, atol=1e-8 * (1 + np.abs(d).max()))


@settings(max_examples=200, deadline=None)
@given(matrices, curvatures, vectors, starts,
       st.lists(st.floats(1e-9, 1.0), min_size=1, max_size=4), st.floats(0.05, 10.0))
def test_off_a_valley_floor_the_trials_are_bit_for_bit_the_plain_rules(
        jacobian, curvature, e0, q0, costs, half_width):
    # The first problem of a loop is never on the floor; a cost under 10^-3 of the first
    # and over half the last is: drop those problems, the trials are the plain rule's.
    floor = [k for k in range(1, len(costs)) if costs[k] < 1e-3 * costs[0]
             and costs[k] > 0.5 * costs[k - 1]]
    task = QuadraticTask(jacobian, curvature, e0, q0)
    curving = proposals(CoupledRule(0.0, N, box(half_width), task_error=task), task, costs)
    plain = proposals(CoupledRule(0.0, N, box(half_width)), task, costs)
    for k, (a, b) in enumerate(zip(curving, plain)):
        if k not in floor:
            assert (a is None and b is None) or a.tobytes() == b.tobytes()


@settings(max_examples=100, deadline=None)
@given(matrices, curvatures, vectors, starts, st.floats(0.05, 1.0))
def test_a_corrected_trial_stays_in_the_box_and_within_the_ratio_of_the_step(
        jacobian, curvature, e0, q0, half_width):
    task = QuadraticTask(jacobian, curvature, e0, q0)
    bounds = box(half_width)
    trial = proposals(CoupledRule(0.0, N, bounds, task_error=task), task, FLOOR)[-1]
    plain = proposals(CoupledRule(0.0, N, bounds), task, FLOOR)[-1]
    if trial is None:
        assert plain is None
        return
    assert np.all(np.abs(trial) <= half_width)
    step = np.linalg.norm(plain - q0)
    assert np.linalg.norm(trial - plain) <= 0.5 * CoupledRule.CURVATURE_RATIO * step + 1e-15


def test_only_the_coupled_method_restarts_with_the_curvature_correction():
    model = ArmModel.from_urdf()
    bounds = StepBounds(np.full(model.n, -0.1), np.full(model.n, 0.1))
    for method, rule in (('coupled', CoupledRule), ('paper', PaperRule)):
        settings = SolverSettings(method=method)
        target = Target(model.position(np.zeros(model.n)), None, settings)
        restart = ActiveSetIK(model, settings)._restart_rule(target, bounds)
        assert type(restart) is rule
        assert (getattr(restart, '_task_error', None) is not None) == (method == 'coupled')

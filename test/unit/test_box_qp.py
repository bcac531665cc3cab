# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The coupled step: feasibility, KKT and a brute-force reference on random problems."""

import itertools
import math
from unittest import mock

from hypothesis import example, given, settings, strategies as st
from hypothesis.extra import numpy as hnp
import numpy as np
from pa10_active_set_ik.ik import box_qp
from pa10_active_set_ik.ik.box_qp import CoupledStepSolver, LOWER, UPPER
from pa10_active_set_ik.ik.numerics import solve
import pytest

FLOATS = st.floats(-3.0, 3.0, allow_nan=False, allow_infinity=False)
# A bound is exactly 0 (joint at its limit) a fair share of the time.
UPPER_BOUND = st.one_of(st.just(0.0), st.floats(0.0, 2.0))


@st.composite
def problems(draw, max_joints=7):
    """(J, e, w, mu, lower, upper) of one box-constrained damped least-squares step."""
    n = draw(st.integers(1, max_joints))
    m = draw(st.integers(1, 6))
    jacobian = draw(hnp.arrays(float, (m, n), elements=FLOATS))
    error = draw(hnp.arrays(float, m, elements=FLOATS)) * draw(st.sampled_from([0.1, 1.0, 5.0]))
    weights = draw(hnp.arrays(float, m, elements=st.floats(0.05, 3.0)))
    damping = 10.0 ** draw(st.floats(-4.0, 1.0))
    lower = -draw(hnp.arrays(float, n, elements=UPPER_BOUND))
    upper = draw(hnp.arrays(float, n, elements=UPPER_BOUND))
    return jacobian, error, weights, damping, lower, upper


def normal_equations(jacobian, error, weights, damping):
    """H = J^T W J + mu I and g = J^T W e."""
    hessian = jacobian.T @ (weights[:, None] * jacobian) + damping * np.eye(jacobian.shape[1])
    return hessian, jacobian.T @ (weights * error)


def objective(d, jacobian, error, weights, damping):
    """1/2 ||J d + e||_W^2 + 1/2 mu ||d||^2, for one step or a stack of steps."""
    residual = d @ jacobian.T + error
    return 0.5 * (residual ** 2 @ weights) + 0.5 * damping * np.sum(d * d, axis=-1)


def brute_force(jacobian, error, weights, damping, lower, upper):
    """Minimiser over all 3^n faces of the box: each face's equality-constrained optimum."""
    n = jacobian.shape[1]
    hessian, gradient = normal_equations(jacobian, error, weights, damping)
    sides = np.array(list(itertools.product((LOWER, 0, UPPER), repeat=n)))
    held = sides != 0
    values = np.where(sides < 0, lower, np.where(sides > 0, upper, 0.0))
    # Rows and columns of the held joints become identity rows: d_i = bound_i.
    matrices = np.where(held[:, :, None] | held[:, None, :], 0.0, hessian)
    matrices[:, np.arange(n), np.arange(n)] += held
    rhs = np.where(held, values, -(gradient + values @ hessian))
    steps = np.linalg.solve(matrices, rhs[..., None])[..., 0]
    feasible = np.all((steps >= lower - 1e-12) & (steps <= upper + 1e-12), axis=1)
    costs = np.where(feasible, objective(steps, jacobian, error, weights, damping), np.inf)
    return steps[np.argmin(costs)]


def assert_kkt(result, jacobian, error, weights, damping, lower, upper):
    """Feasible, stationary, dual feasible, complementary; to a tolerance relative to scale."""
    d, side, multipliers = result.step, result.held, result.multipliers
    assert np.all(d >= lower) and np.all(d <= upper)
    hessian, gradient = normal_equations(jacobian, error, weights, damping)
    r = hessian @ d + gradient
    tol = 1e-9 * (1.0 + np.abs(hessian).sum() * np.abs(d).max() + np.abs(gradient).max())
    assert np.array_equal(d[side == LOWER], lower[side == LOWER])
    assert np.array_equal(d[side == UPPER], upper[side == UPPER])
    free = side == 0
    np.testing.assert_allclose(r[free], 0.0, atol=tol)
    assert np.all(multipliers >= -tol)
    np.testing.assert_array_equal(multipliers[free], 0.0)
    # Stationarity with the reported multipliers: r - lambda^- + lambda^+ = 0.
    np.testing.assert_allclose(r + side * multipliers, 0.0, atol=tol)
    # Complementary slackness: a positive multiplier only on a bound the step sits on.
    slack = np.where(side == LOWER, d - lower, np.where(side == UPPER, upper - d, 0.0))
    np.testing.assert_array_equal(multipliers * slack, 0.0)


@settings(max_examples=400, deadline=None)
@given(problems())
def test_step_is_feasible_and_satisfies_kkt(problem):
    jacobian, error, weights, damping, lower, upper = problem
    result = CoupledStepSolver(weights).solve(jacobian, error, damping, lower, upper)
    assert result.optimal
    assert_kkt(result, jacobian, error, weights, damping, lower, upper)


@settings(max_examples=300, deadline=None)
@given(problems(max_joints=5))
def test_step_equals_brute_force_minimiser(problem):
    jacobian, error, weights, damping, lower, upper = problem
    result = CoupledStepSolver(weights).solve(jacobian, error, damping, lower, upper)
    reference = brute_force(jacobian, error, weights, damping, lower, upper)
    ours = objective(result.step, jacobian, error, weights, damping)
    best = objective(reference, jacobian, error, weights, damping)
    assert ours <= best + 1e-12 * (1.0 + abs(best))
    # Strong convexity: ||d - d*||^2 <= 2 (phi(d) - phi(d*)) / mu, so the steps agree too.
    np.testing.assert_allclose(result.step, reference, atol=1e-7 * (1.0 + 1.0 / damping))


@settings(max_examples=200, deadline=None)
@given(problems(), st.data())
def test_any_warm_start_gives_the_same_step(problem, data):
    jacobian, error, weights, damping, lower, upper = problem
    solver = CoupledStepSolver(weights)
    cold = solver.solve(jacobian, error, damping, lower, upper)
    guess = data.draw(hnp.arrays(np.int8, len(lower), elements=st.sampled_from([-1, 0, 1])))
    warm = solver.solve(jacobian, error, damping, lower, upper, held=guess)
    assert warm.optimal
    assert_kkt(warm, jacobian, error, weights, damping, lower, upper)
    np.testing.assert_allclose(warm.step, cold.step, atol=1e-8 * (1.0 + 1.0 / damping))
    again = solver.solve(jacobian, error, damping, lower, upper, held=cold.held)
    assert again.passes == 1
    np.testing.assert_array_equal(again.held, cold.held)


@pytest.mark.parametrize('exchanges', [0, 1, 16])
@settings(max_examples=100, deadline=None)
@given(problems(), st.data())
def test_exchanges_and_the_primal_loop_end_at_the_same_step(exchanges, problem, data):
    # 0: the primal loop alone; 1: it takes over after one exchange; 16: exchanges mostly end.
    jacobian, error, weights, damping, lower, upper = problem
    guess = data.draw(hnp.arrays(np.int8, len(lower), elements=st.sampled_from([-1, 0, 1])))
    with mock.patch.object(box_qp, 'EXCHANGES', exchanges):
        result = CoupledStepSolver(weights).solve(jacobian, error, damping, lower, upper, guess)
    assert result.optimal
    assert_kkt(result, jacobian, error, weights, damping, lower, upper)
    reference = CoupledStepSolver(weights).solve(jacobian, error, damping, lower, upper)
    np.testing.assert_allclose(result.step, reference.step, atol=1e-8 * (1.0 + 1.0 / damping))


@settings(max_examples=300, deadline=None)
@given(problems(), st.data())
def test_held_steps_solve_the_normal_equations_with_the_joints_fixed(problem, data):
    jacobian, error, weights, damping, lower, upper = problem
    n = len(lower)
    joints = data.draw(st.lists(st.integers(0, n - 1), min_size=1, max_size=min(n, 3),
                                unique=True))
    bounds = data.draw(st.lists(FLOATS, min_size=len(joints), max_size=len(joints)))
    solver = CoupledStepSolver(weights)
    v, gram = solver.unconstrained(jacobian, error, damping)
    np.testing.assert_allclose(-v, solver.solve(jacobian, error, damping, np.full(n, -np.inf),
                                                np.full(n, np.inf)).step)
    held = solver.hold(jacobian, error, gram, joints, bounds)
    assert held is not None   # G_F is positive definite: never singular
    # Reference: H_FF d_F = -(g_F + H_FA b) with d_A = b, and r = H d + g.
    hessian, gradient = normal_equations(jacobian, error, weights, damping)
    free = np.ones(n, bool)
    free[joints] = False
    reference = np.zeros(n)
    reference[joints] = bounds
    if free.any():
        reference[free] = np.linalg.solve(hessian[np.ix_(free, free)],
                                          -(gradient[free] + hessian[free] @ reference))
    step = -held[0]
    step[joints] = bounds
    scale = (1.0 + 1.0 / damping) * (1.0 + np.abs(bounds).max() + np.abs(error).max())
    np.testing.assert_allclose(step, reference, atol=1e-8 * scale)
    r = hessian @ reference + gradient
    np.testing.assert_allclose(np.array(held[1]) * damping, r[joints],
                               atol=1e-8 * scale * (1.0 + damping))


@settings(max_examples=200, deadline=None)
@given(problems(), st.data())
def test_held_steps_are_the_bits_of_the_held_columns_indexed_out_of_j(problem, data):
    # The hashed per-period outputs rest on these bits: BLAS's products follow J_A's layout,
    # which hold() must give as J[:, A] does.
    jacobian, error, weights, damping, _, _ = problem
    joints = data.draw(st.lists(st.integers(0, jacobian.shape[1] - 1), min_size=1,
                                max_size=min(jacobian.shape[1], 3), unique=True))
    bounds = data.draw(st.lists(FLOATS, min_size=len(joints), max_size=len(joints)))
    solver = CoupledStepSolver(weights)
    gram = solver.unconstrained(jacobian, error, damping)[1]
    held = solver.hold(jacobian, error, gram, joints, bounds)
    columns = jacobian[:, joints]
    y = solve(gram - columns.dot(columns.T), error + columns.dot(np.array(bounds)))
    v = jacobian.T.dot(y)
    if held is None:            # G_F singular: the formula's step is not finite either
        assert not math.isfinite(y.dot(y))
        return
    assert held[0].tobytes() == v.tobytes()
    assert np.array(held[1]).tobytes() == (v[joints] + np.array(bounds)).tobytes()


TINY = 1.17549435e-38     # a problem at this scale once passed a negative multiplier as zero


@settings(max_examples=200, deadline=None)
@given(problems(), st.integers(1, 3))
@example((np.array([[-1.5, -1.0], [-1.0, -1.0]]), np.array([TINY, 0.0]), np.array([1.0, 1.0]),
          0.01, np.array([-TINY, -TINY]), np.array([0.0, 0.0])), 2)
def test_pass_limit_keeps_a_feasible_step_no_worse_than_zero(problem, limit):
    jacobian, error, weights, damping, lower, upper = problem
    result = CoupledStepSolver(weights, limit).solve(jacobian, error, damping, lower, upper)
    assert result.passes <= limit
    assert np.all(result.step >= lower) and np.all(result.step <= upper)
    zero = objective(np.zeros_like(lower), jacobian, error, weights, damping)
    assert objective(result.step, jacobian, error, weights, damping) <= zero * (1 + 1e-12)


def test_saturated_joint_error_is_redistributed():
    # One task row, d0 + d1 = 1, two joints; joint 0 may move at most 0.2.
    jacobian = np.array([[1.0, 1.0]])
    error = np.array([-1.0])
    lower, upper = np.array([-1.0, -1.0]), np.array([0.2, 1.0])
    damping = 1e-6
    result = CoupledStepSolver([1.0]).solve(jacobian, error, damping, lower, upper)
    unconstrained = np.array([0.5, 0.5]) / (1 + damping / 2)
    clamped = np.minimum(unconstrained, upper)
    np.testing.assert_array_equal(result.held, [UPPER, 0])
    np.testing.assert_allclose(result.step, [0.2, 0.8], atol=1e-5)
    # The bound holds joint 0 back: lambda = mu (d1 - d0) > 0, small as the error is absorbed.
    np.testing.assert_allclose(result.multipliers, [damping * 0.6, 0.0], rtol=1e-4)
    # Clamping leaves 0.3 of the error; re-solving the free joint removes it.
    assert abs(jacobian @ clamped + error)[0] > 0.29
    assert abs(jacobian @ result.step + error)[0] < 1e-5
    assert_kkt(result, jacobian, error, np.ones(1), damping, lower, upper)


def test_joint_pinned_at_zero_width_box_stays_put():
    jacobian = np.array([[1.0, 2.0, 0.5], [0.0, 1.0, -1.0]])
    error = np.array([0.3, -0.7])
    lower, upper = np.array([-1.0, 0.0, -1.0]), np.array([1.0, 0.0, 1.0])
    result = CoupledStepSolver([1.0, 1.0]).solve(jacobian, error, 1e-3, lower, upper)
    assert result.step[1] == 0.0 and result.held[1] != 0 and result.optimal
    assert_kkt(result, jacobian, error, np.ones(2), 1e-3, lower, upper)


def test_bad_damping_and_weights_raise():
    with pytest.raises(ValueError, match='damping'):
        CoupledStepSolver([1.0]).solve(np.ones((1, 2)), np.ones(1), 0.0, -np.ones(2),
                                       np.ones(2))
    for weights in ([1.0, 0.0], [np.nan], [[1.0]]):
        with pytest.raises(ValueError, match='weights'):
            CoupledStepSolver(weights)


@settings(max_examples=200, deadline=None)
@given(problems(), st.data())
def test_three_rows_on_floats_solve_as_numpy_does(problem, data):
    """The float working-set solve of three rows agrees with numpy's to rounding."""
    jacobian, error, weights, damping, lower, upper = problem
    jacobian, error, weights = (np.resize(jacobian, (3, jacobian.shape[1])), np.resize(error, 3),
                                np.resize(weights, 3))
    sides = data.draw(st.lists(st.sampled_from([LOWER, 0, UPPER]), min_size=len(lower),
                               max_size=len(lower)))
    inverse = np.diag(1.0 / weights)
    floats = box_qp._FloatProblem(jacobian, error, damping, inverse, lower, upper)
    arrays = box_qp._Problem(jacobian, error, damping, inverse, lower, upper)
    scale = 1.0 + np.abs(error).max() / damping
    for ours, theirs in zip(floats.on_working_set(list(sides)),
                            arrays.on_working_set(list(sides))):
        np.testing.assert_allclose(ours, theirs, rtol=1e-9, atol=1e-9 * scale)

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""ActiveSetIK with method='coupled': limits hold, the cost never rises, answers repeat."""

import dataclasses

from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
from pa10_active_set_ik.active_set import Case
from pa10_active_set_ik.kinematics import ArmModel
from pa10_active_set_ik.solver import ActiveSetIK, SolverSettings

HOME = np.array([0.0, 0.5, 0.0, 1.2, 0.0, 0.5, 0.0])
ARM = ArmModel.from_urdf()
COUPLED = SolverSettings(method='coupled')

unit = st.lists(st.floats(-1, 1), min_size=7, max_size=7).map(np.array)
configurations = unit.map(lambda u: ARM.lower + (u + 1) / 2 * (ARM.upper - ARM.lower))
points = st.lists(st.floats(-1.6, 1.6), min_size=3, max_size=3).map(np.array)
coupled_settings = st.builds(
    SolverSettings, method=st.just('coupled'),
    max_step=st.one_of(st.none(), st.floats(0.01, 1.0)),
    orientation_weight=st.sampled_from([0.0, 0.1, 1.0]))


def total_cost(result, target, weight):
    """Return the solver's cost J at a result: position and weighted orientation terms."""
    error = ARM.position(result.q) - target
    return 0.5 * error @ error + 0.5 * weight * result.orientation_error ** 2


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(points, configurations, coupled_settings, configurations)
def test_iterates_stay_inside_the_limits_and_the_cost_never_rises(target, seed, config, q_r):
    rotation = ARM.pose(q_r)[:3, :3]
    ik = ActiveSetIK(ARM, config)
    previous = np.inf
    # Iterate k is solve(max_iterations=k); past 30 iterations restarts begin, and the best
    # attempt so far is returned, so the cost stays monotone across them too.
    for k in (*range(1, 12), 29, 30, 31, 45, 61, 90):
        ik.settings = dataclasses.replace(config, max_iterations=k)
        result = ik.solve(target, seed, rotation)
        assert np.all(result.q >= ARM.lower) and np.all(result.q <= ARM.upper)
        assert result.iterations <= k
        cost = total_cost(result, target, config.orientation_weight)
        assert cost <= previous + 1e-12
        previous = cost
        if result.converged:
            break


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(points, min_size=2, max_size=2), configurations,
       st.sampled_from([0.001, 0.01, 0.05]))
def test_tracked_periods_respect_position_and_velocity_limits(ends, seed, dt):
    path = np.linspace(ends[0], ends[1], 20)
    ik = ActiveSetIK(ARM, dataclasses.replace(COUPLED, max_iterations=50))
    track = ik.track(path, dt, seed)
    assert track.compute_time.shape == (20,) and np.all(track.compute_time > 0)
    assert np.all(track.q >= ARM.lower) and np.all(track.q <= ARM.upper)
    assert np.all(np.abs(track.velocity) <= ARM.velocity_limits + 1e-12)


def test_same_request_gives_the_same_answer_through_restarts():
    far = np.array([2.0, 0.5, 0.3])          # out of reach: every attempt stalls, restarts
    first = ActiveSetIK(ARM, COUPLED).solve(far, HOME)
    again = ActiveSetIK(ARM, COUPLED).solve(far, HOME)
    assert first.restarts > 0
    np.testing.assert_array_equal(first.q, again.q)
    assert (first.iterations, first.restarts, first.status) == (
        again.iterations, again.restarts, again.status)
    other_seed = ActiveSetIK(ARM, COUPLED).solve(far, HOME + 0.01)
    assert not np.array_equal(other_seed.q, first.q)


def test_unreachable_target_ends_at_the_closest_point_within_the_limits():
    target = np.array([3.0, 0.0, 0.5])
    result = ActiveSetIK(ARM, dataclasses.replace(COUPLED, max_iterations=400)).solve(
        target, HOME)
    assert not result.converged and result.status == 'max_iterations'
    assert ARM.within_limits(result.q) and result.iterations == 400
    reach = np.linalg.norm(ARM.position(result.q) - [0, 0, 0.317])
    assert abs(reach - 1.0) < 1e-3


def test_time_budget_stops_the_restarts():
    ik = ActiveSetIK(ARM, dataclasses.replace(COUPLED, max_iterations=10 ** 9,
                                              time_budget=0.002))
    result = ik.solve([3.0, 3.0, 3.0], HOME)
    assert result.status == 'time_budget' and not result.converged
    assert ARM.within_limits(result.q)


def test_reaches_random_reachable_positions_and_poses():
    rng = np.random.default_rng(2027)
    reached = 0
    for q_true in rng.uniform(ARM.lower, ARM.upper, size=(200, ARM.n)):
        pose = ARM.pose(q_true)
        for weight in (0.0, 0.3):
            ik = ActiveSetIK(ARM, dataclasses.replace(COUPLED, orientation_weight=weight))
            result = ik.solve(pose[:3, 3], HOME, pose[:3, :3])
            achieved = ARM.pose(result.q)
            cos = (np.trace(achieved[:3, :3].T @ pose[:3, :3]) - 1) / 2
            ok = np.linalg.norm(achieved[:3, 3] - pose[:3, 3]) <= 1e-4 and (
                weight == 0 or np.arccos(np.clip(cos, -1, 1)) <= 1e-3)
            assert ok == result.converged and ARM.within_limits(result.q)
            reached += ok
    assert reached >= 0.995 * 400


def test_saturated_joint_is_held_at_its_limit_while_the_others_take_up_the_error():
    # The target needs joint 2 at 0.9 rad but it may not leave [-0.3, 0.3]: the answer holds
    # it on that limit, and the other joints get much closer than clamping the solution does.
    shoulder = np.arange(7) == 1
    narrow = ARM.with_limits(lower=np.where(shoulder, -0.3, ARM.lower),
                             upper=np.where(shoulder, 0.3, ARM.upper))
    q_true = np.array([0.4, 0.9, 0.2, 0.3, 0.1, 0.4, 0.0])
    target = ARM.position(q_true)
    result = ActiveSetIK(narrow, COUPLED).solve(target, HOME * 0.5)
    assert narrow.within_limits(result.q) and not result.converged
    assert abs(result.q[1]) == 0.3 and result.cases[1] == Case.POSITION
    clamped = np.linalg.norm(ARM.position(np.minimum(q_true, narrow.upper)) - target)
    assert result.position_error < 0.5 * clamped


def test_streaming_step_reports_velocity_limited_joints():
    ik = ActiveSetIK(ARM, COUPLED)
    far = ARM.position(np.array([1.0, 0.2, 0.0, 0.5, 0.0, 0.2, 0.0]))
    period = ik.step_period(HOME, far, 0.01)
    assert np.all(np.abs(period.q - HOME) <= ARM.velocity_limits * 0.01 + 1e-15)
    assert not period.converged
    assert Case.VELOCITY in period.cases


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(points, min_size=2, max_size=2), configurations,
       st.sampled_from([0.001, 0.01]))
def test_warm_start_from_the_previous_period_does_not_change_the_steps(ends, seed, dt):
    # One solver carries its last period's held bounds into the next; a fresh one per period
    # starts from none. The exact step is unique, so only the work may differ.
    path = np.linspace(ends[0], ends[1], 15)
    warm = ActiveSetIK(ARM, dataclasses.replace(COUPLED, max_iterations=20))
    q = seed
    for target in path:
        period = warm.step_period(q, target, dt)
        cold = ActiveSetIK(ARM, warm.settings).step_period(q, target, dt)
        assert period.iterations == cold.iterations
        np.testing.assert_allclose(period.q, cold.q, rtol=0, atol=1e-9)
        q = period.q


def test_velocity_bound_period_ends_when_steps_stop_paying():
    # A far target: the velocity budget binds at the first step. The coupled period ends long
    # before max_iterations, once a step gains under 0.01 % of the cost; the paper's steps,
    # which approach the bound geometrically, go on. A target within the budget is reached.
    far = ARM.position(np.array([1.0, 0.2, 0.0, 0.5, 0.0, 0.2, 0.0]))
    near = ARM.position(HOME + 0.002)
    ik = ActiveSetIK(ARM, dataclasses.replace(COUPLED, max_iterations=1000))
    bound = ik.step_period(HOME, far, 0.01)
    assert not bound.converged and bound.iterations < 50 and bound.status == 'velocity_limited'
    assert Case.VELOCITY in bound.cases or Case.BOTH in bound.cases
    # The last step gained under 0.01 % of the cost: it is iterate k of max_iterations=k.
    ik.settings = dataclasses.replace(COUPLED, max_iterations=bound.iterations - 1)
    before = ik.step_period(HOME, far, 0.01)
    assert before.iterations == bound.iterations - 1
    gain = before.position_error ** 2 - bound.position_error ** 2
    assert 0 <= gain < 1e-4 * before.position_error ** 2
    paper = ActiveSetIK(ARM, SolverSettings(max_iterations=1000)).step_period(HOME, far, 0.01)
    assert paper.iterations > 2 * bound.iterations      # until its steps round to zero
    assert np.any(np.isclose(np.abs(paper.velocity), ARM.velocity_limits))
    assert ActiveSetIK(ARM, COUPLED).step_period(HOME, near, 0.01).converged

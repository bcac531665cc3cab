# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Arms a user brings: example-robot-data's six arms load, solve and stream within their limits.

Every answer is checked by an independent Pinocchio model of the original URDF
(example_arms.Oracle). The solves are capped by iterations, not by time, so that the batch
does the same work on any machine.
"""

import math

from example_arms import ARMS, Oracle, rotation_angle
import numpy as np
from pa10_active_set_ik import ActiveSetIK, SolverSettings
import pytest

SOLVES = 25                 # per arm, dimension and kind of seed
ROUNDING = 1e-9             # relative slack of a limit check on differences


@pytest.fixture(scope='module', params=ARMS, ids=[arm.name for arm in ARMS])
def arm(request):
    """Return (example arm, its model, its oracle), loaded once per arm."""
    model = request.param.model()
    return request.param, model, Oracle(request.param, model.joint_names)


def random_configurations(model, count, seed, fraction=1.0):
    """Draw configurations over the middle ``fraction`` of the finite joint ranges."""
    middle = 0.5 * (model.finite_lower + model.finite_upper)
    half = 0.5 * fraction * (model.finite_upper - model.finite_lower)
    return np.random.default_rng(seed).uniform(middle - half, middle + half,
                                               size=(count, model.n))


def test_the_chain_and_its_limits_are_the_urdfs(arm):
    example, model, oracle = arm
    assert model.n == example.joints
    lower, upper, velocity = oracle.limits()
    np.testing.assert_array_equal(model.lower, lower)
    np.testing.assert_array_equal(model.upper, upper)
    np.testing.assert_array_equal(model.velocity_limits, velocity)


def test_forward_kinematics_and_jacobian_match_the_original_urdf(arm):
    _, model, oracle = arm
    # Continuous joints (Kinova) also a few turns out: an angle is not wrapped.
    spread = np.where(np.isfinite(model.lower), 1.0, 3.0)
    h = 1e-6
    for q in random_configurations(model, 20, seed=1) * spread:
        np.testing.assert_allclose(model.pose(q), oracle.pose(q), rtol=0, atol=1e-12)
        jacobian = model.jacobian(q)
        for i in range(model.n):
            step = np.eye(model.n)[i] * h
            plus, minus = oracle.pose(q + step), oracle.pose(q - step)
            np.testing.assert_allclose(jacobian[:3, i], (plus[:3, 3] - minus[:3, 3]) / (2 * h),
                                       atol=1e-7)


@pytest.mark.parametrize('full_pose', [False, True], ids=['3d', '6d'])
@pytest.mark.parametrize('seeds', ['mid', 'random'])
def test_a_seeded_batch_of_solves_is_checked_independently(arm, full_pose, seeds):
    _, model, oracle = arm
    targets = [oracle.pose(q) for q in random_configurations(model, SOLVES, 2, fraction=0.9)]
    if seeds == 'mid':
        starts = np.tile(0.5 * (model.finite_lower + model.finite_upper), (SOLVES, 1))
    else:
        starts = random_configurations(model, SOLVES, seed=3)
    lower, upper, _ = oracle.limits()
    ik = ActiveSetIK(model, SolverSettings(position_tolerance=1e-4,
                                           orientation_tolerance=1e-3))
    successes = 0
    for target, start in zip(targets, starts):
        result = ik.solve(target[:3, 3], start, target[:3, :3] if full_pose else None)
        assert np.all(result.q >= lower) and np.all(result.q <= upper)
        reached = oracle.pose(result.q)
        position_error = np.linalg.norm(reached[:3, 3] - target[:3, 3])
        angle = rotation_angle(reached[:3, :3], target[:3, :3])
        if result.converged:
            assert position_error <= 1e-4
            assert not full_pose or angle <= 1e-3
        assert result.position_error == pytest.approx(position_error, abs=1e-9)
        successes += result.converged
    assert successes >= SOLVES - 1


def test_a_streamed_circle_stays_inside_every_limit(arm):
    """A 5 cm circle in 3 s at 100 Hz with acceleration limits (step_period), checked."""
    _, model, oracle = arm
    limited = model.with_limits(acceleration_limits=np.full(model.n, 8.0),
                                deceleration_limits=np.full(model.n, 16.0))
    lower, upper, velocity_limits = oracle.limits()
    dt = 0.01
    # From the best conditioned of a few configurations: a circle by a near-singular arm would
    # be held back by its velocity limits, within them still.
    q = max(random_configurations(model, 20, seed=4, fraction=0.5),
            key=lambda q: np.linalg.svd(model.position_jacobian(q), compute_uv=False)[-1])
    centre = oracle.pose(q)[:3, 3]
    angles = np.linspace(0.0, 2 * math.pi, 300)
    circle = centre + 0.05 * np.column_stack((np.cos(angles) - 1, np.sin(angles),
                                              np.zeros_like(angles)))
    ik = ActiveSetIK(limited, SolverSettings(period_stop='continuous', position_tolerance=1e-3))
    velocity, errors = np.zeros(model.n), []
    for target in circle:
        period = ik.step_period(q, target, dt, velocity=velocity)
        moved = (period.q - q) / dt
        assert np.all(period.q >= lower) and np.all(period.q <= upper)
        assert np.all(np.abs(moved) <= velocity_limits * (1 + ROUNDING))
        slowing = ((moved * velocity >= 0) | (np.abs(moved) < 1e-9)) & (
            np.abs(moved) <= np.abs(velocity))
        limit = np.where(slowing, limited.deceleration_limits, limited.acceleration_limits)
        assert np.all(np.abs(moved - velocity) <= limit * dt * (1 + ROUNDING) + 1e-12)
        errors.append(np.linalg.norm(oracle.pose(period.q)[:3, 3] - target))
        q, velocity = period.q, moved
    assert np.median(errors) <= 1e-3

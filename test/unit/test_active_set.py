# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The per-joint Kuhn-Tucker step against a brute-force minimiser and the KKT conditions."""

from hypothesis import given, settings, strategies as st
import numpy as np

from pa10_active_set_ik import Case
from pa10_active_set_ik.ik.active_set import clipped_step, joint_steps

N = 7
finite = st.floats(-10, 10, allow_nan=False)
magnitude = st.floats(0, 5, allow_nan=False)
bound = st.one_of(magnitude, magnitude.map(lambda x: 0.0), st.just(np.inf))


def arrays(elements):
    return st.lists(elements, min_size=N, max_size=N).map(np.array)


def brute_force(c, q, lower, upper):
    """Minimise 1/2 q d^2 + c d over [lower, upper] by comparing every candidate point."""
    candidates = [x for x in (-c / q, lower, upper) if np.isfinite(x) and lower <= x <= upper]
    return min(candidates, key=lambda d: 0.5 * q * d * d + c * d)


@settings(max_examples=1000, deadline=None)
@given(arrays(finite), arrays(st.floats(0.01, 10)), arrays(bound), arrays(bound),
       arrays(bound), arrays(bound))
def test_step_is_the_kkt_solution(c, q, pl, pu, vl, vu):
    result = joint_steps(c, q, -pl, pu, -vl, vu)
    d = result.step
    lower, upper = np.maximum(-pl, -vl), np.minimum(pu, vu)
    for i in range(N):
        assert np.isclose(d[i], brute_force(c[i], q[i], lower[i], upper[i]), rtol=1e-12,
                          atol=1e-12)
    np.testing.assert_array_equal(d, clipped_step(c, q, lower, upper))
    # Feasibility, multiplier signs, complementary slackness.
    assert np.all(d >= lower) and np.all(d <= upper)
    for name in ('multiplier_position', 'multiplier_velocity', 'slack_position',
                 'slack_velocity'):
        assert np.all(getattr(result, name) >= 0), name
    assert np.all((result.multiplier_position == 0) | (result.slack_position == 0))
    assert np.all((result.multiplier_velocity == 0) | (result.slack_velocity == 0))
    # Stationarity (Eq. 6): q d + c + E (lambda_1 + lambda_2) = 0 with E = sign(-c).
    side = np.where(c > 0, -1.0, 1.0)
    residual = q * d + c + side * (result.multiplier_position + result.multiplier_velocity)
    np.testing.assert_allclose(residual, 0, atol=1e-9)
    # The reported case names active constraints (zero slack); a constraint with slack is
    # inactive and carries no multiplier; the free case is Eq. (8).
    position_active = (result.case & Case.POSITION) != 0
    velocity_active = (result.case & Case.VELOCITY) != 0
    assert np.all(result.slack_position[position_active] == 0)
    assert np.all(result.slack_velocity[velocity_active] == 0)
    assert not np.any(position_active[result.slack_position > 0])
    assert not np.any(velocity_active[result.slack_velocity > 0])
    assert np.all(result.multiplier_position[~position_active] == 0)
    assert np.all(result.multiplier_velocity[~velocity_active] == 0)
    free = result.case == Case.FREE
    np.testing.assert_allclose(d[free], -c[free] / q[free])


def test_each_case_is_reached():
    # Joint by joint: free; velocity binds; position binds; both bounds coincide; and a
    # negative step, where the bound closest to zero (not the signed minimum) must be taken.
    c = np.array([1.0, -4.0, -4.0, -4.0, 4.0])
    q = np.ones(5)
    position_upper = np.array([5.0, 5.0, 1.0, 2.0, 5.0])
    position_lower = np.array([-5.0, -5.0, -5.0, -5.0, -1.0])
    velocity = np.array([5.0, 2.0, 3.0, 2.0, 3.0])
    result = joint_steps(c, q, position_lower, position_upper, -velocity, velocity)
    expected = [Case.FREE, Case.VELOCITY, Case.POSITION, Case.BOTH, Case.POSITION]
    assert [Case(k) for k in result.case] == expected
    np.testing.assert_allclose(result.step, [-1.0, 2.0, 1.0, 2.0, -1.0])
    np.testing.assert_allclose(result.multiplier_velocity, [0, 2, 0, 1, 0])
    np.testing.assert_allclose(result.multiplier_position, [0, 0, 3, 1, 3])

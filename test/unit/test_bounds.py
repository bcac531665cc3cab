# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The per-joint step bounds of one loop, and which constraint holds a joint."""

from hypothesis import given, settings, strategies as st
import hypothesis.extra.numpy as hnp
import numpy as np
from pa10_active_set_ik.ik.bounds import Case, Side, StepBounds

N = 7
WIDTH = st.floats(0.01, 3.0)


@st.composite
def loops(draw):
    """Limits, a start inside them, a reach, and an iterate inside limits and budget."""
    lower = -draw(hnp.arrays(float, N, elements=WIDTH))
    upper = draw(hnp.arrays(float, N, elements=WIDTH))
    start = lower + draw(hnp.arrays(float, N, elements=st.floats(0, 1))) * (upper - lower)
    reach = draw(hnp.arrays(float, N, elements=st.floats(1e-4, 1.0)))
    moved = draw(hnp.arrays(float, N, elements=st.floats(-1, 1))) * reach
    q = np.clip(start + moved, lower, upper)
    return lower, upper, start, reach, q


@settings(max_examples=300, deadline=None)
@given(loops())
def test_a_period_budget_is_shared_and_every_interval_contains_zero(case):
    lower, upper, start, reach, q = case
    bounds = StepBounds(lower, upper, reach, start)
    lo, hi = bounds.step(q)
    assert np.all(lo <= 0) and np.all(hi >= 0)
    # Independently: the step keeps q + d inside the limits and within reach of the start.
    np.testing.assert_allclose(lo, np.minimum(np.maximum(lower - q, start - reach - q), 0),
                               atol=1e-12)
    np.testing.assert_allclose(hi, np.maximum(np.minimum(upper - q, start + reach - q), 0),
                               atol=1e-12)
    box_lo, box_hi = bounds.box(q)
    np.testing.assert_allclose(box_lo, np.maximum(lower, start - reach), atol=0)
    np.testing.assert_allclose(box_hi, np.minimum(upper, start + reach), atol=0)


@settings(max_examples=200, deadline=None)
@given(loops())
def test_without_a_reach_only_the_limits_bound_the_step(case):
    lower, upper, _, _, q = case
    bounds = StepBounds(lower, upper)
    lo, hi = bounds.step(q)
    np.testing.assert_array_equal(lo, lower - q)
    np.testing.assert_array_equal(hi, upper - q)
    velocity_lo, velocity_hi = bounds.velocity(q)
    assert np.all(np.isneginf(velocity_lo)) and np.all(np.isposinf(velocity_hi))
    np.testing.assert_array_equal(bounds.clamp(q + 10.0), upper)


def test_cases_name_the_tighter_bound_on_the_held_side():
    lower, upper = np.full(4, -1.0), np.full(4, 1.0)
    start = np.array([0.0, 0.0, 0.75, -0.5])         # binary-exact distances to the limits
    held = np.array([Side.FREE, Side.UPPER, Side.UPPER, Side.LOWER], np.int8)
    # Reach 0.25: joint 2 has 1.0 to its limit (velocity holds it), joint 3 0.25 (both), joint
    # 4 0.5 (velocity).
    bounds = StepBounds(lower, upper, np.full(4, 0.25), start)
    assert bounds.cases(held, start).tolist() == [Case.FREE, Case.VELOCITY, Case.BOTH,
                                                  Case.VELOCITY]
    # Reach 0.5: joint 3's limit is now the tighter (position), joint 4's equals it (both).
    wider = StepBounds(lower, upper, np.full(4, 0.5), start)
    assert wider.cases(held, start).tolist() == [Case.FREE, Case.VELOCITY, Case.POSITION,
                                                 Case.BOTH]
    assert bounds.cases(None, start).tolist() == [Case.FREE] * 4


@settings(max_examples=300, deadline=None)
@given(loops(), hnp.arrays(np.int8, N, elements=st.sampled_from([-1, 0, 1])), st.booleans())
def test_cases_are_the_whole_array_comparison(case, held, at_limits):
    """Joint by joint, the cases are those of the tighter bound compared as whole arrays."""
    lower, upper, start, reach, q = case
    if at_limits:
        q = np.where(held > 0, upper, np.where(held < 0, lower, q))
    bounds = StepBounds(lower, upper, reach, start)
    position = np.where(held > 0, upper - q, q - lower)
    slowest, fastest = bounds.velocity(q)
    velocity = np.where(held > 0, fastest, -slowest)
    expected = np.where(held != 0, (position <= velocity) * int(Case.POSITION)
                        + (velocity <= position) * int(Case.VELOCITY), 0)
    cases = bounds.cases(held, q)
    assert cases.dtype == np.int8 and np.array_equal(cases, expected)


@settings(max_examples=200, deadline=None)
@given(loops(), hnp.arrays(float, N, elements=st.floats(-1, 1)))
def test_the_bounds_at_an_iterate_are_kept_until_the_next(case, move):
    """at() is position() and velocity() of its q, computed once per iterate."""
    lower, upper, start, reach, q = case
    bounds = StepBounds(lower, upper, reach, start)
    first = bounds.at(q)
    assert bounds.at(q) is first
    for got, expected in zip(first, (bounds.position(q), bounds.velocity(q))):
        assert all(np.array_equal(a, b) for a, b in zip(got, expected))
    trial = np.clip(q + move * reach, lower, upper)
    (below, above), (slowest, fastest) = bounds.at(trial)
    assert np.array_equal(below, lower - trial) and np.array_equal(above, upper - trial)
    assert all(np.array_equal(a, b) for a, b in zip((slowest, fastest), bounds.velocity(trial)))


def test_a_motion_bound_inside_the_velocity_limit_is_the_acceleration_case():
    lower, upper = np.full(4, -1.0), np.full(4, 1.0)
    start = np.zeros(4)
    reach = np.full(4, 0.25)                            # v_max dt
    # Joint 1's window is the velocity limit, joint 2's upper side is inside it (acceleration
    # or braking), joint 3's lower side is, joint 4's upper side is the position limit (+inf).
    motion = (np.array([-0.25, -0.25, -0.125, -0.25]), np.array([0.25, 0.125, 0.25, np.inf]))
    bounds = StepBounds(lower, upper, start=start, motion=motion, velocity_reach=reach)
    upward = np.array([Side.UPPER] * 4, np.int8)
    downward = np.array([Side.LOWER] * 4, np.int8)
    assert bounds.cases(upward, start).tolist() == [Case.VELOCITY, Case.ACCELERATION,
                                                    Case.VELOCITY, Case.POSITION]
    assert bounds.cases(downward, start).tolist() == [Case.VELOCITY, Case.VELOCITY,
                                                      Case.ACCELERATION, Case.VELOCITY]
    paper = np.array([Case.VELOCITY, Case.VELOCITY, Case.BOTH, Case.FREE], np.int8)
    assert bounds.labelled(paper, upward).tolist() == [Case.VELOCITY, Case.ACCELERATION,
                                                       Case.BOTH, Case.FREE]
    # Without velocity_reach (no acceleration limits) nothing is relabelled.
    plain = StepBounds(lower, upper, start=start, motion=motion)
    assert plain.cases(upward, start).tolist() == [Case.VELOCITY, Case.VELOCITY,
                                                   Case.VELOCITY, Case.POSITION]
    assert plain.labelled(paper, upward) is paper

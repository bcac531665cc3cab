# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The posture objective: exact in the task's null space, limits kept, the primary task first."""

import dataclasses

from hypothesis import example, given, HealthCheck, settings, strategies as st
import numpy as np
from pa10_active_set_ik import ActiveSetIK, ArmModel, ConfigError, SolverSettings
from pa10_active_set_ik.ik.loop import COST_FLOOR
from pa10_active_set_ik.ik.posture import (MIN_POSTURE_STEP, MIN_SCALE, Posture,
                                           PostureStage, SINGULAR)
import pytest

ARM = ArmModel.from_urdf()
HOME = np.array([0.0, 0.5, 0.0, 1.2, 0.0, 0.5, 0.0])
REST = tuple(HOME)
unit = st.lists(st.floats(-1, 1), min_size=7, max_size=7).map(np.array)
# Inside 90 % of the limits: the rest of the arm has room to move around a target.
configurations = unit.map(lambda u: ARM.lower + (u * 0.9 + 1) / 2 * (ARM.upper - ARM.lower))
methods = st.sampled_from(['coupled', 'paper'])
weights = st.sampled_from([0.05, 0.3, 1.0])
orientation = st.sampled_from([0.0, 1.0])
slow = settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def posture_settings(method='coupled', weight=0.3, orientation_weight=0.0, **changes):
    """Return coupled (or paper) settings with the posture on, towards HOME."""
    return SolverSettings(method=method, posture_weight=weight, rest_positions=REST,
                          orientation_weight=orientation_weight, **changes)


def cost(q, position, rotation, weight):
    """Return the primary cost J at q, from forward kinematics (independent of the solver)."""
    pose = ARM.pose(q)
    error = pose[:3, 3] - position
    value = 0.5 * error @ error
    if rotation is not None and weight:
        # |R - I|_F = 2 sqrt(2) sin(angle / 2): accurate near 0, where arccos is not.
        chord = np.linalg.norm(pose[:3, :3] @ rotation.T - np.eye(3)) / (2 * np.sqrt(2))
        angle = 2 * np.arcsin(min(chord, 1.0))
        value += 0.5 * weight * angle ** 2
    return value


@st.composite
def qp_problems(draw):
    """Draw a posture QP: J (m, 7), q, a primary trial inside a box around it, held joints."""
    m = draw(st.sampled_from([3, 6]))
    values = st.floats(-1, 1)
    jacobian = np.array(draw(st.lists(values, min_size=7 * m, max_size=7 * m))).reshape(m, 7)
    q = np.array(draw(st.lists(values, min_size=7, max_size=7)))
    trial = q + 0.1 * np.array(draw(st.lists(values, min_size=7, max_size=7)))
    below = np.array(draw(st.lists(st.floats(0, 0.5), min_size=7, max_size=7)))
    above = np.array(draw(st.lists(st.floats(0, 0.5), min_size=7, max_size=7)))
    held = np.array(draw(st.lists(st.booleans(), min_size=7, max_size=7)))
    rest = np.array(draw(st.lists(st.floats(-3, 3), min_size=7, max_size=7)))
    gain = draw(st.sampled_from([0.1, 1.0]))
    return jacobian, q, trial, trial - below, trial + above, held, rest, gain


@settings(max_examples=300, deadline=None)
@given(qp_problems())
def test_posture_step_is_in_the_null_space_inside_the_box_and_optimal(problem):
    jacobian, q, trial, lower, upper, held, rest, gain = problem
    delta = Posture(rest, gain).step(jacobian, q, trial, held, lower, upper)
    goal = gain * (rest - q) - (trial - q)
    # Exact for the linearised task, the held joints untouched, the box kept.
    assert np.linalg.norm(jacobian @ delta) <= 1e-8 * (1 + np.linalg.norm(goal))
    assert np.all(delta[held] == 0.0)
    assert np.all(trial + delta >= lower - 1e-12) and np.all(trial + delta <= upper + 1e-12)
    # Never worse than no posture step.
    assert np.sum((delta - goal) ** 2) <= np.sum(goal ** 2) + 1e-12
    # KKT of min 1/2 |delta - goal|^2 on {J delta = 0, delta_H = 0, box}, checked by least
    # squares whenever more joints than task rows are strictly inside (the stage's own stop
    # at <= m free joints returns a feasible, not necessarily optimal, step) and their J_S is
    # far enough from singular that the stage's Gram regularisation (SINGULAR cond(J_S J_S^T)
    # |goal|, as below) stays under the tolerance.
    at_lower = ~held & (trial + delta <= lower + 1e-12)
    at_upper = ~held & (trial + delta >= upper - 1e-12)
    inside = ~held & ~at_lower & ~at_upper
    if np.count_nonzero(inside) > jacobian.shape[0] and SINGULAR * np.linalg.cond(
            jacobian[:, inside] @ jacobian[:, inside].T) * (1 + np.linalg.norm(goal)) < 1e-8:
        y = np.linalg.lstsq(jacobian[:, inside].T, (goal - delta)[inside], rcond=None)[0]
        pull = goal - delta - jacobian.T @ y       # the bounds' multipliers
        assert np.allclose(pull[inside], 0.0, atol=1e-7)
        # (A joint whose box is a point is at both bounds: its multiplier has either sign.)
        assert np.all(pull[at_upper & ~at_lower] >= -1e-7)
        assert np.all(pull[at_lower & ~at_upper] <= 1e-7)


# J all but holds the goal (found by hypothesis): its projection 3e-12 against |goal| 0.1.
_ROUNDING_SIZED = (np.array([[0, 0, 0, 1.0, 0, 0, 0], [0, 0, 0, 0, 0, -3.16759278632651e-11, 1],
                             [0, 0, 0, 0, 1, 0, 0]]),
                   np.array([0, 0, 0, 0, 0, -0.014391824840279201, 0]),
                   np.array([0, 0, 0, 0, 0, -0.014391824840279201, 0.1]),
                   np.array([0, 0, 0, 0, 0, -0.5143918248402792, -0.4]),
                   np.array([0, 0, 0, 0, 0, -0.014391824840279201, 0.1]), np.zeros(7, dtype=bool),
                   np.array([0, 0, 0, 0, 0, -0.014391824840279201, 0]), 0.1)


@settings(max_examples=300, deadline=None)
@given(qp_problems())
@example(_ROUNDING_SIZED)
def test_a_shortened_posture_step_is_the_projection_cut_at_the_box(problem):
    jacobian, q, trial, lower, upper, held, rest, gain = problem
    delta = Posture(rest, gain, shorten=True).step(jacobian, q, trial, held, lower, upper)
    goal = gain * (rest - q) - (trial - q)
    assert np.linalg.norm(jacobian @ delta) <= 1e-8 * (1 + np.linalg.norm(goal))
    assert np.all(delta[held] == 0.0)
    assert np.all(trial + delta >= lower - 1e-12) and np.all(trial + delta <= upper + 1e-12)
    # Along the projection of the goal onto {J delta = 0, delta_H = 0} (by least squares, not
    # the stage's own solve), no longer than it, and so never worse than no step. The stage's
    # Gram regularisation (SINGULAR, relative) moves its step by about SINGULAR cond(J_S J_S^T)
    # |goal|: a nearly singular J_S is solved only that closely (the null-space residual
    # above still holds), so the comparison is made where that is below 1e-5 |goal|.
    free = ~held
    condition = (np.linalg.cond(jacobian[:, free] @ jacobian[:, free].T)
                 if np.count_nonzero(free) > jacobian.shape[0] else np.inf)
    if 10 * SINGULAR * condition < 1e-5:
        basis = np.linalg.svd(jacobian[:, free])[2][jacobian.shape[0]:].T
        projection = np.zeros(7)
        projection[free] = basis @ (basis.T @ goal[free])
        scale = delta @ projection / max(projection @ projection, 1e-300)
        tolerance = (1e-8 + 10 * SINGULAR * condition) * (1 + np.linalg.norm(goal))
        # Along a projection of rounding size (J nearly holds the goal), delta's rounding
        # errors alone move the scale: they are held to the tolerance, not to the projection.
        slack = tolerance / max(np.linalg.norm(projection), 1e-300)
        assert -1e-9 - slack <= scale <= 1 + 1e-9 + slack
        assert np.allclose(delta, scale * projection, atol=tolerance)
    assert np.sum((delta - goal) ** 2) <= np.sum(goal ** 2) + 1e-12


def halved(primary, delta, rest, reference, lower, upper, scale):
    """Return (trial, scale): the plain halving from ``scale`` until a trial is closer."""
    while scale >= MIN_SCALE:
        trial = np.clip(primary + scale * delta, lower, upper)
        if np.sum((trial - rest) ** 2) < reference:
            return trial, scale
        scale *= 0.5
    return None, scale


@settings(max_examples=300, deadline=None)
@given(qp_problems(), st.booleans(), st.sampled_from([1.0, 1e-4, 1e-7]), st.integers(0, 3))
def test_a_stage_takes_the_first_halving_that_is_closer_to_the_rest(problem, relative, near,
                                                                    shrinks):
    """Skipping the scales that are farther for certain changes neither the trial nor the scale."""
    jacobian, q, trial, lower, upper, held, rest, gain = problem
    # A primary trial near q + gain (rest - q), shifted with its box: a posture step ~near
    # against distances ~1, so that some halvings differ from the reference by little.
    shift = q + gain * (rest - q) + near * (trial - q) - trial
    trial, lower, upper = trial + shift, lower + shift, upper + shift
    posture = Posture(rest, gain, relative=relative, shorten=True)
    stage = PostureStage(posture)
    proposed = stage.propose(jacobian, q, trial, held, lower, upper)
    delta = posture.step(jacobian, q, trial, held, lower, upper)
    if delta @ delta < MIN_POSTURE_STEP ** 2:
        assert proposed is None
        return
    reference = np.sum(((trial if relative else q) - rest) ** 2)
    expected, scale = halved(trial, delta, rest, reference, lower, upper, 1.0)
    for _ in range(shrinks + 1):
        assert (proposed is None and expected is None) or proposed.tobytes() == expected.tobytes()
        assert stage.scale == scale
        proposed = stage.shrink()
        expected, scale = halved(trial, delta, rest, reference, lower, upper, 0.5 * scale)


@slow
@given(configurations, methods, weights, orientation, st.sampled_from([0.001, 0.01]))
def test_a_converged_period_stays_converged_and_its_cost_rises_only_below_the_floor(
        q, method, weight, orientation_weight, dt):
    pose = ARM.pose(q)
    rotation = pose[:3, :3] if orientation_weight else None
    ik = ActiveSetIK(ARM, posture_settings(method, weight, orientation_weight))
    period = ik.step_period(q, pose[:3, 3], dt, rotation)
    assert period.converged
    assert period.position_error <= ik.settings.position_tolerance
    floor = COST_FLOOR * ik.settings.position_tolerance ** 2
    assert (cost(period.q, pose[:3, 3], rotation, orientation_weight)
            <= max(cost(q, pose[:3, 3], rotation, orientation_weight), floor) + 1e-18)


# The packaged acceleration limits (4-25 rad/s^2), under which a posture step changes the
# velocity budget of the periods that follow it.
ACCELERATION_LIMITED = ARM.with_limits(acceleration_limits=[4.0, 4.0, 8.0, 8.0, 25.1, 25.1, 25.1])


@slow
@given(configurations, configurations, methods, weights, orientation,
       st.sampled_from([0.001, 0.01]), st.booleans(), st.sampled_from(['tolerance', 'continuous']),
       st.lists(st.floats(-0.5, 0.5), min_size=7, max_size=7).map(np.array))
def test_a_period_that_does_not_meet_its_target_is_the_same_as_without_the_posture(
        q, q_target, method, weight, orientation_weight, dt, limited, period_stop, velocity):
    arm = ACCELERATION_LIMITED if limited else ARM
    pose = arm.pose(q_target)
    rotation = pose[:3, :3] if orientation_weight else None
    config = posture_settings(method, weight, orientation_weight, max_iterations=30,
                              period_stop=period_stop)
    previous = velocity * arm.velocity_limits if limited else None
    on = ActiveSetIK(arm, config).step_period(q, pose[:3, 3], dt, rotation, velocity=previous)
    off = ActiveSetIK(arm, dataclasses.replace(config, posture_weight=0.0)).step_period(
        q, pose[:3, 3], dt, rotation, velocity=previous)
    assert on.converged == off.converged
    if not off.converged:         # no posture step: the same steps, bit for bit
        assert on.q.tobytes() == off.q.tobytes() and on.iterations == off.iterations
    else:       # one posture step from where off ends, corrected, or none
        assert on.position_error <= config.position_tolerance
        floor = COST_FLOOR * config.position_tolerance ** 2
        assert (cost(on.q, pose[:3, 3], rotation, orientation_weight)
                <= max(cost(off.q, pose[:3, 3], rotation, orientation_weight), floor) + 1e-18)


@slow
@given(configurations, configurations, methods, weights, orientation)
def test_the_primary_cost_never_rises_within_a_period(q, q_target, method, weight,
                                                      orientation_weight):
    pose = ARM.pose(q_target)
    rotation = pose[:3, :3] if orientation_weight else None
    config = posture_settings(method, weight, orientation_weight)
    previous = cost(q, pose[:3, 3], rotation, orientation_weight)
    # Iterate k of a period is step_period(max_iterations=k), from the same start.
    for k in range(1, 15):
        ik = ActiveSetIK(ARM, dataclasses.replace(config, max_iterations=k))
        period = ik.step_period(q, pose[:3, 3], 0.05, rotation)
        now = cost(period.q, pose[:3, 3], rotation, orientation_weight)
        assert now <= previous + 1e-14
        previous = now


@slow
@given(configurations, st.lists(configurations, min_size=2, max_size=2), methods, weights,
       orientation, st.sampled_from([0.001, 0.01]))
def test_tracked_periods_keep_every_limit(seed, ends, method, weight, orientation_weight, dt):
    path = np.linspace(ARM.position(ends[0]), ARM.position(ends[1]), 15)
    rotations = np.repeat(ARM.pose(ends[0])[None, :3, :3], 15, axis=0)
    ik = ActiveSetIK(ARM, posture_settings(method, weight, orientation_weight,
                                           max_iterations=50))
    track = ik.track(path, dt, seed, rotations)
    previous = np.clip(seed, ARM.lower, ARM.upper)
    for q in track.q:
        assert np.all(q >= ARM.lower) and np.all(q <= ARM.upper)
        # The motion over each period, recomputed here, within the velocity limits.
        assert np.all(np.abs(q - previous) <= ARM.velocity_limits * dt * (1 + 1e-12) + 1e-15)
        previous = q


@slow
@given(configurations, configurations, orientation)
# Found by hypothesis: a cost rise after a primary-only trial at a converged point, with no
# posture step proposed there, once shrank a posture step that did not exist.
@example(ARM.lower + (np.array([0.75, 0, 0, 0, 0, 0, 1]) * 0.9 + 1) / 2 * (ARM.upper - ARM.lower),
         ARM.lower + (np.array([0, 0.125, 0, 0, 0, 0, 1]) * 0.9 + 1) / 2 * (ARM.upper - ARM.lower),
         1.0)
def test_solve_reaches_what_it_reaches_without_the_posture_closer_to_the_rest(
        seed, q_target, orientation_weight):
    pose = ARM.pose(q_target)
    rotation = pose[:3, :3] if orientation_weight else None
    plain = SolverSettings(method='coupled', orientation_weight=orientation_weight,
                           max_iterations=300)
    without = ActiveSetIK(ARM, plain).solve(pose[:3, 3], seed, rotation)
    ik = ActiveSetIK(ARM, dataclasses.replace(plain, posture_weight=0.3, rest_positions=REST))
    result = ik.solve(pose[:3, 3], seed, rotation)
    assert result.converged == without.converged
    if result.converged:
        assert result.position_error <= plain.position_tolerance
        assert np.linalg.norm(result.q - HOME) <= np.linalg.norm(without.q - HOME) + 1e-9
        assert np.all(result.q >= ARM.lower) and np.all(result.q <= ARM.upper)
    # Deterministic: a fresh solver gives the same answer, bit for bit.
    again = ActiveSetIK(ARM, ik.settings).solve(pose[:3, 3], seed, rotation)
    assert again.q.tobytes() == result.q.tobytes() and again.iterations == result.iterations


def test_a_posture_track_repeats_bit_for_bit():
    angles = np.linspace(0, 2 * np.pi, 100)
    path = ARM.position(HOME) + 0.1 * np.column_stack(
        [np.zeros_like(angles), np.sin(angles), np.cos(angles) - 1])
    runs = [ActiveSetIK(ARM, posture_settings()).track(path, 0.01, HOME) for _ in range(2)]
    assert runs[0].q.tobytes() == runs[1].q.tobytes()


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.floats(-3.0, 3.0), methods)
def test_joint_7_settles_to_its_rest_value_on_a_position_target(start_7, method):
    q = HOME.copy()
    q[6] = start_7
    target = ARM.position(HOME)
    ik = ActiveSetIK(ARM, posture_settings(method, weight=0.2))
    for _ in range(300):
        period = ik.step_period(q, target, 0.01)
        assert period.position_error <= ik.settings.position_tolerance
        q = period.q
    assert abs(q[6] - HOME[6]) < 1e-6
    # Without the posture, joint 7 never moves for a position target.
    plain = ActiveSetIK(ARM, dataclasses.replace(ik.settings, posture_weight=0.0))
    assert plain.step_period(HOME + np.eye(7)[6] * start_7, target, 0.01).q[6] == start_7


def test_repeated_laps_return_to_the_same_configuration():
    angles = np.linspace(0, 2 * np.pi, 401)[:-1]
    centre = np.array([0.6, 0.0, 0.5])
    lap = centre + 0.2 * np.column_stack([np.zeros_like(angles), np.sin(angles),
                                          np.cos(angles)])
    start = ActiveSetIK(ARM, SolverSettings(method='coupled', position_tolerance=1e-7)).solve(
        lap[0], HOME).q
    laps = np.tile(lap, (6, 1))
    free = ActiveSetIK(ARM, SolverSettings(method='coupled')).track(laps, 0.01, start)
    rested = dataclasses.replace(posture_settings(), rest_positions=tuple(start))
    held = ActiveSetIK(ARM, rested).track(laps, 0.01, start)
    drift = np.degrees(np.abs(free.q[400 * 5] - free.q[400]).max())
    settled = np.degrees(np.abs(held.q[400 * 5] - held.q[400]).max())
    assert drift > 1.0 and settled < 0.1
    assert held.position_error.max() <= 1e-4


def test_invalid_posture_settings_raise_config_error():
    for changes in ({'posture_weight': -0.1}, {'posture_weight': 1.5},
                    {'rest_positions': (0.0, float('nan'))}):
        with pytest.raises(ConfigError):
            SolverSettings(**changes)
    ik = ActiveSetIK(ARM, SolverSettings(posture_weight=0.5, rest_positions=(0.0, 0.0)))
    with pytest.raises(ConfigError, match='rest_positions must have 7 values'):
        ik.step_period(HOME, ARM.position(HOME), 0.01)


def test_without_rest_positions_the_rest_is_the_middle_of_the_limits():
    q = HOME.copy()
    q[6] = 1.0
    ik = ActiveSetIK(ARM, SolverSettings(method='coupled', posture_weight=1.0))
    result = ik.solve(ARM.position(HOME), q)
    assert result.converged and abs(result.q[6]) < 1e-6


def test_a_rounding_sized_part_at_a_bound_does_not_block_a_period_step():
    """A joint at its window's edge that the projection leaves still (to rounding) is no block."""
    jacobian = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
    q = trial = np.ones(4)
    rest = q + np.array([0.5, 0.0, 0.0, 1e-3])
    upper = trial + np.array([1.0, 1.0, 1.0, 0.0])       # joint 4 at the top of its window
    step = Posture(rest, 0.1, relative=True, shorten=True).step(jacobian, q, trial, None,
                                                                trial - 1.0, upper)
    assert step[0] == pytest.approx(0.05)
    np.testing.assert_allclose(step[1:], 0.0, atol=1e-15)

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""ActiveSetIK: limits always hold, the cost never rises, reachable targets are reached."""

import dataclasses

from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
from pa10_active_set_ik import ActiveSetIK, ArmModel, Case, IKResult, PeriodBudget, \
    SolverSettings
from pa10_active_set_ik.ik import loop, solver
from pa10_active_set_ik.ik.settings import DEFAULT_ORIENTATION_WEIGHT
import pytest

HOME = np.array([0.0, 0.5, 0.0, 1.2, 0.0, 0.5, 0.0])
ARM = ArmModel.from_urdf()


def iterates(ik, target, seed, count, rotation=None):
    """Yield the first ``count`` iterates of a solve: iterate k is solve(max_iterations=k)."""
    base = ik.settings
    for k in range(1, count + 1):
        ik.settings = dataclasses.replace(base, max_iterations=k)
        yield ik.solve(target, seed, rotation)
    ik.settings = base


def cost(arm, q, target):
    error = arm.position(q) - target
    return 0.5 * error @ error


configurations = st.lists(st.floats(-1, 1), min_size=7, max_size=7).map(
    lambda u: ARM.lower + (np.array(u) + 1) / 2 * (ARM.upper - ARM.lower))
points = st.lists(st.floats(-1.6, 1.6), min_size=3, max_size=3).map(np.array)
solver_settings = st.builds(
    SolverSettings, method=st.just('paper'), q_gain=st.floats(0.05, 5),
    learning_rate=st.floats(0.05, 1.0),
    max_step=st.one_of(st.none(), st.floats(0.01, 1.0)),
    orientation_weight=st.sampled_from([0.0, 0.1, 1.0]))
rotations = st.lists(st.floats(-1, 1), min_size=7, max_size=7).map(
    lambda u: ARM.pose(ARM.lower + (np.array(u) + 1) / 2 * (ARM.upper - ARM.lower))[:3, :3])


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(points, configurations, solver_settings, rotations)
def test_every_iterate_is_inside_the_limits_and_the_cost_never_rises(
        target, seed, config, rotation):
    ik = ActiveSetIK(ARM, config)
    weight = config.orientation_weight or DEFAULT_ORIENTATION_WEIGHT   # a rotation is given
    previous = np.inf
    for result in iterates(ik, target, seed, 25, rotation):
        assert np.all(result.q >= ARM.lower) and np.all(result.q <= ARM.upper)
        total = cost(ARM, result.q, target) + 0.5 * weight * result.orientation_error ** 2
        assert total <= previous + 1e-12
        previous = total


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(points, configurations, solver_settings)
def test_unconstrained_cost_never_rises(target, seed, config):
    ik = ActiveSetIK(ARM, dataclasses.replace(config, enforce_limits=False,
                                              orientation_weight=0.0))
    costs = [cost(ARM, r.q, target) for r in iterates(ik, target, seed, 25)]
    assert all(b <= a + 1e-12 for a, b in zip(costs, costs[1:]))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(points, min_size=2, max_size=2), configurations,
       st.sampled_from([0.001, 0.01, 0.05]), st.floats(0.05, 2.0))
def test_tracked_periods_respect_position_and_velocity_limits(ends, seed, dt, q_gain):
    path = np.linspace(ends[0], ends[1], 30)
    ik = ActiveSetIK(ARM, SolverSettings(method='paper', q_gain=q_gain, max_iterations=50))
    track = ik.track(path, dt, seed)
    assert np.all(track.q >= ARM.lower) and np.all(track.q <= ARM.upper)
    assert np.all(np.abs(track.velocity) <= ARM.velocity_limits + 1e-12)
    steps = np.diff(np.vstack([np.clip(seed, ARM.lower, ARM.upper), track.q]), axis=0)
    np.testing.assert_allclose(steps / dt, track.velocity, atol=1e-9)


def reachable_targets(count, seed=2026):
    rng = np.random.default_rng(seed)
    configurations = rng.uniform(ARM.lower, ARM.upper, size=(count, ARM.n))
    return configurations, np.array([ARM.position(q) for q in configurations])


def test_reaches_random_reachable_targets():
    _, targets = reachable_targets(500)
    ik = ActiveSetIK(ARM, SolverSettings(method='paper', max_iterations=20000))
    results = [ik.solve(target, HOME) for target in targets]
    errors = np.array([np.linalg.norm(ARM.position(r.q) - t) for r, t in zip(results, targets)])
    success = np.mean(errors <= 1e-4)
    print(f'paper method, q=1, eta=0.5: {success:.1%} of 500 targets within 1e-4 m, '
          f'median {np.median([r.iterations for r in results]):.0f} iterations')
    assert success >= 0.99
    assert all(r.converged == (e <= 1e-4) for r, e in zip(results, errors))


def test_reaches_random_reachable_poses():
    configurations, _ = reachable_targets(60, seed=11)
    ik = ActiveSetIK(ARM, SolverSettings(method='paper', orientation_weight=0.3,
                                         max_iterations=20000, q_gain=0.5, learning_rate=1.0))
    reached = 0
    for q_true in configurations:
        pose = ARM.pose(q_true)
        result = ik.solve(pose[:3, 3], HOME, pose[:3, :3])
        achieved = ARM.pose(result.q)
        angle = np.arccos(np.clip((np.trace(achieved[:3, :3].T @ pose[:3, :3]) - 1) / 2, -1, 1))
        ok = np.linalg.norm(achieved[:3, 3] - pose[:3, 3]) <= 1e-4 and angle <= 1e-3
        assert ok == result.converged
        reached += ok
    assert reached >= 0.9 * len(configurations)


def test_unconstrained_mode_ignores_the_limits():
    narrow = ARM.with_limits(lower=np.full(7, -0.2), upper=np.full(7, 0.2))
    q_far = np.array([0.6, 0.8, 0.0, 0.9, 0.0, 0.4, 0.0])
    target = ARM.position(q_far)
    paper = SolverSettings(method='paper', max_iterations=20000)
    free = ActiveSetIK(narrow, dataclasses.replace(paper, enforce_limits=False))
    unconstrained = free.solve(target, np.zeros(7))
    assert unconstrained.converged
    assert not narrow.within_limits(unconstrained.q)
    constrained = ActiveSetIK(narrow, paper).solve(target, np.zeros(7))
    assert not constrained.converged
    assert narrow.within_limits(constrained.q)
    assert constrained.position_error > 0.1


def test_unreachable_target_ends_at_the_closest_point():
    ik = ActiveSetIK(ARM, SolverSettings(method='paper', max_iterations=5000))
    target = np.array([3.0, 0.0, 0.5])
    result = ik.solve(target, HOME)
    assert not result.converged and result.status in ('stalled', 'max_iterations')
    assert ARM.within_limits(result.q)
    # Fully stretched towards the target: 1.317 m - 0.317 m of shoulder height, roughly.
    reach = np.linalg.norm(ARM.position(result.q) - [0, 0, 0.317])
    assert reach == pytest.approx(1.0, abs=1e-3)
    assert result.position_error == pytest.approx(np.linalg.norm(ARM.position(result.q) - target))


def test_seed_outside_the_limits_is_clamped_and_reported():
    ik = ActiveSetIK(ARM)
    seed = HOME.copy()
    seed[1] = 2.5
    result = ik.solve(ARM.position(HOME), seed)
    assert result.seed_clamped and ARM.within_limits(result.q)
    assert not ik.solve(ARM.position(HOME), HOME).seed_clamped


def test_time_budget_stops_the_solve():
    ik = ActiveSetIK(ARM, SolverSettings(max_iterations=10 ** 9, time_budget=0.002))
    result = ik.solve([3.0, 3.0, 3.0], HOME)
    assert result.status in ('time_budget', 'stalled')


@given(st.integers(0, 40), st.sampled_from(['coupled', 'paper']))
def test_should_stop_ends_a_solve_before_the_next_iteration(allowed, method):
    asked = []

    def should_stop():                  # true once ``allowed`` iterations have started
        asked.append(None)
        return len(asked) > allowed

    ik = ActiveSetIK(ARM, SolverSettings(method=method, max_iterations=10 ** 9))
    result = ik.solve([3.0, 3.0, 3.0], HOME, should_stop=should_stop)     # unreachable
    assert result.status == 'interrupted' and not result.converged
    assert result.iterations <= allowed
    assert ARM.within_limits(result.q)


def test_should_stop_ends_every_remaining_period_of_a_track():
    ik = ActiveSetIK(ARM, SolverSettings(method='paper'))
    targets = np.linspace([0.3, 0.2, 0.6], [0.5, -0.2, 0.4], 50)
    track = ik.track(targets, 0.01, HOME, budget=PeriodBudget(should_stop=lambda: True))
    assert np.all(track.iterations == 0) and np.all(track.q == HOME)


@pytest.mark.parametrize('method', ['coupled', 'paper'])
def test_track_and_periods_take_the_compute_budget_of_step_period(method):
    """A budget spent before the first iteration: every period holds, as in step_period."""
    ik = ActiveSetIK(ARM, SolverSettings(method=method))
    targets = np.linspace([0.3, 0.2, 0.6], [0.5, -0.2, 0.4], 20)
    spent = ik.track(targets, 0.01, HOME, budget=PeriodBudget(1e-12))
    assert np.all(spent.iterations == 0) and np.all(spent.q == HOME)
    periods = ik.periods(targets, 0.01, HOME, budget=PeriodBudget(1e-12))
    assert all(p.status == 'time_budget' for p in periods)
    assert np.all(ik.track(targets, 0.01, HOME, budget=PeriodBudget(1.0)).iterations > 0)


def angle_between(a, b):
    """Return the rotation angle from a to b, from the trace (independent of the solver)."""
    return float(np.arccos(np.clip((np.trace(a.T @ b) - 1) / 2, -1, 1)))


@pytest.mark.parametrize('method', ['coupled', 'paper'])
def test_an_orientation_given_with_orientation_weight_0_counts(method):
    """With the default weight 0 a given orientation is weighted, never ignored."""
    configurations, _ = reachable_targets(12, seed=5)
    ik = ActiveSetIK(ARM, SolverSettings(method=method, max_iterations=3000))
    assert ik.settings.orientation_weight == 0.0
    converged = 0
    for q_true in configurations:
        pose = ARM.pose(q_true)
        result = ik.solve(pose[:3, 3], HOME, pose[:3, :3])
        achieved = ARM.pose(result.q)
        angle = angle_between(achieved[:3, :3], pose[:3, :3])
        assert result.orientation_error == pytest.approx(angle, abs=1e-6)
        assert result.converged == (np.linalg.norm(achieved[:3, 3] - pose[:3, 3]) <= 1e-4
                                    and angle <= 1e-3)
        converged += result.converged
    assert converged >= (11 if method == 'coupled' else 8)
    # Streamed: every period reports its orientation error, and converges only within it.
    path = np.array([ARM.pose(HOME + s * np.array([0.2, 0.1, -0.1, 0.2, 0.3, -0.2, 0.4]))
                     for s in np.linspace(0.0, 1.0, 60)])
    track = ik.track(path[:, :3, 3], 0.01, HOME, path[:, :3, :3])
    angles = [angle_between(ARM.pose(q)[:3, :3], pose[:3, :3]) for q, pose in zip(track.q, path)]
    np.testing.assert_allclose(track.orientation_error, angles, atol=1e-6)
    assert np.all(np.array(angles)[track.converged] <= 1e-3)
    assert track.converged[-1]


@pytest.mark.parametrize('target, seed, message', [
    ([0, 0, np.nan], HOME, 'target position must be finite'),
    ([0, 0, np.inf], HOME, 'target position must be finite'),
    ([0, 0], HOME, 'target position must have 3 values'),
    ([0.3, 0, 0.5], HOME[:6], 'seed must have 7 values'),
    ([0.3, 0, 0.5], np.full(7, np.nan), 'seed must be finite'),
])
def test_bad_input_is_rejected(target, seed, message):
    with pytest.raises(ValueError, match=message):
        ActiveSetIK(ARM).solve(target, seed)


def test_bad_orientation_and_settings_are_rejected():
    ik = ActiveSetIK(ARM, SolverSettings(orientation_weight=1.0))
    with pytest.raises(ValueError, match='rotation matrix'):
        ik.solve([0.3, 0, 0.5], HOME, np.ones((3, 3)))
    with pytest.raises(ValueError, match='finite 3x3'):
        ik.solve([0.3, 0, 0.5], HOME, np.full((3, 3), np.nan))
    for bad in ({'learning_rate': 0}, {'learning_rate': 1.5}, {'q_gain': -1},
                {'q_gain': (1.0, np.nan)}, {'max_iterations': 0}, {'method': 'magic'},
                {'position_tolerance': 0}, {'orientation_weight': -1}, {'time_budget': 0}):
        with pytest.raises(ValueError):
            SolverSettings(**bad)
    with pytest.raises(ValueError, match='q_gain must be one value or 7'):
        ActiveSetIK(ARM, SolverSettings(method='paper', q_gain=(1.0, 2.0))).solve(
            [0.3, 0, 0.5], HOME)


def test_joint_seven_moves_only_with_orientation():
    target = ARM.position(np.array([0.3, 0.7, -0.2, 1.0, 0.4, 0.6, 1.0]))
    paper = SolverSettings(method='paper')
    position_only = ActiveSetIK(ARM, paper).solve(target, HOME)
    assert abs(position_only.q[6] - HOME[6]) < 1e-12    # c_7 = 0: tip on joint 7's axis
    pose = ARM.pose(np.array([0.3, 0.7, -0.2, 1.0, 0.4, 0.6, 1.0]))
    with_orientation = ActiveSetIK(ARM, dataclasses.replace(paper, orientation_weight=1.0)
                                   ).solve(pose[:3, 3], HOME, pose[:3, :3])
    assert abs(with_orientation.q[6] - HOME[6]) > 1e-3


def test_velocity_budget_is_shared_by_the_inner_iterations():
    ik = ActiveSetIK(ARM, SolverSettings(method='paper', max_iterations=1000))
    far = ARM.position(np.array([1.0, 0.2, 0.0, 0.5, 0.0, 0.2, 0.0]))
    period = ik.step_period(HOME, far, 0.01)
    assert period.iterations > 1
    assert np.all(np.abs(period.q - HOME) <= ARM.velocity_limits * 0.01 + 1e-15)
    assert np.any(np.isclose(np.abs(period.velocity), ARM.velocity_limits))
    assert not period.converged and period.status == 'velocity_limited'


ACCELERATIONS = np.array([3.0, 3.0, 6.0, 6.0, 12.0, 12.0, 12.0])
DECELERATIONS = 2.0 * ACCELERATIONS


def within_acceleration(v0, v1, dt, acceleration=ACCELERATIONS, deceleration=DECELERATIONS):
    """Independently: deceleration bounds a joint slowing down, the acceleration all else."""
    # Slowing down includes stopping: a velocity of rounding size past zero is a stop.
    slowing = ((v0 * v1 >= 0.0) | (np.abs(v1) < 1e-9)) & (np.abs(v1) <= np.abs(v0))
    limit = np.where(slowing, deceleration, acceleration) * dt
    return bool(np.all(np.abs(v1 - v0) <= limit * (1 + 1e-9) + 1e-12))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(configurations, st.lists(points, min_size=4, max_size=4),
       st.sampled_from(['paper', 'coupled']), st.sampled_from(['tolerance', 'continuous']),
       st.sampled_from([1e-3, 1e-2]))
def test_step_period_keeps_position_velocity_and_acceleration_limits(
        q0, goals, method, stop, dt):
    """Changing goals from rest: every period is inside all three limits, by differences."""
    arm = ARM.with_limits(acceleration_limits=ACCELERATIONS,
                          deceleration_limits=DECELERATIONS)
    ik = ActiveSetIK(arm, SolverSettings(method=method, period_stop=stop, max_iterations=50))
    q, v = q0, np.zeros(7)
    for goal in goals:
        for _ in range(15):
            result = ik.step_period(q, goal, dt, velocity=v)
            v1 = (result.q - q) / dt
            assert np.all(result.q >= arm.lower) and np.all(result.q <= arm.upper)
            assert np.all(np.abs(v1) <= arm.velocity_limits * (1 + 1e-9))
            assert within_acceleration(v, v1, dt)
            q, v = result.q, v1
    track = ik.track(goals, dt, q, velocity0=v)
    velocities = np.diff(np.vstack((q, track.q)), axis=0) / dt
    assert np.array_equal(track.velocity[-1], np.zeros(7))       # ends at rest
    for before, after in zip(np.vstack((v, velocities[:-1])), velocities):
        assert within_acceleration(before, after, dt)


def test_acceleration_limits_ramp_up_and_stop_at_a_step_target():
    """From rest to a target 0.3 m away: ramps within the limits, arrives and is at rest."""
    arm = ARM.with_limits(acceleration_limits=ACCELERATIONS)
    ik = ActiveSetIK(arm, SolverSettings(method='coupled', period_stop='continuous'))
    target = arm.position(HOME) + np.array([0.0, 0.3, 0.0])
    q, v = HOME, np.zeros(7)
    for _ in range(300):
        result = ik.step_period(q, target, 0.01, velocity=v)
        assert within_acceleration(v, result.velocity, 0.01, ACCELERATIONS, ACCELERATIONS)
        q, v = result.q, result.velocity
    assert result.position_error < 1e-3 and np.abs(v).max() < 1e-3


@pytest.mark.parametrize('method', ['coupled', 'paper'])
@pytest.mark.parametrize('dt', [1e-3, 1e-2])
def test_cases_tell_the_acceleration_window_from_the_velocity_limit(method, dt):
    """Ramping up and cruising: a held joint is ACCELERATION below its velocity limit only."""
    arm = ARM.with_limits(acceleration_limits=ACCELERATIONS)
    far = arm.position(HOME) + np.array([0.0, 0.5, 0.0])
    ik = ActiveSetIK(arm, SolverSettings(method=method, period_stop='continuous'))
    q, v, seen = HOME, np.zeros(7), set()
    for _ in range(int(round(0.6 / dt))):
        period = ik.step_period(q, far, dt, velocity=v)
        speed = np.abs(period.velocity) / arm.velocity_limits
        if period.status == 'velocity_limited':     # the last step ended at its held bounds
            if method == 'coupled':                 # (the paper's take eta of the way there)
                assert np.all(speed[period.cases == Case.VELOCITY] >= 1.0 - 1e-9)
            # Held by the window or a braking bound: inside the velocity limit, and the window
            # (checked independently) holds every joint.
            assert np.all(speed[period.cases == Case.ACCELERATION] < 1.0)
            assert within_acceleration(v, period.velocity, dt, ACCELERATIONS, ACCELERATIONS)
        seen.update(period.cases.tolist())
        q, v = period.q, period.velocity
    assert {Case.ACCELERATION, Case.VELOCITY} <= seen
    free = ActiveSetIK(ARM, SolverSettings(method=method)).step_period(HOME, far, dt)
    assert Case.ACCELERATION not in free.cases.tolist()     # without acceleration limits


@pytest.mark.parametrize('dt', [1e-3, 1e-2])
def test_paper_periods_held_by_acceleration_limits_end_by_their_gain(monkeypatch, dt):
    """Ramping up to a far target: each period ends long before max_iterations, as good."""
    arm = ARM.with_limits(acceleration_limits=ACCELERATIONS)
    far = arm.position(HOME) + np.array([0.0, 0.3, 0.0])
    settings = SolverSettings(method='paper', period_stop='continuous', max_iterations=1000)

    def ramp():
        q, v, periods = HOME, np.zeros(7), []
        for _ in range(10):
            periods.append(ActiveSetIK(arm, settings).step_period(q, far, dt, velocity=v))
            q, v = periods[-1].q, periods[-1].velocity
        return periods

    held = ramp()
    assert all(p.status == 'velocity_limited' and p.iterations < 200 for p in held)
    monkeypatch.setattr(loop, 'PERIOD_GAIN', 0.0)       # the paper's rule: on to the limit
    full = ramp()
    assert all(p.iterations == 1000 for p in full)
    for short, long in zip(held, full):
        assert short.position_error ** 2 - long.position_error ** 2 <= 1e-3 * (
            long.position_error ** 2)


@pytest.mark.parametrize('method', ['coupled', 'paper'])
@pytest.mark.parametrize('accelerations', [np.full(7, np.inf), ACCELERATIONS])
def test_continuous_tracking_moves_every_period_at_the_paths_speed(method, accelerations):
    """A slow line, 0.2 mm per 10 ms period: the tolerance (1 mm) must not stop the arm."""
    arm = ARM.with_limits(acceleration_limits=accelerations)
    start = arm.position(HOME)
    path = start + np.arange(1, 201)[:, None] * np.array([2e-4, 0.0, 0.0])
    ik = ActiveSetIK(arm, SolverSettings(method=method, position_tolerance=1e-3,
                                         period_stop='continuous'))
    track = ik.track(path, 0.01, HOME, come_to_rest=False)
    tips = np.array([arm.position(q) for q in np.vstack((HOME, track.q))])
    speed = np.linalg.norm(np.diff(tips, axis=0), axis=1) / 0.01
    assert np.mean(~np.diff(np.vstack((HOME, track.q)), axis=0).any(axis=1)) <= 0.01
    assert np.all(np.abs(speed[20:] / 0.02 - 1.0) <= 0.1)       # once up to speed
    tolerance_rule = ActiveSetIK(arm, SolverSettings(method=method, position_tolerance=1e-3))
    assert track.position_error.max() <= tolerance_rule.track(
        path, 0.01, HOME, come_to_rest=False).position_error.max() + 1e-9


def test_acceleration_limits_with_orientation_weighted_point_and_pose_targets():
    """A point target while orientation is weighted has 3 task rows; a pose target 6."""
    arm = ARM.with_limits(acceleration_limits=ACCELERATIONS)
    ik = ActiveSetIK(arm, SolverSettings(method='coupled', orientation_weight=0.5,
                                         period_stop='continuous'))
    goal = arm.pose(HOME + 0.3)
    q, v = HOME, None
    for rotation in (None, goal[:3, :3]):
        for _ in range(400):
            result = ik.step_period(q, goal[:3, 3], 0.01, rotation, velocity=v)
            q, v = result.q, result.velocity
        assert result.converged


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 6), st.booleans(), st.floats(1e-6, 0.1), points, configurations,
       st.booleans())
def test_a_joint_that_starts_beyond_its_limit_moves_only_back_inside(joint, above, excess,
                                                                     target, start, limited):
    """A measured state a hair beyond a limit: never clamped (a jump), never further out."""
    arm = ARM.with_limits(acceleration_limits=np.full(7, 8.0)) if limited else ARM
    q = start.copy()
    q[joint] = arm.upper[joint] + excess if above else arm.lower[joint] - excess
    ik = ActiveSetIK(arm, SolverSettings())
    velocity = np.zeros(7)
    for _ in range(5):
        result = ik.step_period(q, target, 0.01, velocity=velocity)
        # Never farther out than it was; once back inside, inside.
        if above:
            assert result.q[joint] <= max(q[joint], arm.upper[joint])
        else:
            assert result.q[joint] >= min(q[joint], arm.lower[joint])
        others = np.delete(np.arange(7), joint)
        assert np.all(result.q[others] >= arm.lower[others])
        assert np.all(result.q[others] <= arm.upper[others])
        assert np.all(np.abs(result.velocity) <= arm.velocity_limits * (1 + 1e-9))
        q, velocity = result.q, result.velocity


@pytest.mark.parametrize('restarts', [0, 2])
def test_a_solves_result_is_the_frozen_dataclass_its_init_would_build(restarts):
    run = loop.Run(HOME.copy(), np.zeros(7, np.int8), loop.Status.STALLED, 4, 1, 0.25, 0.5)
    result = solver._result(run, True, restarts)
    expected = IKResult(run.q, False, 0.25, 0.5, 4, loop.Status.STALLED, 1, True, run.cases,
                        restarts)
    assert vars(result) == vars(expected)       # every field, in the same order
    assert list(vars(result)) == [field.name for field in dataclasses.fields(IKResult)]
    assert repr(result) == repr(expected)
    with pytest.raises(dataclasses.FrozenInstanceError):
        result.iterations = 0       # type: ignore[misc]

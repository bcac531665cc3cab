# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""ActiveSetIK with method='coupled': limits hold, the cost never rises, answers repeat."""

import dataclasses
import itertools

from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
from pa10_active_set_ik import ActiveSetIK, ArmModel, Case, SolverSettings, Status
from pa10_active_set_ik.ik import loop, solver
from pa10_active_set_ik.ik.bounds import StepBounds
from pa10_active_set_ik.ik.coupled_rule import CoupledRule
from pa10_active_set_ik.ik.settings import DEFAULT_ORIENTATION_WEIGHT
from pa10_active_set_ik.ik.target import checked_target
from pa10_active_set_ik_demo.paper_tasks import CIRCLE_CENTRE, CIRCLE_HEIGHT, CIRCLE_RADIUS, Run, \
    SLOW, start_configuration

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
        cost = total_cost(result, target,   # a rotation is given: 0 weighs it by the default
                          config.orientation_weight or DEFAULT_ORIENTATION_WEIGHT)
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


@given(st.binary(min_size=4, max_size=200).filter(lambda key: len(key) % 4 == 0))
def test_restart_seeds_repeat_for_a_request_and_stay_in_the_middle_of_the_ranges(key):
    bounded, seed = np.zeros(ARM.n, bool), np.zeros(ARM.n)
    first = itertools.islice(solver.restart_seeds(key, ARM.lower, ARM.upper, bounded, seed), 20)
    again = itertools.islice(solver.restart_seeds(key, ARM.lower, ARM.upper, bounded, seed), 20)
    other = next(solver.restart_seeds(key + b'\x01\x00\x00\x00', ARM.lower, ARM.upper,
                                      bounded, seed))
    middle, half = 0.5 * (ARM.upper + ARM.lower), 0.5 * (ARM.upper - ARM.lower)
    seeds = [q.tolist() for q in first]
    assert seeds == [q.tolist() for q in again]
    assert len({tuple(q) for q in seeds}) == 20 and not np.array_equal(other, seeds[0])
    assert np.all(np.abs(np.array(seeds) - middle) <= solver.RESTART_SPAN * half)
    unbounded, seed = np.arange(ARM.n) % 2 == 1, np.full(ARM.n, 20.0)   # a few turns out
    wide = np.array(list(itertools.islice(solver.restart_seeds(key, ARM.lower, ARM.upper,
                                                               unbounded, seed), 200)))
    assert np.all(np.abs(wide - middle)[:, ~unbounded] <= solver.RESTART_SPAN * half[~unbounded])
    assert np.all(np.abs(wide - seed)[:, unbounded] <= np.pi)


@given(st.binary(min_size=4, max_size=200).filter(lambda key: len(key) % 4 == 0))
def test_restart_seeds_cover_each_joints_span_evenly_from_the_first_ones_on(key):
    # Joint i's first p_i seeds (p_i the i-th prime) fall one in each p_i-th of its span;
    # the first joint's first 16, one in each sixteenth. iid seeds do so rarely.
    bounded, seed = np.zeros(ARM.n, bool), np.zeros(ARM.n)
    seeds = np.array(list(itertools.islice(solver.restart_seeds(key, ARM.lower, ARM.upper,
                                                                bounded, seed), 17)))
    middle, half = 0.5 * (ARM.upper + ARM.lower), solver.RESTART_SPAN * 0.5 * (
        ARM.upper - ARM.lower)
    fraction = (seeds - (middle - half)) / (2.0 * half)
    assert sorted((fraction[:16, 0] * 16).astype(int).tolist()) == list(range(16))
    for joint, base in enumerate((2, 3, 5, 7, 11, 13, 17)):
        assert sorted((fraction[:base, joint] * base).astype(int).tolist()) == list(range(base))


@given(st.binary(min_size=4, max_size=200).filter(lambda key: len(key) % 4 == 0))
def test_restart_seeds_permute_each_places_digits_in_the_order_of_their_keys(key):
    # The seeds' digit permutations against Python's sort of each joint and place's keys
    # (the first base of them): restart_seeds sorts them padded, by numpy's stable sort.
    bounded, seed = np.zeros(ARM.n, bool), np.zeros(ARM.n)
    seeds = np.array(list(itertools.islice(solver.restart_seeds(key, ARM.lower, ARM.upper,
                                                                bounded, seed), 20)))
    rng = np.random.default_rng(np.frombuffer(key, dtype=np.uint32))
    bases, divisors, weights, finest, _, padding = solver._halton_layout(ARM.n)
    keys = rng.random(padding.shape)
    expected = np.empty_like(seeds)
    for k in range(len(seeds)):
        jitter = rng.random(ARM.n)
        for joint, base in enumerate(bases[:, 0].astype(int).tolist()):
            point = finest[joint] * jitter[joint]
            for place, divisor in enumerate(divisors[joint].astype(int).tolist()):
                order = sorted(range(base), key=keys[joint, place].tolist().__getitem__)
                point += order[k // divisor % base] * weights[joint, place]
            expected[k, joint] = point
    middle, half = 0.5 * (ARM.upper + ARM.lower), solver.RESTART_SPAN * 0.5 * (
        ARM.upper - ARM.lower)
    # Another permutation would move a seed by a place's weight, 1 / 1024 of a span or more.
    np.testing.assert_allclose((seeds - (middle - half)) / (2.0 * half), expected, atol=1e-12)


@given(st.integers(solver.HALTON_JOINTS + 1, 60), st.binary(min_size=4, max_size=40).filter(
    lambda key: len(key) % 4 == 0))
def test_a_long_chain_has_halton_seeds_for_its_first_joints_and_draws_the_others(n, key):
    lower, upper = -np.linspace(0.5, 3.0, n), np.linspace(1.0, 2.0, n)
    seeds = np.array(list(itertools.islice(solver.restart_seeds(
        key, lower, upper, np.zeros(n, bool), np.zeros(n)), 17)))
    again = np.array(list(itertools.islice(solver.restart_seeds(
        key, lower, upper, np.zeros(n, bool), np.zeros(n)), 17)))
    assert seeds.tobytes() == again.tobytes()
    middle, half = 0.5 * (upper + lower), solver.RESTART_SPAN * 0.5 * (upper - lower)
    fraction = (seeds - (middle - half)) / (2.0 * half)
    assert np.all((fraction >= 0.0) & (fraction < 1.0))
    assert sorted((fraction[:16, 0] * 16).astype(int).tolist()) == list(range(16))
    assert sorted((fraction[:5, 2] * 5).astype(int).tolist()) == list(range(5))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(points, configurations, configurations, st.sampled_from([0.0, 0.3]),
       st.one_of(st.none(), st.floats(0.05, 1.0)))
def test_an_attempt_stalls_only_on_a_plateau_a_step_a_limit_held_or_no_descent(
        target, seed, q_r, weight, max_step):
    config = SolverSettings(method='coupled', orientation_weight=weight, max_step=max_step)
    request = checked_target(config, target, ARM.pose(q_r)[:3, :3] if weight else None,
                             ARM.target_bound)
    reach = None if max_step is None else np.full(ARM.n, max_step)

    def attempt(iterations):
        rule = CoupledRule(weight, ARM.n, StepBounds(ARM.lower, ARM.upper, reach))
        return loop.search(rule, ARM.tip_state, request, seed, loop.Budget(iterations),
                           loop.Plateau(held=loop.PLATEAU_FRACTION))

    run = attempt(loop.ATTEMPT_ITERATIONS)
    assert ARM.within_limits(run.q)
    if run.status != Status.STALLED:
        return
    k = run.iterations

    def cost(r):
        return request.cost(r.position_error, r.orientation_error)

    previous = attempt(k - 1)       # iterate k - 1 of the same deterministic descent
    no_descent = np.array_equal(previous.q, run.q)
    plateau = k >= loop.PLATEAU_ITERATIONS and cost(run) > loop.PLATEAU_FRACTION * cost(
        attempt(k - loop.PLATEAU_ITERATIONS))
    limit_held = cost(run) > loop.PLATEAU_FRACTION * cost(previous) and bool(
        np.isin(run.cases, (Case.POSITION, Case.BOTH)).any())
    assert no_descent or plateau or limit_held, (k, run.cases, cost(previous), cost(run))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(points, configurations, configurations, st.sampled_from([0.0, 0.3]))
def test_the_first_attempt_is_the_seeds_own_descent_with_the_seeds_held_stop(
        target, seed, q_r, weight):
    # A solve that converges from its seed gives the answer of the descent from it, which
    # ends on a held step only if the step gains under 1 - SEED_HELD_FRACTION of the cost.
    config = SolverSettings(method='coupled', orientation_weight=weight, max_iterations=300)
    rotation = ARM.pose(q_r)[:3, :3] if weight else None
    request = checked_target(config, target, rotation, ARM.target_bound)
    rule = CoupledRule(weight, ARM.n, StepBounds(ARM.lower, ARM.upper))
    first = loop.search(rule, ARM.tip_state, request, seed,
                        loop.Budget(loop.ATTEMPT_ITERATIONS),
                        loop.Plateau(held=loop.SEED_HELD_FRACTION))
    result = ActiveSetIK(ARM, config).solve(target, seed, rotation)
    if first.status == Status.CONVERGED:
        assert result.restarts == 0 and result.q.tobytes() == first.q.tobytes()
        assert result.iterations == first.iterations
    else:
        assert result.restarts > 0


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(points, configurations, configurations, st.sampled_from([0.0, 0.3]))
def test_a_request_repeats_its_answer_bit_for_bit_through_restarts(target, seed, q_r, weight):
    config = SolverSettings(method='coupled', orientation_weight=weight, max_iterations=300)
    rotation = ARM.pose(q_r)[:3, :3] if weight else None
    first = ActiveSetIK(ARM, config).solve(target, seed, rotation)
    again = ActiveSetIK(ARM, config).solve(target, seed, rotation)
    assert first.q.tobytes() == again.q.tobytes() and ARM.within_limits(first.q)
    assert (first.iterations, first.restarts, first.status, first.backtracks) == (
        again.iterations, again.restarts, again.status, again.backtracks)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(configurations, configurations, st.sampled_from([0.0, 0.3]))
def test_reachable_targets_are_solved_from_a_seed_anywhere_in_the_joint_range(
        q_target, seed, weight):
    # Seeds anywhere, limits included: the plateau stop and the restarts away from the limits
    # must reach every reachable target at the tight tolerance (checked by FK here).
    pose = ARM.pose(q_target)
    settings = SolverSettings(method='coupled', position_tolerance=1e-5,
                              orientation_tolerance=1e-4, orientation_weight=weight)
    rotation = pose[:3, :3] if weight else None
    result = ActiveSetIK(ARM, settings).solve(pose[:3, 3], seed, rotation)
    assert result.converged, (result.status, result.iterations, result.restarts)
    reached = ARM.pose(result.q)
    assert np.linalg.norm(reached[:3, 3] - pose[:3, 3]) <= 1e-5
    if weight:
        turn = reached[:3, :3].T @ pose[:3, :3]
        assert np.arccos(np.clip((np.trace(turn) - 1) / 2, -1, 1)) <= 1e-4
    assert ARM.within_limits(result.q)


def test_unreachable_target_ends_at_the_closest_point_within_the_limits():
    target = np.array([3.0, 0.0, 0.5])
    result = ActiveSetIK(ARM, dataclasses.replace(COUPLED, max_iterations=400)).solve(
        target, HOME)
    assert not result.converged and result.status == 'max_iterations'
    assert ARM.within_limits(result.q) and result.iterations == 400
    # The stretched arm is singular: attempts crawl towards it and stop on a plateau, the best
    # a few mm short of the full reach of 1 m (which attempts come closest depends on the seeds).
    reach = np.linalg.norm(ARM.position(result.q) - [0, 0, 0.317])
    assert abs(reach - 1.0) < 5e-3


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


def warm_and_cold(path, dt, q, settings=dataclasses.replace(COUPLED, max_iterations=20)):
    """Track ``path`` with one solver and, period by period, with fresh ones; compare."""
    warm, used = ActiveSetIK(ARM, settings), 0
    for target in path:
        used += warm._period_held is not None     # this period starts from held bounds
        period = warm.step_period(q, target, dt)
        cold = ActiveSetIK(ARM, settings).step_period(q, target, dt)
        assert period.iterations == cold.iterations and period.status == cold.status
        np.testing.assert_allclose(period.q, cold.q, rtol=0, atol=1e-9)
        q = period.q
    return used


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(points, min_size=2, max_size=2), configurations,
       st.sampled_from([0.001, 0.01]))
def test_warm_start_from_the_previous_period_does_not_change_the_steps(ends, seed, dt):
    # One solver carries its last period's held bounds into the next; a fresh one per period
    # starts from none. The exact step is unique, so only the work may differ.
    warm_and_cold(np.linspace(ends[0], ends[1], 15), dt, seed)


def test_warm_start_on_the_papers_circle_at_1_khz():
    # The case it is for (benchmarks/stream_bench.py): the paper's circle in 10 s at 1 kHz
    # with the node's 1 mm tolerance; from about 1.8 rad on, joints run at their velocity
    # limits and a step starts from the bounds the last one held, where a fresh solver tries
    # its fast paths first.
    angle = np.arange(0.0, 2.3, 2 * np.pi / 10000)
    circle = np.column_stack([CIRCLE_CENTRE[0] + CIRCLE_RADIUS * np.cos(angle),
                              CIRCLE_CENTRE[1] + CIRCLE_RADIUS * np.sin(angle),
                              np.full(len(angle), CIRCLE_HEIGHT)])
    settings = dataclasses.replace(COUPLED, position_tolerance=1e-3, max_iterations=20)
    start = start_configuration(ARM, Run('circle', SLOW, True))
    assert warm_and_cold(circle, 0.001, start, settings) > 100


def test_velocity_bound_period_ends_when_steps_stop_paying(monkeypatch):
    # A target that the velocity budget holds back in some joints: the coupled period ends
    # once a step gains under 0.01 % of the cost (loop.PERIOD_PROGRESS), not before.
    partial = np.array([0.7339, -0.059, 0.6416])
    settings = dataclasses.replace(COUPLED, max_iterations=1000)
    bound = ActiveSetIK(ARM, settings).step_period(HOME, partial, 0.01)
    assert bound.status == 'velocity_limited' and not bound.converged
    assert Case.VELOCITY in bound.cases or Case.BOTH in bound.cases
    k = bound.iterations
    costs = [ActiveSetIK(ARM, dataclasses.replace(COUPLED, max_iterations=i)).step_period(
        HOME, partial, 0.01).position_error ** 2 for i in (k - 2, k - 1, k)]
    assert costs[0] - costs[1] >= 1e-4 * costs[0]       # the step before the last paid
    assert 0 <= costs[1] - costs[2] < 1e-4 * costs[1]   # the last did not: stop
    monkeypatch.setattr(loop, 'PERIOD_PROGRESS', 0.0)
    longer = ActiveSetIK(ARM, settings).step_period(HOME, partial, 0.01)
    assert longer.iterations > k
    assert 0 <= bound.position_error ** 2 - longer.position_error ** 2 < 0.01 * costs[2]
    # The paper's steps approach a velocity bound geometrically and go on until they round to
    # zero; a target within the budget is reached by both.
    far = ARM.position(np.array([1.0, 0.2, 0.0, 0.5, 0.0, 0.2, 0.0]))
    paper = ActiveSetIK(ARM, SolverSettings(method='paper', max_iterations=1000)).step_period(
        HOME, far, 0.01)
    assert paper.iterations > 40 and paper.status == 'velocity_limited'
    assert np.any(np.isclose(np.abs(paper.velocity), ARM.velocity_limits))
    near = ARM.position(HOME + 0.002)
    for method in ('paper', 'coupled'):
        assert ActiveSetIK(ARM, SolverSettings(method=method)).step_period(
            HOME, near, 0.01).converged


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(configurations, configurations, st.sampled_from(['paper', 'coupled']))
def test_a_step_that_reaches_the_target_on_the_last_iteration_converges(q_target, seed, method):
    target = ARM.position(q_target)
    free = ActiveSetIK(ARM, SolverSettings(method=method, max_iterations=400)).solve(target, seed)
    if free.converged and free.iterations:
        capped = ActiveSetIK(ARM, SolverSettings(method=method, max_iterations=free.iterations))
        result = capped.solve(target, seed)
        assert result.converged and result.status == 'converged', result.status
        np.testing.assert_array_equal(result.q, free.q)

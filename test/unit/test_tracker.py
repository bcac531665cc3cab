# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The goal tracker without ROS: goals, precedence, parameter swaps and solve_ik."""

import numpy as np
from pa10_active_set_ik import ConfigError
from pa10_active_set_ik.ros.config import load_config
from pa10_active_set_ik.ros.path_plan import PathOutcome
from pa10_active_set_ik.ros.tracker import Goal, GoalTracker, IDLE, Mode
import pytest

CONFIG = load_config()
MODEL = CONFIG.model
HOME = CONFIG.initial_positions
REACHABLE = MODEL.position(HOME + np.array([0.3, -0.2, 0.2, 0.3, 0.1, -0.2, 0.0]))


def assert_inside(report, previous_q):
    """Position and velocity limits, and velocity = dq / dt, recomputed from the report."""
    q = report.q
    assert np.all(q >= MODEL.lower) and np.all(q <= MODEL.upper)
    np.testing.assert_allclose(report.velocity, (q - previous_q) / CONFIG.period, atol=1e-9)
    assert np.all(np.abs(q - previous_q) <= MODEL.velocity_limits * CONFIG.period + 1e-12)


def run(tracker, cycles):
    reports, q = [], tracker.q.copy()
    for _ in range(cycles):
        report = tracker.cycle()
        assert_inside(report, q)
        reports.append(report)
        q = report.q
    return reports


def test_idle_holds_still():
    tracker = GoalTracker(CONFIG)
    for report in run(tracker, 5):
        assert report.mode == Mode.IDLE
        np.testing.assert_array_equal(report.q, HOME)


def test_a_point_is_reached_within_limits_and_the_tolerance():
    tracker = GoalTracker(CONFIG)
    tracker.follow(Goal(Mode.POINT, REACHABLE))
    reports = run(tracker, 300)
    assert reports[-1].converged and reports[-1].mode == Mode.POINT
    error = np.linalg.norm(MODEL.position(reports[-1].q) - REACHABLE)
    assert error <= CONFIG.settings.position_tolerance
    assert reports[-1].position_error == pytest.approx(error, abs=1e-12)


def test_an_unreachable_point_ends_with_a_message():
    tracker = GoalTracker(CONFIG)
    tracker.follow(Goal(Mode.POINT, np.array([3.0, 0.0, 0.5])))
    reports = run(tracker, 400)
    assert not reports[-1].converged
    assert reports[-1].message.startswith('target not reached')


def test_a_path_plays_its_samples_in_order_then_the_arm_rests():
    tracker = GoalTracker(CONFIG)
    targets = np.linspace(MODEL.position(HOME), REACHABLE, 25)
    goal = tracker.follow_path(targets, None)
    assert goal.plan.solved >= 1          # sample 0 is ready for the first period
    reports = run(tracker, len(targets) + 5)
    assert reports[0].path_index == 0 and reports[0].compute_time > 0
    # A period that waits for its sample holds and repeats the index; the last one played it.
    played = {r.path_index: r for r in reports if r.mode == Mode.PATH}
    assert sorted(played)[:len(targets)] == list(range(len(targets)))
    expected = CONFIG.make_solver().track(targets, CONFIG.period, HOME)
    np.testing.assert_array_equal(np.array([played[k].q for k in range(len(targets))]),
                                  expected.q)
    assert goal.plan.outcome == PathOutcome.SUCCEEDED
    assert tracker.goal is IDLE
    assert run(tracker, 1)[0].mode == Mode.IDLE


def test_a_newer_goal_stops_a_path_being_solved_and_preempts_it():
    tracker = GoalTracker(CONFIG)
    targets = np.linspace(MODEL.position(HOME), REACHABLE, 20000)
    goal = tracker.follow_path(targets, None)
    tracker.follow(Goal(Mode.POINT, REACHABLE))
    goal.plan.join(10.0)
    assert goal.plan.finished and goal.plan.solved < len(targets)
    assert goal.plan.outcome == PathOutcome.PREEMPTED and 'point' in goal.plan.reason
    assert tracker.goal.mode == Mode.POINT


def test_cancel_stops_the_path_and_the_arm_holds():
    tracker = GoalTracker(CONFIG)
    targets = np.linspace(MODEL.position(HOME), REACHABLE, 200)
    goal = tracker.follow_path(targets, None)
    run(tracker, 10)
    assert tracker.cancel(goal) and not tracker.cancel(goal)
    assert goal.plan.outcome == PathOutcome.CANCELED
    held = run(tracker, 3)
    assert all(r.mode == Mode.IDLE and not r.velocity.any() for r in held)


def test_limits_that_exclude_the_joint_state_are_refused():
    tracker = GoalTracker(CONFIG)
    narrow = load_config(overrides={'joint_limits.joint4.has_position_limits': True,
                                    'joint_limits.joint4.min_position': -0.5,
                                    'joint_limits.joint4.max_position': 0.5})
    with pytest.raises(ConfigError, match='joint4'):
        tracker.reconfigure(narrow)
    assert tracker.config is CONFIG


def test_new_parameters_stop_a_path_with_a_message():
    tracker = GoalTracker(CONFIG)
    targets = np.linspace(MODEL.position(HOME), REACHABLE, 20)
    goal = tracker.follow_path(targets, None)
    run(tracker, 5)
    tracker.reconfigure(load_config(overrides={'learning_rate': 0.4}))
    assert tracker.goal is IDLE
    assert 'previous parameters' in tracker.message
    assert goal.plan.outcome == PathOutcome.ABORTED and 'previous parameters' in goal.plan.reason


def test_a_period_computed_across_a_parameter_change_is_dropped():
    tracker = GoalTracker(CONFIG)
    tracker.follow(Goal(Mode.POINT, REACHABLE))
    run(tracker, 1)
    solver = tracker._ik
    original = solver.step_period

    def step_then_reconfigure(*args, **kwargs):
        result = original(*args, **kwargs)
        tracker.reconfigure(load_config(overrides={'learning_rate': 0.4}))
        return result

    solver.step_period = step_then_reconfigure
    before = tracker.q.copy()
    report = tracker.cycle()
    np.testing.assert_array_equal(report.q, before)
    np.testing.assert_array_equal(report.velocity, np.zeros(MODEL.n))
    np.testing.assert_array_equal(tracker.q, before)
    assert run(tracker, 1)[0].q.tolist() != before.tolist()    # the next period moves again


def test_solve_ik_answers_without_moving_the_arm():
    tracker = GoalTracker(CONFIG)
    outcome = tracker.solve_ik(REACHABLE, None, None, None, use_orientation=False)
    assert outcome.success, outcome.message
    assert np.linalg.norm(MODEL.position(outcome.q) - REACHABLE) <= \
        CONFIG.settings.position_tolerance
    np.testing.assert_array_equal(tracker.q, HOME)
    unreachable = tracker.solve_ik(np.array([3.0, 0, 0.5]), None, None, 0.01, False)
    assert not unreachable.success and unreachable.message.startswith('not reached')


def test_solve_ik_reports_a_clamped_seed():
    tracker = GoalTracker(CONFIG)
    seed = HOME.copy()
    seed[1] = MODEL.upper[1] + 0.5
    outcome = tracker.solve_ik(REACHABLE, None, seed, None, use_orientation=False)
    assert outcome.message.endswith('the seed was outside the limits and was clamped')

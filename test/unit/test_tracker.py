# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The goal tracker without ROS: goals, precedence, parameter swaps and solve_ik."""

import threading

import numpy as np
from pa10_active_set_ik import ActiveSetIK, Case, ConfigError
from pa10_active_set_ik.ros.files import load_config
from pa10_active_set_ik.ros.path_plan import PathOutcome, PathPlan
from pa10_active_set_ik.ros.tracker import Goal, GoalTracker, IDLE, Mode
import pytest

CONFIG = load_config()
MODEL = CONFIG.model
HOME = CONFIG.initial_positions
REACHABLE = MODEL.position(HOME + np.array([0.3, -0.2, 0.2, 0.3, 0.1, -0.2, 0.0]))


def assert_inside(report, previous_q, previous_velocity, model=MODEL):
    """Position, velocity and acceleration limits, and velocity = dq / dt, from the report."""
    q = report.q
    assert np.all(q >= model.lower) and np.all(q <= model.upper)
    velocity = (q - previous_q) / CONFIG.period
    np.testing.assert_allclose(report.velocity, velocity, atol=1e-9)
    assert np.all(np.abs(velocity) <= model.velocity_limits * (1 + 1e-9))
    change = np.abs(velocity - previous_velocity) / CONFIG.period
    slowing = (((velocity * previous_velocity >= 0) | (np.abs(velocity) < 1e-9))
               & (np.abs(velocity) <= np.abs(previous_velocity)))
    limit = np.where(slowing, model.deceleration_limits, model.acceleration_limits)
    assert np.all(change <= limit * (1 + 1e-9) + 1e-9), (change, limit)


def run(tracker, cycles, model=MODEL):
    reports, q, velocity = [], tracker.q.copy(), tracker.velocity.copy()
    for _ in range(cycles):
        report = tracker.cycle()
        assert_inside(report, q, velocity, model)
        reports.append(report)
        q, velocity = report.q, (report.q - q) / CONFIG.period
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
    # The same samples as track(): with acceleration limits, the path and its ramp to rest.
    expected = CONFIG.make_solver().track(targets, CONFIG.period, HOME)
    samples = len(expected.q)
    assert samples > len(targets)
    reports = run(tracker, samples + 5)
    assert reports[0].path_index == 0 and reports[0].compute_time > 0
    # A period that waits for its sample holds and repeats the index; the last one played it.
    played = {r.path_index: r for r in reports if r.mode == Mode.PATH}
    assert sorted(played)[:samples] == list(range(samples))
    np.testing.assert_array_equal(np.array([played[k].q for k in range(samples)]), expected.q)
    np.testing.assert_array_equal(played[samples - 1].velocity, np.zeros(MODEL.n))
    assert goal.plan.outcome == PathOutcome.SUCCEEDED
    assert goal.plan.complete and goal.plan.played_to_end
    assert tracker.goal is IDLE
    assert run(tracker, 1)[0].mode == Mode.IDLE


def test_a_path_played_to_an_end_off_its_last_target_is_aborted_with_the_reason():
    tracker = GoalTracker(CONFIG)
    targets = np.linspace(MODEL.position(HOME), [3.0, 0.0, 0.5], 30)     # out of reach
    goal = tracker.follow_path(targets, None)
    goal.plan.join()
    run(tracker, len(goal.plan.result().q) + 5)
    assert goal.plan.outcome == PathOutcome.ABORTED and goal.plan.played_to_end
    assert goal.plan.reason == tracker.message
    assert goal.plan.reason.endswith('it is out of reach; the arm is at the closest point found')


def test_a_newer_goal_stops_a_path_being_solved_and_preempts_it():
    tracker = GoalTracker(CONFIG)
    targets = np.linspace(MODEL.position(HOME), REACHABLE, 20000)
    goal = tracker.follow_path(targets, None)
    tracker.follow(Goal(Mode.POINT, REACHABLE))
    goal.plan.join(10.0)
    assert goal.plan.finished and goal.plan.solved < len(targets)
    assert goal.plan.outcome == PathOutcome.PREEMPTED and 'point' in goal.plan.reason
    assert not goal.plan.played_to_end
    assert tracker.goal.mode == Mode.POINT


def test_cancel_stops_the_path_and_the_arm_holds():
    tracker = GoalTracker(CONFIG)
    targets = np.linspace(MODEL.position(HOME), REACHABLE, 200)
    goal = tracker.follow_path(targets, None)
    run(tracker, 10)
    assert tracker.cancel(goal) and not tracker.cancel(goal)
    assert goal.plan.outcome == PathOutcome.CANCELED
    # It brakes within its limits (run checks every report) and comes to rest.
    stopping = run(tracker, 100)
    assert all(r.mode == Mode.IDLE for r in stopping)
    assert not stopping[-1].velocity.any()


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
    before, moving = tracker.q.copy(), tracker.velocity.copy()
    report = tracker.cycle()
    braked = np.sign(moving) * np.maximum(0, np.abs(moving)
                                          - MODEL.deceleration_limits * CONFIG.period)
    np.testing.assert_allclose(report.velocity, braked, atol=1e-9)     # braked, not followed
    np.testing.assert_allclose(report.q, before + braked * CONFIG.period, atol=1e-12)
    np.testing.assert_array_equal(tracker.q, report.q)
    assert run(tracker, 1)[0].q.tolist() != report.q.tolist()    # the next period moves again


def test_a_moving_arm_preempted_or_told_to_idle_ramps_within_the_limits_to_rest():
    tracker = GoalTracker(CONFIG)
    tracker.follow(Goal(Mode.POINT, REACHABLE))
    run(tracker, 20)
    assert np.abs(tracker.velocity).max() > 0.1
    tracker.follow(Goal(Mode.POINT, MODEL.position(HOME)))         # a newer goal: reverse
    run(tracker, 20)
    tracker.follow(IDLE)
    reports = run(tracker, 100)
    np.testing.assert_array_equal(reports[-1].velocity, np.zeros(MODEL.n))


def test_a_path_sent_to_a_moving_arm_starts_from_its_motion_within_the_limits():
    tracker = GoalTracker(CONFIG)
    tracker.follow(Goal(Mode.POINT, REACHABLE))
    run(tracker, 20)
    assert np.any(tracker.velocity != 0.0)
    targets = np.linspace(MODEL.position(HOME), REACHABLE, 30)
    goal = tracker.follow_path(targets, None)
    goal.plan.join()
    played = len(goal.plan.result().q)
    reports = run(tracker, played + 5)      # every report checked against all the limits
    assert [r.path_index for r in reports[:played]] == list(range(played))
    np.testing.assert_array_equal(reports[-1].velocity, np.zeros(MODEL.n))
    assert goal.plan.outcome == PathOutcome.SUCCEEDED


def test_limits_the_moving_arm_cannot_brake_within_are_refused_with_the_joint():
    tracker = GoalTracker(CONFIG)
    tracker.follow(Goal(Mode.POINT, REACHABLE))
    run(tracker, 15)
    moving = int(np.argmax(np.abs(tracker.velocity)))
    joint = MODEL.joint_names[moving]
    slower = {f'joint_limits.{joint}.has_velocity_limits': True,
              f'joint_limits.{joint}.max_velocity': abs(tracker.velocity[moving]) / 2}
    with pytest.raises(ConfigError, match=joint):
        tracker.reconfigure(load_config(overrides=slower))
    assert tracker.config is CONFIG


def test_solve_ik_answers_without_moving_the_arm():
    tracker = GoalTracker(CONFIG)
    outcome = tracker.solve_ik(REACHABLE, None, None, None, use_orientation=False)
    assert outcome.success, outcome.message
    assert np.linalg.norm(MODEL.position(outcome.q) - REACHABLE) <= \
        CONFIG.settings.position_tolerance
    np.testing.assert_array_equal(tracker.q, HOME)
    unreachable = tracker.solve_ik(np.array([3.0, 0, 0.5]), None, None, 0.01, False)
    assert not unreachable.success and unreachable.message.startswith('not reached')


def test_an_orientation_counts_as_orientation_weight_and_use_orientation_say():
    """Weight 0: target_pose follows the position alone; solve_ik's use_orientation weighs it."""
    pose = MODEL.pose(HOME + np.array([0.3, -0.2, 0.2, 0.3, 0.1, -0.2, 0.5]))
    turned = pose[:3, :3] @ np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    assert CONFIG.settings.orientation_weight == 0.0
    # 10 Hz: a 50 ms budget per period, which a loaded machine does not cut short.
    slow = load_config(overrides={'control_rate': 10.0})
    point, pose_goal = GoalTracker(slow), GoalTracker(slow)
    point.follow(Goal(Mode.POINT, pose[:3, 3]))
    pose_goal.follow(Goal(Mode.POSE, pose[:3, 3], turned))
    for _ in range(30):
        np.testing.assert_array_equal(pose_goal.cycle().q, point.cycle().q)    # unused
    weighted = GoalTracker(load_config(overrides={'orientation_weight': 0.5}))
    weighted.follow(Goal(Mode.POSE, pose[:3, 3], pose[:3, :3]))
    last = run(weighted, 300, weighted.config.model)[-1]
    assert last.converged and last.orientation_error <= CONFIG.settings.orientation_tolerance
    outcome = GoalTracker(CONFIG).solve_ik(pose[:3, 3], pose[:3, :3], None, None,
                                           use_orientation=True)
    reached = MODEL.pose(outcome.q)[:3, :3]
    angle = np.arccos(np.clip((np.trace(reached.T @ pose[:3, :3]) - 1) / 2, -1, 1))
    assert outcome.success and angle <= CONFIG.settings.orientation_tolerance
    assert outcome.orientation_error == pytest.approx(angle, abs=1e-6)


def test_solve_ik_reports_a_clamped_seed():
    tracker = GoalTracker(CONFIG)
    seed = HOME.copy()
    seed[1] = MODEL.upper[1] + 0.5
    outcome = tracker.solve_ik(REACHABLE, None, seed, None, use_orientation=False)
    assert outcome.message.endswith('the seed was outside the limits and was clamped')


def play_path(tracker, targets):
    goal = tracker.follow_path(targets, None)
    goal.plan.join()              # solved whole first: a known number of samples to play
    plan = goal.plan.result()
    # With acceleration limits, the samples include the ramp to rest.
    return plan, run(tracker, len(plan.q), tracker.config.model)


def test_a_path_that_ends_on_its_last_pose_leaves_no_message():
    plan, reports = play_path(GoalTracker(CONFIG), np.linspace(MODEL.position(HOME), REACHABLE,
                                                               100))
    assert plan.converged[-1] and reports[-1].message == ''


def test_a_path_that_ends_off_its_last_pose_says_why():
    start = MODEL.position(HOME)
    # Out of reach: 3 m away, for 4 s.
    plan, reports = play_path(GoalTracker(CONFIG), np.repeat([[3.0, 0.0, 0.5]], 400, axis=0))
    error = np.linalg.norm(MODEL.position(plan.q[-1]) - [3.0, 0.0, 0.5])
    assert reports[-1].message.startswith(f'path ended {error:.4g} m')
    assert reports[-1].message.endswith('it is out of reach; the arm is at the closest point '
                                        'found')
    # Too fast: a jump of joint 1 by 1 rad within 3 periods, at 1 rad/s (without acceleration
    # limits: with them, the path's settling periods would reach it before its end).
    far = MODEL.position(HOME + np.array([1.0, 0, 0, 0, 0, 0, 0]))
    tracker = GoalTracker(load_config(overrides={
        f'joint_limits.{joint}.has_acceleration_limits': False for joint in MODEL.joint_names}))
    plan, reports = play_path(tracker, np.linspace(start, far, 3))
    assert not plan.converged[-1]
    assert 'it was too fast for the velocity limits of joint1' in reports[-1].message and \
        reports[-1].message.endswith('the pose is reachable from where the arm stopped')
    assert tracker.message == reports[-1].message        # until the next goal
    # With the packaged acceleration limits the path ends braking to rest, with no bound
    # held: the reason comes from the last period solved, which the window held back.
    far = MODEL.position(HOME + np.array([2.8, 0, 0, 0, 0, 0, 0]))
    plan, reports = play_path(GoalTracker(CONFIG), np.linspace(start, far, 3))
    solved = np.flatnonzero(plan.iterations)[-1]
    assert not plan.converged[-1] and solved < len(plan.q) - 1 and not plan.cases[-1].any()
    assert Case.ACCELERATION in plan.cases[solved].tolist()
    assert 'the acceleration limits of ' in reports[-1].message and \
        reports[-1].message.endswith('the pose is reachable from where the arm stopped')


def test_a_closed_tracker_holds_and_ignores_newer_goals():
    tracker = GoalTracker(CONFIG)
    tracker.follow(Goal(Mode.POINT, REACHABLE))
    tracker.close()
    tracker.follow(Goal(Mode.POINT, REACHABLE))
    assert tracker.goal is IDLE
    assert all(np.array_equal(r.q, HOME) for r in run(tracker, 3))


def test_a_cycle_that_raises_brakes_drops_its_goal_and_the_next_goal_is_followed(monkeypatch):
    tracker = GoalTracker(CONFIG)
    tracker.follow(Goal(Mode.POINT, REACHABLE))
    run(tracker, 20)
    q, velocity = tracker.q.copy(), tracker.velocity.copy()
    assert velocity.any()            # moving when the cycle fails

    def broken(*args, **kwargs):
        raise FloatingPointError('injected')
    monkeypatch.setattr(ActiveSetIK, 'step_period', broken)
    with pytest.raises(FloatingPointError):
        tracker.cycle()
    report = tracker.fault(FloatingPointError('injected'))
    assert_inside(report, q, velocity)          # one period braking within the limits
    assert report.mode == Mode.IDLE and tracker.goal is IDLE
    assert report.message.startswith('control cycle failed (FloatingPointError: injected); '
                                     'the point goal is dropped')
    monkeypatch.undo()
    tracker.follow(Goal(Mode.POINT, REACHABLE))
    assert run(tracker, 300)[-1].converged      # from the braked state, within the limits


def test_a_path_whose_cycle_raises_is_aborted(monkeypatch):
    tracker = GoalTracker(CONFIG)
    goal = tracker.follow_path(np.linspace(MODEL.position(HOME), REACHABLE, 50), None)
    run(tracker, 5)
    monkeypatch.setattr(PathPlan, 'take', lambda *args: 1 / 0)
    with pytest.raises(ZeroDivisionError):
        tracker.cycle()
    tracker.fault(ZeroDivisionError('division by zero'))
    assert goal.plan.outcome == PathOutcome.ABORTED
    assert goal.plan.reason.startswith('control cycle failed (ZeroDivisionError')


def test_a_failed_cycle_drops_its_own_goal_not_a_newer_one(monkeypatch):
    tracker = GoalTracker(CONFIG)
    tracker.follow(Goal(Mode.POINT, REACHABLE))
    newer = Goal(Mode.POINT, MODEL.position(HOME))

    def broken(*args, **kwargs):
        tracker.follow(newer)            # arrives while the failing cycle computes
        raise FloatingPointError('injected')
    monkeypatch.setattr(ActiveSetIK, 'step_period', broken)
    with pytest.raises(FloatingPointError):
        tracker.cycle()
    report = tracker.fault(FloatingPointError('injected'))
    assert 'the point goal is dropped' in report.message and tracker.goal is newer


def test_a_path_is_installed_between_cycles_so_it_starts_from_the_state_it_moves_from(
        monkeypatch):
    """follow_path waits for a cycle being computed; the path then starts from its result."""
    tracker = GoalTracker(CONFIG)
    tracker.follow(Goal(Mode.POINT, REACHABLE))
    q, velocity = tracker.q, tracker.velocity
    for _ in range(10):                  # moving
        report = tracker.cycle()
        q, velocity = report.q, report.velocity
    entered, release = threading.Event(), threading.Event()
    step_period = ActiveSetIK.step_period
    reports = []
    cycle = threading.Thread(target=lambda: reports.append(tracker.cycle()))

    def held(self, *args, **kwargs):
        if threading.current_thread() is cycle:      # the cycle, not the path's solver
            entered.set()
            release.wait(10.0)
        return step_period(self, *args, **kwargs)
    monkeypatch.setattr(ActiveSetIK, 'step_period', held)
    cycle.start()
    entered.wait(10.0)
    targets = np.linspace(MODEL.position(q), MODEL.position(HOME), 50)
    path = threading.Thread(target=lambda: tracker.follow_path(targets, None))
    path.start()
    path.join(0.3)
    assert path.is_alive()               # it waits for the cycle being computed
    release.set()
    cycle.join(10.0)
    path.join(10.0)
    monkeypatch.undo()
    assert_inside(reports[0], q, velocity)
    run(tracker, 60)                     # every played sample moves from the arm's state

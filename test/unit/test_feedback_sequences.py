# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The arm in the loop under random goals, paths, cancels, parameter changes and faults."""

from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
from pa10_active_set_ik import ConfigError, RequestError
from pa10_active_set_ik.ros.feedback import Feedback
from pa10_active_set_ik.ros.files import load_config
from pa10_active_set_ik.ros.tracker import Goal, GoalTracker, Mode
import pytest
from test_feedback import CONFIG, DT, MODEL, NAMES, TARGET

SLACK = 1e-9


def configs(interface: str) -> dict:
    """Return the configurations a sequence switches between, by name."""
    base = {'feedback': True, 'command_interface': interface}
    return {name: load_config(overrides={**base, **extra}) for name, extra in {
        'base': {},
        'slow': {'joint_limits.joint4.has_velocity_limits': True,
                 'joint_limits.joint4.max_velocity': 0.5,
                 'joint_limits.joint2.has_velocity_limits': True,
                 'joint_limits.joint2.max_velocity': 0.4},
        'gentle': {'joint_limits.joint2.max_acceleration': 1.0,
                   'joint_limits.joint4.max_acceleration': 1.5,
                   'joint_limits.joint4.has_deceleration_limits': True,
                   'joint_limits.joint4.max_deceleration': 3.0},
        'narrow': {'joint_limits.joint2.max_position': 0.9,
                   'joint_limits.joint4.min_position': 0.6},
        'free': {'enforce_limits': False},
        'tight': {'resync_tolerance': 0.05},
        'patient': {'state_timeout': 1.0},
    }.items()}


CONFIGS = {interface: configs(interface) for interface in ('position', 'velocity')}


def window(v0: np.ndarray, v1: np.ndarray, model) -> np.ndarray:
    """Return whether each joint's change v0 -> v1 keeps the acceleration limits (my own)."""
    slowing = (v0 * v1 >= 0) & (np.abs(v1) <= np.abs(v0))
    limit = np.where(slowing, model.deceleration_limits, model.acceleration_limits)
    limit = np.where(v0 * v1 < 0, np.maximum(model.acceleration_limits,
                                             model.deceleration_limits), limit)
    return np.abs(v1 - v0) <= limit * DT * (1 + SLACK) + SLACK


def must_brake(v0: np.ndarray, v1: np.ndarray, arm: np.ndarray, model) -> np.ndarray:
    """
    Return where v0 -> v1 brakes harder than the deceleration limits because it must (my own).

    That is, towards rest or back, where an arm at ``arm`` moving at v0 could not stop
    within them before the limit ahead (a push or a jump put it there).
    """
    towards_upper = v0 > 0
    room = np.where(towards_upper, model.upper - arm, arm - model.lower)
    stopping = v0 * v0 / (2.0 * model.deceleration_limits) + 2.0 * np.abs(v0) * DT
    return (v0 != 0) & (v1 * np.sign(v0) < np.abs(v0)) & (stopping >= room)


def check(report, config, start_q, start_v):
    """Return what is wrong with a command stepping from (start_q, start_v) under ``config``."""
    model = config.model
    if not config.settings.enforce_limits:
        return []
    wrong = []
    low = np.minimum(model.lower, start_q)
    high = np.maximum(model.upper, start_q)
    if np.any(report.q < low - SLACK) or np.any(report.q > high + SLACK):
        wrong.append(f'position outside: {report.q - np.clip(report.q, low, high)}')
    velocity = (report.q - start_q) / DT
    if np.any(np.abs(velocity) > model.velocity_limits * (1 + SLACK)):
        wrong.append(f'velocity {velocity} beyond {model.velocity_limits}')
    if not np.all(window(start_v, velocity, model)):
        wrong.append(f'acceleration {(velocity - start_v) / DT}')
    return wrong


OPS = st.lists(st.tuples(
    st.sampled_from(['point', 'path', 'cancel', 'idle', 'config', 'silent', 'speak',
                     'push', 'run', 'stall', 'lag', 'speed', 'sparse']),
    st.integers(0, 10**6)), min_size=3, max_size=14)


def run_sequence(interface, ops, problems):
    """Run ``ops`` on a tracker with feedback; record every command off its limits."""
    table = CONFIGS[interface]
    tracker = GoalTracker(table['base'])
    arm = CONFIG.initial_positions.copy()
    now, silent, resyncs = 0.0, False, 0
    q = v = sent = measured = None
    share, speed, before = 1.0, False, None
    every, periods = 1, 0       # a state measured every that many periods
    unseen = False        # pushed since the last state: the commands cannot allow for it
    goals = []
    for op, seed in ops:
        rng = np.random.default_rng(seed)
        if op == 'point':
            tracker.follow(Goal(Mode.POINT, TARGET + rng.uniform(-0.3, 0.3, 3)))
        elif op == 'path':
            end = TARGET + rng.uniform(-0.3, 0.3, 3)
            start = MODEL.position(tracker.q)
            try:
                goals.append(tracker.follow_path(
                    np.linspace(start, end, int(rng.integers(5, 80))), None))
            except RequestError:       # before the first period from a state, or held
                pass
        elif op == 'cancel' and goals:
            tracker.cancel(goals[-1])
        elif op == 'idle':
            tracker.follow(Goal(Mode.IDLE))
        elif op == 'config':
            name = rng.choice(sorted(table))
            try:
                tracker.reconfigure(table[name])
            except ConfigError:
                pass
        elif op in ('silent', 'speak'):
            silent = op == 'silent'
        elif op == 'push':
            model = tracker.config.model
            arm = before = np.clip(arm + rng.uniform(-0.5, 0.5, MODEL.n), model.lower - 0.1,
                                   model.upper + 0.1)     # at rest where it was put
            unseen = True           # until a state is measured after it
        elif op == 'stall':
            now += rng.uniform(0.0, 1.0)
        elif op == 'lag':
            share = rng.uniform(0.2, 1.0)
        elif op == 'speed':
            speed = not speed
        elif op == 'sparse':
            every = int(rng.integers(1, 11))
        for _ in range(int(rng.integers(1, 60))):
            periods += 1
            if not silent and periods % every == 0:
                given = [] if before is None or not speed else ((arm - before) / DT).tolist()
                tracker.measure(NAMES, arm.tolist(), given, now, now)
                measured, unseen = arm.copy(), False
                measured_v = np.zeros(MODEL.n) if not given else np.clip(
                    given, -tracker.config.model.velocity_limits,
                    tracker.config.model.velocity_limits)
            before = arm.copy()
            now += DT
            config = tracker.config
            report = tracker.cycle(now)
            if not report.command:
                continue
            if report.resyncs > resyncs or q is None:
                q, v, resyncs = measured, measured_v, report.resyncs
                if interface == 'velocity':
                    sent = measured_v
            for wrong in check(report, config, q, v):
                problems.append((op, report.feedback, report.mode, report.message[:60], wrong))
            if interface == 'velocity':
                c = report.command_velocity
                if config.settings.enforce_limits:
                    if np.any(np.abs(c) > config.model.velocity_limits * (1 + SLACK)):
                        problems.append((op, 'sent velocity', c))
                    braking = ~window(sent, c, config.model) & ~must_brake(
                        sent, c, arm, config.model)
                    if np.any(braking):
                        problems.append((op, 'sent acceleration', (c - sent) / DT))
                sent = c
                moved = arm + c * DT
                model = config.model
                if config.settings.enforce_limits and not unseen and (
                        np.any(moved > np.maximum(model.upper, arm) + SLACK)
                        or np.any(moved < np.minimum(model.lower, arm) - SLACK)):
                    problems.append((op, 'arm beyond a limit', moved - np.clip(
                        moved, model.lower, model.upper)))
                arm = moved
            else:
                arm = arm + share * (report.q - arm)
            q, v = report.q, report.velocity
    for goal in goals:
        if goal is not tracker.goal:
            plan = goal.plan
            if plan.outcome is None:
                problems.append(('path not followed without an outcome', goal))


@pytest.mark.parametrize('interface', ['position', 'velocity'])
@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(OPS)
def test_random_sequences_keep_every_limit(interface, ops):
    """
    Check every command of random goals, paths, cancels, changes, silences and pushes.

    With velocity commands, every velocity sent and the arm that integrates them too.
    """
    problems = []
    run_sequence(interface, ops, problems)
    assert not problems, problems[:3]


def test_an_arm_pushed_beyond_a_limit_as_it_brakes_is_not_driven_further_out():
    """
    Pushed while it brakes outward, the arm reads farther beyond a limit than commanded.

    The node holds that reading as an offset, but the arm may be there: it is stopped at once
    (harder than the deceleration limits: none could stop it before the limit).
    """
    problems = []
    run_sequence('velocity', [('point', 1), ('point', 607574), ('point', 0), ('cancel', 1),
                              ('push', 1)], problems)
    assert not problems, problems[:3]


def test_an_integrating_arm_braking_before_a_limit_through_a_short_silence_is_not_sped_up():
    """
    Silent for less than state_timeout while it brakes from a path before a limit.

    The commands leave the last state behind; starting from it again, at the velocity it was
    measured with, would drive the arm past the limit.
    """
    problems = []
    run_sequence('velocity', [('point', 0), ('point', 362879), ('point', 308), ('point', 0),
                              ('point', 1), ('speed', 1), ('path', 9360), ('config', 0),
                              ('path', 1), ('silent', 0)], problems)
    assert not problems, problems[:3]


def test_a_path_sent_while_the_arm_is_held_is_refused_saying_why():
    """A point goal sent meanwhile keeps the reason in ik_status's message."""
    tracker, now = GoalTracker(CONFIG), 0.0
    tracker.measure(NAMES, CONFIG.initial_positions.tolist(), [], now, now)
    for _ in range(40):         # silent from here on: 0.4 s > state_timeout
        now += DT
        report = tracker.cycle(now)
    assert report.feedback == Feedback.STALE
    reason = report.message
    assert reason.startswith('no good measured joint state')
    with pytest.raises(RequestError, match='the arm is held: no good measured joint state'):
        tracker.follow_path(np.linspace(MODEL.position(tracker.q), TARGET, 50), None)
    tracker.follow(Goal(Mode.POINT, TARGET))
    now += DT
    report = tracker.cycle(now)
    assert report.feedback == Feedback.STALE and report.message == reason


def test_velocity_commands_follow_limits_not_enforced_as_position_commands_do():
    """Joint2 sent 0.6 rad past its limit: both forms take the arm there, without a resync."""
    beyond = CONFIG.initial_positions.copy()
    beyond[1] = 2.2                      # joint2's limit: 1.588 rad
    arms = {}
    for interface in ('position', 'velocity'):
        config = load_config(overrides={
            'feedback': True, 'command_interface': interface, 'enforce_limits': False,
            'initial_positions': [0.0, 1.55, 0.0, 1.2, 0.0, 0.5, 0.0]})
        tracker, now, arm = GoalTracker(config), 0.0, config.initial_positions.copy()
        tracker.follow(Goal(Mode.POINT, MODEL.position(beyond)))
        for _ in range(200):
            tracker.measure(NAMES, arm.tolist(), [], now, now)
            now += DT
            report = tracker.cycle(now)
            arm = (arm + report.command_velocity * DT if interface == 'velocity'
                   else report.q.copy())
        arms[interface] = arm
        assert report.resyncs == 0, (interface, report.resyncs, arm[1], report.q[1])
    assert arms['velocity'][1] > MODEL.upper[1] + 0.5


def test_a_path_sent_before_a_period_has_started_from_the_measured_state_is_refused():
    """The executor can call between the loop's taking the first state and its period."""
    tracker, now = GoalTracker(CONFIG), 0.0
    arm = CONFIG.initial_positions + 0.05
    tracker.measure(NAMES, arm.tolist(), [], now, now)
    path = np.linspace(MODEL.position(arm), TARGET, 50)
    with pytest.raises(RequestError, match='no period has started from a measured joint'):
        tracker.follow_path(path, None)
    now += DT
    tracker.cycle(now)
    goal = tracker.follow_path(path, None)
    np.testing.assert_array_equal(goal.plan.job.q0, arm)
    now += DT
    tracker.cycle(now)
    assert goal.plan.outcome is None, goal.plan.reason

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The arm in the loop without ROS: the tracker with feedback, a fake clock, a simulated arm.

The arm simulated here lags (first order), blocks joints and goes silent.
"""

from decimal import Decimal
import math

from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
from pa10_active_set_ik import ConfigError, RequestError
from pa10_active_set_ik.ros.feedback import ArmFeedback, ChainOrder, Feedback, LEASH_FRACTION
from pa10_active_set_ik.ros.files import load_config
from pa10_active_set_ik.ros.tracker import Goal, GoalTracker, Mode
from pa10_active_set_ik.ros.velocity_commands import IN_FLIGHT_TIME
import pytest

CONFIG = load_config(overrides={'feedback': True})
MODEL = CONFIG.model
DT = CONFIG.period
NAMES = list(MODEL.joint_names)
TOLERANCE = CONFIG.feedback.resync_tolerance
FAR = np.array([1.0, 0.2, -0.5, 1.8, 0.3, -0.4, 0.6])      # far from initial_positions
TARGET = np.array([0.45, 0.15, 0.75])


class SimulatedArm:
    """The arm the node commands: a first-order lag of ``lag`` s; blocked joints hold."""

    def __init__(self, q, lag: float = 0.0):
        self.q, self.lag, self.blocked = np.array(q, dtype=float), lag, set()

    def follow(self, command, dt: float):
        share = 1.0 if self.lag == 0 else 1.0 - math.exp(-dt / self.lag)
        moved = self.q + share * (np.asarray(command) - self.q)
        held = np.array([name in self.blocked for name in NAMES])
        self.q = np.where(held, self.q, moved)


class Loop:
    """The tracker, the arm and a fake clock, one control period per :meth:`period`."""

    def __init__(self, arm: SimulatedArm, config=CONFIG):
        self.tracker, self.arm, self.now = GoalTracker(config), arm, 0.0
        self.silent = False
        self.velocities = []         # a JointState without velocities: the arm's unknown
        self.reports = []

    def period(self, measured=True):
        if measured and not self.silent:
            self.measured = self.arm.q.copy()
            self.tracker.measure(NAMES, self.measured.tolist(), self.velocities, self.now,
                                 self.now)
        self.now += DT
        report = self.tracker.cycle(self.now)
        if report.command:
            self.arm.follow(report.q, DT)
        self.reports.append(report)
        return report


def assert_command_within_limits(report, q, velocity, model=MODEL):
    """Check a command's step from (q, velocity) against the limits."""
    assert np.all(report.q >= model.lower) and np.all(report.q <= model.upper)
    moved = (report.q - q) / DT
    np.testing.assert_allclose(report.velocity, moved, atol=1e-9)
    assert np.all(np.abs(moved) <= model.velocity_limits * (1 + 1e-9))
    change = np.abs(moved - velocity) / DT
    assert np.all(change <= model.acceleration_limits * (1 + 1e-9) + 1e-9), change


def test_nothing_is_commanded_until_a_measured_state_then_it_starts_from_it_at_rest():
    loop = Loop(SimulatedArm(FAR))
    waiting = loop.period(measured=False)
    assert not waiting.command and waiting.feedback == Feedback.WAITING
    assert waiting.message.startswith('waiting for a measured joint state')
    first = loop.period()
    assert first.command and first.feedback == Feedback.TRACKING
    np.testing.assert_array_equal(first.q, FAR)             # idle: the measured state itself
    np.testing.assert_array_equal(first.velocity, np.zeros(MODEL.n))
    assert first.message == 'started from the measured joint state' and first.resyncs == 0


def test_a_lagging_arm_chasing_a_moving_target_keeps_the_gap_bounded_without_resyncs():
    loop = Loop(SimulatedArm(CONFIG.initial_positions, lag=5 * DT))
    loop.period()
    q, velocity = loop.tracker.q, loop.tracker.velocity
    for k in range(600):       # a 0.15 m circle, once around in 3 s
        angle = 2 * math.pi * k * DT / 3.0
        loop.tracker.follow(Goal(Mode.POINT, TARGET + 0.15 * np.array(
            [math.cos(angle), math.sin(angle), 0.0])))
        report = loop.period()
        assert_command_within_limits(report, q, velocity)
        assert np.all(np.abs(report.q - loop.arm.q) <= TOLERANCE)
        q, velocity = report.q, report.velocity
    assert loop.reports[-1].resyncs == 0
    gaps = [r.measured_gap for r in loop.reports[2:]]
    assert max(gaps) <= TOLERANCE and max(gaps) > 0.01      # it lags, within the band


def test_a_blocked_joint_is_held_by_the_band_and_released_without_a_jump():
    loop = Loop(SimulatedArm(CONFIG.initial_positions))
    loop.period()
    loop.tracker.follow(Goal(Mode.POINT, MODEL.position(
        CONFIG.initial_positions + [0.0, 0.0, 0.0, -0.6, 0.0, 0.0, 0.0])))
    loop.arm.blocked = {'joint4'}
    blocked = loop.arm.q[3]
    for _ in range(100):
        report = loop.period()
        assert abs(report.q[3] - blocked) <= LEASH_FRACTION * TOLERANCE + 1e-9
    loop.arm.blocked = set()
    q, velocity = loop.tracker.q, loop.tracker.velocity
    for _ in range(200):
        report = loop.period()
        assert_command_within_limits(report, q, velocity)
        q, velocity = report.q, report.velocity
    assert report.converged and report.resyncs == 0


def test_an_arm_moved_away_is_resynchronised_and_the_next_command_starts_from_it():
    loop = Loop(SimulatedArm(CONFIG.initial_positions))
    loop.period()
    loop.tracker.follow(Goal(Mode.POINT, TARGET))
    for _ in range(20):
        loop.period()
    loop.arm.q = loop.arm.q + np.array([0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0])   # pushed by hand
    report = loop.period()
    assert report.resyncs == 1 and report.resync_joints == ('joint3',)
    assert report.message.startswith('resynchronised: joint3 left the command by more than')
    # From the measured state at rest: one period's acceleration at most.
    assert_command_within_limits(report, loop.measured, np.zeros(MODEL.n))


def silent_for(loop, periods, q, velocity):
    """Run ``periods`` periods of a silent arm; check each command; return the last state."""
    loop.silent = True
    for _ in range(periods):
        report = loop.period()
        assert_command_within_limits(report, q, velocity)
        q, velocity = report.q, report.velocity
    loop.silent = False
    return report, q, velocity


def test_a_silent_arm_makes_the_node_brake_and_hold_then_follow_on_from_its_commands():
    loop = Loop(SimulatedArm(CONFIG.initial_positions))
    loop.period()
    loop.tracker.follow(Goal(Mode.POINT, TARGET))
    for _ in range(30):
        loop.period()
    assert np.any(loop.tracker.velocity)
    periods = int(CONFIG.feedback.state_timeout / DT) + 60
    report, q, velocity = silent_for(loop, periods, loop.tracker.q, loop.tracker.velocity)
    assert report.feedback == Feedback.STALE and not np.any(report.velocity)
    assert 'no good measured joint state for' in report.message
    back = loop.period()
    assert back.feedback == Feedback.TRACKING and back.resyncs == 0
    assert back.message == ('measured joint state back within resync_tolerance: following on '
                            'from the commands')
    assert_command_within_limits(back, q, velocity)


def test_an_arm_back_from_a_stall_with_an_old_state_is_not_commanded_back_to_it():
    """
    The arm stalled (its host did): silent, and not following; it speaks again from there.

    The commands went on within the band around its last state, so they go on from where
    they are: a start from the old state would be a jump back to it.
    """
    loop = Loop(SimulatedArm(CONFIG.initial_positions))
    loop.period()
    loop.tracker.follow(Goal(Mode.POINT, TARGET))
    for _ in range(20):
        loop.period()
    loop.arm.blocked = set(NAMES)
    periods = int(CONFIG.feedback.state_timeout / DT) + 5
    report, q, velocity = silent_for(loop, periods, loop.tracker.q, loop.tracker.velocity)
    assert report.feedback == Feedback.STALE
    assert np.any(np.abs(q - loop.arm.q) > 2 * MODEL.velocity_limits * DT)   # a jump to it
    loop.arm.blocked = set()
    for _ in range(50):
        report = loop.period()
        assert report.feedback == Feedback.TRACKING and report.resyncs == 0
        assert_command_within_limits(report, q, velocity)
        q, velocity = report.q, report.velocity


def test_velocity_commands_come_to_rest_while_the_state_is_stale():
    """The arm integrates half of each velocity command: its drift is being corrected."""
    config = load_config(overrides={'feedback': True, 'command_interface': 'velocity'})
    tracker, now, arm = GoalTracker(config), 0.0, config.initial_positions.copy()
    tracker.follow(Goal(Mode.POINT, TARGET))
    sent = np.zeros(MODEL.n)
    for k in range(200):
        if k < 20:                  # then silent
            tracker.measure(NAMES, arm.tolist(), [], now, now)
        now += DT
        report = tracker.cycle(now)
        arm = arm + 0.5 * report.command_velocity * DT
        change = np.abs(report.command_velocity - sent) / DT
        assert np.all(change <= np.maximum(MODEL.acceleration_limits,
                                           MODEL.deceleration_limits) * (1 + 1e-9) + 1e-9)
        sent = report.command_velocity
    assert report.feedback == Feedback.STALE
    np.testing.assert_array_equal(report.command_velocity, np.zeros(MODEL.n))


def test_the_arm_is_at_rest_once_its_velocity_command_is_a_period_of_braking_from_zero():
    """What the node waits for at a signal before it sends a velocity controller zero."""
    config = load_config(overrides={'feedback': True, 'command_interface': 'velocity'})
    tracker, now, arm = GoalTracker(config), 0.0, config.initial_positions.copy()
    assert tracker.at_rest
    tracker.follow(Goal(Mode.POINT, TARGET))
    for k in range(60):
        if k == 30:
            tracker.close()        # as the node stops: hold, brake
        tracker.measure(NAMES, arm.tolist(), [], now, now)
        now += DT
        report = tracker.cycle(now)
        arm = arm + report.command_velocity * DT
        braked = np.all(np.abs(report.command_velocity) <= MODEL.deceleration_limits * DT)
        assert tracker.at_rest == (not report.velocity.any() and braked)
        if k == 29:
            assert not tracker.at_rest         # moving towards the target
    assert tracker.at_rest


def test_an_arm_moved_while_silent_is_resynchronised_when_it_speaks_again():
    loop = Loop(SimulatedArm(CONFIG.initial_positions))
    loop.period()
    periods = int(CONFIG.feedback.state_timeout / DT) + 5
    silent_for(loop, periods, loop.tracker.q, loop.tracker.velocity)
    loop.arm.q = loop.arm.q + [0.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0]       # moved by hand
    back = loop.period()
    assert back.resyncs == 1 and back.resync_joints == ('joint5',)
    assert back.message.startswith('resynchronised: joint5 left the command by more than')
    assert_command_within_limits(back, loop.measured, np.zeros(MODEL.n))


def test_an_arm_back_from_a_silence_farther_beyond_a_limit_is_held_saying_why():
    """Pushed past joint2's limit while silent: still held, and the reason is the new one."""
    loop = Loop(SimulatedArm(CONFIG.initial_positions))
    loop.period()
    periods = int(CONFIG.feedback.state_timeout / DT) + 5
    report, _, _ = silent_for(loop, periods, loop.tracker.q, loop.tracker.velocity)
    assert report.feedback == Feedback.STALE
    assert loop.tracker.message.startswith('no good measured joint state')
    loop.arm.q[1] = MODEL.upper[1] + 0.4
    loop.arm.blocked = {'joint2'}         # held there by a hand
    for _ in range(5):
        report = loop.period()
    assert report.feedback == Feedback.STALE and report.measured_age < 0.05
    assert 'joint2 farther beyond a limit than commanded' in loop.tracker.message
    silent_for(loop, periods, loop.tracker.q, loop.tracker.velocity)
    assert loop.tracker.message.startswith('no good measured joint state')


def test_a_state_beyond_a_limit_moves_only_back_inside():
    outside = CONFIG.initial_positions.copy()
    outside[1] = MODEL.upper[1] + 0.01
    loop = Loop(SimulatedArm(outside))
    first = loop.period()
    assert 'measured joint2 0.01 rad beyond its upper limit: moving it only back inside' in \
        first.message
    loop.tracker.follow(Goal(Mode.POINT, MODEL.position(outside)))    # it wants to stay out
    previous = first.q[1]
    for _ in range(50):
        report = loop.period()
        assert report.q[1] <= previous + 1e-15
        previous = report.q[1]


def test_a_state_that_crosses_a_limit_while_tracking_is_reported_once_per_crossing():
    """The arm overshooting a soft limit its commands press on, within resync_tolerance."""
    start = CONFIG.initial_positions.copy()
    start[1] = MODEL.upper[1] - 0.005
    config = load_config(overrides={'feedback': True, 'initial_positions': start.tolist()})
    loop = Loop(SimulatedArm(start), config)
    loop.period()
    messages = []
    for beyond in (-0.01, 0.004, 0.006, -0.002, 0.003):       # of joint2's upper limit
        q = loop.tracker.q.copy()
        q[1] = MODEL.upper[1] + beyond
        loop.tracker.measure(NAMES, q.tolist(), [], loop.now, loop.now)
        loop.now += DT
        report = loop.tracker.cycle(loop.now)
        assert report.feedback == Feedback.TRACKING and report.resyncs == 0
        assert report.q[1] <= MODEL.upper[1]
        messages.append(report.message)
    assert messages[0] == 'started from the measured joint state'
    assert messages[2] == messages[1] and messages[4] != messages[1]
    assert messages[3] == 'measured joint state back inside the position limits'
    assert 'measured joint2 0.003 rad beyond its upper limit' in messages[4]
    assert 'measured joint2 0.004 rad beyond its upper limit: moving it only back inside' in \
        messages[1]


def test_a_state_beyond_a_limit_not_enforced_is_not_reported():
    config = load_config(overrides={'feedback': True, 'enforce_limits': False})
    outside = config.initial_positions.copy()
    outside[1] = MODEL.upper[1] + 0.01
    first = Loop(SimulatedArm(outside), config).period()
    assert first.message == 'started from the measured joint state'


@pytest.mark.parametrize('names, positions, reason', [
    (NAMES, [0.0] * 6, '7 names but 6 positions'),
    (NAMES[:6] + ['joint6'], [0.0] * 7, r"joints named more than once: \['joint6'\]"),
    (NAMES[1:] + ['gripper'], [0.0] * 7, r"chain joints missing: \['joint1'\]"),
    (NAMES, [0.0, math.nan, 0, 0, 0, 0, 0], r"positions not finite: \['joint2'\]"),
    # Only the Python API can send these: an int too large for a float, and no number.
    (NAMES, [0, 0, -10 ** 400, 0, 0, 0, 0], r"positions beyond \+-1e\+06 rad: \['joint3'\]"),
    (NAMES, [0.0, 0.0, 0.0, '0.5', 0.0, 0.0, 0.0], 'positions not numbers'),
    (NAMES, [0.0, 0.0, 0.0, 0.0, None, 0.0, 0.0], 'positions not numbers'),
    # A Decimal NaN signals when ordered.
    (NAMES, [0.0] * 6 + [Decimal('sNaN')], 'positions not numbers'),
    (NAMES, [Decimal('NaN')] + [0.0] * 6, 'positions not numbers'),
    # Each name twice: the reason names ten and the count (it is published in ik_status).
    (NAMES + [f'x{k}' for k in range(3000)] * 2, [0.0] * 6007,
     r"^3000 joints named more than once: \['x0', 'x1', 'x10', 'x100', 'x1000', 'x1001', "
     r"'x1002', 'x1003', 'x1004', 'x1005'\]$"),
])
def test_bad_measured_states_are_refused_and_counted(names, positions, reason):
    loop = Loop(SimulatedArm(CONFIG.initial_positions))
    loop.period()
    with pytest.raises(RequestError, match=reason):
        loop.tracker.measure(names, positions, [], loop.now, loop.now)
    assert loop.period(measured=False).measured_rejected == 1


def test_an_arm_whose_states_are_all_refused_goes_stale_saying_why():
    """States that come but are refused (NaN) are no silence: the message says so."""
    loop = Loop(SimulatedArm(CONFIG.initial_positions))
    loop.period()
    bad = [math.nan] + CONFIG.initial_positions.tolist()[1:]
    for _ in range(int(CONFIG.feedback.state_timeout / DT) + 5):
        with pytest.raises(RequestError):
            loop.tracker.measure(NAMES, bad, [], loop.now, loop.now)
        report = loop.period(measured=False)
    stale = [r for r in loop.reports if r.feedback == Feedback.STALE]
    assert stale and stale[0].message.startswith('no good measured joint state for')
    assert "the last one refused: positions not finite: ['joint1']" in stale[0].message
    assert loop.period().feedback == Feedback.TRACKING        # a good one: back
    for _ in range(int(CONFIG.feedback.state_timeout / DT) + 5):
        report = loop.period(measured=False)                   # then silence alone
    assert report.feedback == Feedback.STALE
    assert report.message.startswith('no good') and 'refused' not in report.message


def test_measured_states_come_in_any_order_with_other_joints_but_not_from_the_past():
    order = NAMES[::-1] + ['gripper']
    q, _, _ = ChainOrder(tuple(NAMES)).state(order, list(range(7, 0, -1)) + [5.0], [])
    np.testing.assert_array_equal(q, np.arange(1, 8))
    loop = Loop(SimulatedArm(CONFIG.initial_positions))
    loop.tracker.measure(NAMES, CONFIG.initial_positions.tolist(), [], 2.0, 2.0)
    with pytest.raises(RequestError, match='older than the last measured state'):
        loop.tracker.measure(NAMES, CONFIG.initial_positions.tolist(), [], 1.0, 2.1)


def measured(tracker, stamp: float, received: float) -> bool:
    """Measure the initial positions; return whether the state was taken."""
    try:
        tracker.measure(NAMES, CONFIG.initial_positions.tolist(), [], stamp, received)
    except RequestError:
        return False
    return True


def test_after_one_state_stamped_in_the_future_the_stamps_start_again_past_state_timeout():
    tracker, now = GoalTracker(CONFIG), 1000.0
    assert measured(tracker, now, now)
    tracker.cycle(now)
    assert measured(tracker, now + 3600.0, now + DT)      # a robot's clock stepped ahead
    timeout, taken = CONFIG.feedback.state_timeout, []
    for _ in range(round(3 * timeout / DT)):
        now += DT
        taken.append(measured(tracker, now, now))
        report = tracker.cycle(now)
    refused = taken.index(True)
    assert not any(taken[:refused]) and all(taken[refused:])
    assert refused * DT == pytest.approx(timeout, abs=2 * DT)
    assert report.feedback == Feedback.TRACKING and report.measured_stamp == now


@pytest.mark.parametrize('period_first', [False, True], ids=['state first', 'period first'])
def test_after_the_clock_went_back_the_stamps_start_again(period_first):
    """
    A simulator reset on sim time: its clock and stamps start again from 0.

    Also where a period runs after the reset before its first state (a simulator paused on
    reset, or publishing slower than control_rate): that period ages the newest from now.
    """
    tracker, now = GoalTracker(CONFIG), 100.0
    for _ in range(20):
        now += DT
        assert measured(tracker, now, now)
        tracker.cycle(now)
    now = 0.0
    if period_first:
        tracker.cycle(DT / 2)
    for _ in range(5):
        now += DT
        assert measured(tracker, now, now)
        report = tracker.cycle(now)
    assert report.feedback == Feedback.TRACKING
    assert report.measured_stamp == now and 0.0 <= report.measured_age < DT


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.permutations(NAMES + ['gripper', 'finger']), st.integers(0, 2),
                          st.booleans()), min_size=1, max_size=6), st.integers(0, 10**6))
def test_the_chain_is_read_from_any_order_however_the_names_change(messages, seed):
    """The kept index never outlives the names it was found for (oracle: a dict by name)."""
    rng = np.random.default_rng(seed)
    order = ChainOrder(tuple(NAMES))
    for names, extra, twice in messages:
        names = list(names[:len(names) - extra]) + ([names[0]] if twice else [])
        positions, velocities = rng.uniform(-1, 1, len(names)), rng.uniform(-1, 1, len(names))
        missing = set(NAMES) - set(names)
        if twice or missing:
            with pytest.raises(RequestError, match='named more than once' if twice else
                               'chain joints missing'):
                order.state(names, positions, velocities)
            continue
        q, velocity, _ = order.state(names, positions, velocities)
        by_name = dict(zip(names, zip(positions, velocities)))
        np.testing.assert_array_equal(q, [by_name[name][0] for name in NAMES])
        np.testing.assert_array_equal(velocity, [by_name[name][1] for name in NAMES])


VALUE = st.one_of(st.floats(-4.0, 4.0), st.sampled_from([math.nan, math.inf, -math.inf, 1e308]))


LIMIT = st.one_of(st.floats(-4.0, 4.0), st.sampled_from([math.inf, 2e6]))


@settings(max_examples=300, deadline=None)
@given(st.integers(1, 3), st.data())
def test_a_state_is_refused_exactly_when_a_chain_position_is_not_finite_or_absurd(
        size, data):
    """
    Chains of one joint and more, names repeated as the same tuple, values of any size.

    1e308 is finite but absurd, and NaN fails every comparison of the one pass. A state taken
    is outside exactly when a position is beyond the limits checked (none, or any, infinite
    ones too); its velocities are the chain's as sent, None when the message has none.
    """
    chain = tuple(f'joint_{k}' for k in range(size))
    order, names = ChainOrder(chain), None
    for _ in range(data.draw(st.integers(1, 5))):
        limits = data.draw(st.none() | st.tuples(*[st.tuples(LIMIT, LIMIT)] * size))
        if limits is not None:
            limits = (np.array([-a for a, _ in limits]), np.array([b for _, b in limits]))
        order.set_limits(limits)
        if names is None or data.draw(st.booleans()):
            names = tuple(data.draw(st.permutations(chain + ('gripper',))))
        positions = data.draw(st.lists(VALUE, min_size=len(names), max_size=len(names)))
        velocities = data.draw(st.lists(VALUE, min_size=len(names), max_size=len(names))
                               | st.just([]))
        by_name = dict(zip(names, zip(positions, velocities or [0.0] * len(names))))
        wanted_q = [by_name[name][0] for name in chain]
        if not all(map(math.isfinite, wanted_q)):
            with pytest.raises(RequestError, match='positions not finite'):
                order.state(names, tuple(positions), tuple(velocities))
            continue
        if max(map(abs, wanted_q)) > 1e6:
            with pytest.raises(RequestError, match=r'positions beyond \+-1e\+06 rad'):
                order.state(names, tuple(positions), tuple(velocities))
            continue
        q, velocity, outside = order.state(names, tuple(positions), tuple(velocities))
        np.testing.assert_array_equal(q, wanted_q)
        if velocities:
            np.testing.assert_array_equal(velocity, [by_name[name][1] for name in chain])
        else:
            assert velocity is None
        assert outside == (limits is not None and bool(
            np.any((np.array(wanted_q) < limits[0]) | (np.array(wanted_q) > limits[1]))))


@pytest.mark.parametrize('velocities, moving', [
    ([], 0.0), ([0.3] * 7, 0.3), ([0.3] * 6 + [math.nan], 0.0), ([0.3] * 6 + [math.inf], 0.0),
    ([5.0] * 7, 5.0), ([0.3] * 6 + [10 ** 400], 0.0), ([0.3] * 6 + ['0.3'], 0.0),
    ([0.3] * 6 + [None], 0.0), ([0.3] * 6 + [1j], 0.0), ([0.3] * 6 + [Decimal('sNaN')], 0.0),
    ([0.3] * 6 + [Decimal('NaN')], 0.0), ([Decimal('0.3')] * 7, 0.3)])
def test_a_start_moves_at_the_measured_velocity_where_every_joint_gives_a_finite_one(
        velocities, moving):
    """0 where one is missing, not finite or no number (no such interface); limited."""
    feedback = ArmFeedback(CONFIG.feedback, tuple(NAMES))
    feedback.measure(NAMES, CONFIG.initial_positions.tolist(), velocities, 1.0, 1.0)
    step = feedback.step(1.0, DT, CONFIG.initial_positions, np.zeros(MODEL.n), MODEL)
    assert step.resynced
    np.testing.assert_array_equal(step.velocity, np.minimum(moving, MODEL.velocity_limits))


def test_a_state_started_from_is_not_started_from_again_however_far_the_commands_moved():
    """
    Once started from a state, the commands go on from their own state until a newer one comes.

    Again from it, they would take the arm back to where it was and at the velocity it had
    then: an arm braking before a limit during a short silence would speed up towards it.
    Beyond resync_tolerance of it, they brake to rest and hold until a newer state.
    """
    feedback = ArmFeedback(CONFIG.feedback, tuple(NAMES))
    feedback.measure(NAMES, CONFIG.initial_positions.tolist(), [1.0] * MODEL.n, 1.0, 1.0)
    start = feedback.step(1.0, DT, CONFIG.initial_positions, np.zeros(MODEL.n), MODEL)
    assert start.resynced
    moved_on = CONFIG.initial_positions + 3 * TOLERANCE
    braking = np.full(MODEL.n, 0.2)
    step = feedback.step(1.0 + DT, DT, moved_on, braking, MODEL)
    assert step.status == Feedback.STALE and not step.resynced    # they brake from where they are
    assert step.message.startswith('commands ') and 'no newer state' in step.message
    np.testing.assert_array_equal(step.q, moved_on)
    np.testing.assert_array_equal(step.velocity, braking)
    assert feedback.resyncs == 0
    feedback.measure(NAMES, CONFIG.initial_positions.tolist(), [], 1.0 + DT, 1.0 + DT)
    assert feedback.step(1.0 + 2 * DT, DT, moved_on, braking, MODEL).resynced


def test_a_hold_for_a_state_beyond_a_limit_goes_on_until_a_newer_state():
    """In the periods after it arrives the state is not judged again: nor is the hold it began."""
    feedback = ArmFeedback(CONFIG.feedback, tuple(NAMES))
    feedback.set_limits((MODEL.lower, MODEL.upper))
    home = CONFIG.initial_positions
    feedback.measure(NAMES, home.tolist(), [], 1.0, 1.0)
    assert feedback.step(1.0, DT, home, np.zeros(MODEL.n), MODEL).resynced
    commanded = home.copy()
    commanded[1] = MODEL.upper[1] - 0.1
    read = commanded.copy()
    read[1], read[3] = MODEL.upper[1] + 0.15, commanded[3] + 0.3   # farther out, and off
    feedback.measure(NAMES, read.tolist(), [], 1.0 + DT, 1.0 + DT)
    held = feedback.step(1.0 + DT, DT, commanded, np.zeros(MODEL.n), MODEL)
    assert held.status == Feedback.STALE and held.message.startswith('measured joint state off')
    braked = commanded.copy()
    braked[1] = MODEL.upper[1] - 0.04       # joint2 back within the tolerance of the reading
    again = feedback.step(1.0 + 2 * DT, DT, braked, np.zeros(MODEL.n), MODEL)
    assert again.status == Feedback.STALE and again.distrusted == tuple(read.tolist())
    assert feedback.hold_reason == held.message and not again.resynced


NARROWER = load_config(overrides={'feedback': True, 'resync_tolerance': TOLERANCE / 4})


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.floats(0.0, 0.1), st.lists(st.tuples(st.integers(0, 299), st.sampled_from(
    ['block', 'release', 'push', 'silent', 'speak', 'narrow', 'widen'])), max_size=6),
    st.integers(0, 10**6))
def test_every_command_is_within_the_limits_from_the_last_or_the_measured_state(
        lag, events, seed):
    """
    Check that whatever the arm does, each command is one period's step within the limits.

    The tolerance is narrowed (and widened back) at run time too.
    """
    rng = np.random.default_rng(seed)
    loop = Loop(SimulatedArm(CONFIG.initial_positions, lag))
    loop.period()
    events = dict(events)
    q, velocity = loop.tracker.q, loop.tracker.velocity
    resyncs = 0
    for k in range(300):
        loop.tracker.follow(Goal(Mode.POINT, TARGET + 0.2 * np.sin([k / 40, k / 55, k / 70])))
        event = events.get(k)
        if event == 'block':
            loop.arm.blocked = {rng.choice(NAMES)}
        elif event == 'release':
            loop.arm.blocked = set()
        elif event == 'push':
            loop.arm.q = np.clip(loop.arm.q + rng.uniform(-0.4, 0.4, MODEL.n), MODEL.lower,
                                 MODEL.upper)
        elif event in ('narrow', 'widen'):
            loop.tracker.reconfigure(NARROWER if event == 'narrow' else CONFIG)
        loop.silent = {'silent': True, 'speak': False}.get(event, loop.silent)
        report = loop.period()
        gap = np.abs(q - loop.measured).max()         # the last command's, before this step
        resynced = report.resyncs > resyncs
        if resynced:                        # started again from the measured state, at rest
            q, velocity, resyncs = loop.measured, np.zeros(MODEL.n), report.resyncs
        assert_command_within_limits(report, q, velocity)
        if report.feedback == Feedback.TRACKING:
            # Within the tolerance before the step, or a resync; a pushed arm can leave the
            # command moving away, one period's step past it, until the next period resyncs.
            assert gap <= TOLERANCE + 1e-9 or resynced
            assert np.all(np.abs(report.q - loop.measured)
                          <= TOLERANCE + MODEL.velocity_limits * DT + 1e-9)
        q, velocity = report.q, report.velocity


def test_a_resync_starts_from_the_measured_velocity_where_the_state_gives_one():
    loop = Loop(SimulatedArm(CONFIG.initial_positions))
    loop.period()
    loop.tracker.follow(Goal(Mode.POINT, TARGET))
    for _ in range(10):
        loop.period()
    moving = np.array([0.0, 0.0, 0.6, 0.0, 0.0, 0.0, 0.0])      # rad/s: pushed by hand
    loop.arm.q = loop.arm.q + [0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0]
    loop.velocities = moving.tolist()
    report = loop.period()
    assert report.resyncs == 1
    assert_command_within_limits(report, loop.measured, moving)     # from its motion


def test_a_node_that_stalls_does_not_take_its_own_stall_for_a_silent_arm():
    """The state is old only because no period ran: it is not stale, no resync follows."""
    loop = Loop(SimulatedArm(CONFIG.initial_positions))
    loop.period()
    loop.tracker.follow(Goal(Mode.POINT, TARGET))
    for _ in range(10):
        loop.period()
    loop.now += 2 * CONFIG.feedback.state_timeout              # the whole node stalled
    report = loop.period(measured=False)
    assert report.feedback == Feedback.TRACKING and report.resyncs == 0


@pytest.mark.parametrize('offset, tolerance', [(0.3, 0.2), (-0.06, 0.05)])
def test_an_arm_whose_state_reads_off_its_commands_is_held_inside_the_limits(offset, tolerance):
    """Idle, joint2 read ``offset`` off (mock_arm's position_offset): no runaway."""
    config = load_config(overrides={'feedback': True, 'resync_tolerance': tolerance})
    tracker, now, arm = GoalTracker(config), 0.0, config.initial_positions.copy()
    shift = np.zeros(MODEL.n)
    shift[1] = offset
    previous, messages = arm, []
    for _ in range(300):
        tracker.measure(NAMES, (arm + shift).tolist(), [], now, now)
        now += DT
        report = tracker.cycle(now)
        messages.append(report.message)
        if report.command:
            assert MODEL.within_limits(report.q)
            # a resync's step is the offset, at most
            assert np.all(np.abs(report.q - previous) <= MODEL.velocity_limits * DT
                          + abs(offset) * (1 + 1e-9))
            arm = previous = report.q.copy()          # a stiff position controller
    assert report.feedback == Feedback.STALE and not np.any(report.velocity)
    room = ((MODEL.upper if offset > 0 else -MODEL.lower)[1]
            - np.sign(offset) * config.initial_positions[1])
    assert report.resyncs <= room / abs(offset) + 2       # one offset a resync, to the limit
    assert any('joint2 farther beyond a limit than commanded' in m for m in messages)


def lagging(periods: int) -> Loop:
    """Return a loop whose arm lags five periods behind its commands towards a far target."""
    loop = Loop(SimulatedArm(CONFIG.initial_positions, lag=5 * DT))
    loop.period()
    loop.tracker.follow(Goal(Mode.POINT, TARGET))
    for _ in range(periods):
        loop.period()
    return loop


def test_a_narrower_resync_tolerance_set_at_run_time_pulls_the_commands_in_without_a_resync():
    """The arm has not left its commands, only the parameter changed: no step back to it."""
    loop = lagging(40)
    narrow = 0.05
    assert narrow < np.abs(loop.tracker.q - loop.arm.q).max() <= TOLERANCE      # it lags
    loop.tracker.reconfigure(load_config(overrides={'feedback': True,
                                                    'resync_tolerance': narrow}))
    q, velocity = loop.tracker.q, loop.tracker.velocity
    for _ in range(100):
        report = loop.period()
        assert report.resyncs == 0
        assert_command_within_limits(report, q, velocity)
        q, velocity = report.q, report.velocity
    assert report.measured_gap <= narrow
    # The narrower tolerance is the one in force now: an arm pushed past it is resynced.
    loop.arm.q[3] += 0.1
    report = loop.period()
    assert report.resyncs == 1 and narrow < report.measured_gap < TOLERANCE


def test_a_longer_state_timeout_set_while_stale_holds_until_a_newer_state_comes():
    loop = lagging(20)
    loop.silent = True
    for _ in range(35):
        report = loop.period()
    assert report.feedback == Feedback.STALE
    loop.tracker.reconfigure(load_config(overrides={'feedback': True, 'state_timeout': 5.0}))
    q, velocity = report.q, report.velocity
    for _ in range(20):
        report = loop.period()
        assert report.feedback == Feedback.STALE
        assert report.message.startswith('no good measured joint state')
        assert_command_within_limits(report, q, velocity)
        q, velocity = report.q, report.velocity
    assert not report.velocity.any()
    loop.silent = False
    back = loop.period()
    assert back.feedback == Feedback.TRACKING and back.measured_age <= DT * (1 + 1e-9)


def test_a_state_measured_beyond_a_limit_blocks_only_limits_that_exclude_it_farther():
    tracker, now = GoalTracker(CONFIG), 0.0
    q = CONFIG.initial_positions.copy()
    q[1] = MODEL.upper[1] + 0.06            # a real arm can sit past a soft limit
    tracker.measure(NAMES, q.tolist(), [], now, now)
    tracker.cycle(now + DT)
    tracker.reconfigure(load_config(overrides={'feedback': True, 'resync_tolerance': 0.3}))
    assert tracker.config.feedback.resync_tolerance == 0.3
    narrower = {'feedback': True, 'joint_limits.joint2.max_position': MODEL.upper[1] - 0.1}
    with pytest.raises(ConfigError, match='the current joint state'):
        tracker.reconfigure(load_config(overrides=narrower))


def test_a_solve_ik_without_a_seed_before_the_first_measured_state_is_refused():
    """Not solved from initial_positions, where the arm may not be; with a seed it is."""
    tracker = GoalTracker(CONFIG)
    with pytest.raises(RequestError, match='no measured joint state yet: .* give a seed'):
        tracker.solve_request(TARGET, None, None, None, False)
    seed = CONFIG.initial_positions + 0.1
    assert np.array_equal(tracker.solve_request(TARGET, None, seed, None, False).seed, seed)


@pytest.mark.parametrize('positions', [
    [0, 1, 0, 1, 0, 0, 0], np.array([0, 1, 0, 1, 0, 0, 0]),
    CONFIG.initial_positions.astype(np.float32)], ids=['int list', 'int array', 'float32'])
def test_positions_given_as_ints_or_float32_are_taken_as_float64(positions):
    """The state a start steps from, the tracker's own and a solve_ik seed from it."""
    tracker = GoalTracker(CONFIG)
    tracker.measure(NAMES, positions, [0] * MODEL.n, 0.0, 0.0)
    request = tracker.solve_request(TARGET, None, None, None, False)
    report = tracker.cycle(DT)
    assert report.command and report.resyncs == 0
    for state in (request.seed, report.q, report.velocity, tracker.q, tracker.velocity):
        assert np.asarray(state).dtype == np.float64


def test_a_state_of_other_joints_only_is_passed_over_not_refused():
    """A gripper's driver publishes its own joints on joint_states beside the arm's."""
    assert ChainOrder(tuple(NAMES)).state(['gripper', 'finger'], [0.04, 0.01], []) is None
    tracker = GoalTracker(CONFIG)
    assert tracker.measure(NAMES, CONFIG.initial_positions.tolist(), [], 1.0, 1.0)
    assert not tracker.measure(['gripper'], [0.04], [], 2.0, 2.0)
    report = tracker.cycle(2.0)
    assert report.measured_rejected == 0 and report.measured_stamp == 1.0


# joint1 limited to 2.7 rad, and a target that presses it on that limit.
PRESSING = ({'joint_limits.joint1.has_position_limits': True,
             'joint_limits.joint1.min_position': -3.0,
             'joint_limits.joint1.max_position': 2.7}, np.array([-0.6, 0.02, 0.9]))


def lag_tail(time_constant: float) -> np.ndarray:
    """
    Return how far past a limit a velocity loop's first-order lag may still take each joint.

    Its tail beyond IN_FLIGHT_TIME is not allowed for: the lag leaves exp(-IN_FLIGHT_TIME /
    tau) of its gap (at most the velocity limit times tau) to come.
    """
    if time_constant == 0:
        return np.zeros(MODEL.n)
    return MODEL.velocity_limits * time_constant * math.exp(-IN_FLIGHT_TIME / time_constant)


def velocity_arm(config, target, delay: int = 0, time_constant: float = 0.0,
                 periods: int = 400):
    """
    Return the arm's positions and the velocity commands sent, period by period.

    The arm integrates each command (a velocity controller); with ``time_constant`` its
    position follows that integral with a first-order lag (a velocity loop's response,
    mock_arm's first_order lag). It is measured ``delay`` periods late.
    """
    tracker, now = GoalTracker(config), 0.0
    arm = integral = config.initial_positions.copy()
    history, sent = [arm] * (delay + 1), []
    tracker.follow(Goal(Mode.POINT, target))
    share = 1.0 if time_constant == 0 else 1.0 - math.exp(-DT / time_constant)
    for _ in range(periods):
        tracker.measure(NAMES, history[-1 - delay].tolist(), [], now, now)
        now += DT
        report = tracker.cycle(now)
        if report.command:
            integral = integral + report.command_velocity * DT
            sent.append(report.command_velocity)
        arm = arm + share * (integral - arm)
        history.append(arm)
    return np.array(history[delay + 1:]), np.array(sent)


@pytest.mark.parametrize('every', [2, 5, 10])
def test_an_integrating_arm_that_sends_its_state_sparsely_is_not_driven_ahead_of_its_commands(
        every):
    """
    Its state comes every few periods: the error is corrected once, not until the next comes.

    Against the same state for ten periods, the correction of the arm's drift went on after the
    commands had made it up, and drove the arm ahead of them (0.12 rad here, 1 rad/s off).
    """
    config = load_config(overrides={'feedback': True, 'command_interface': 'velocity'})
    tracker, now = GoalTracker(config), 0.0
    arm = config.initial_positions.copy()
    goal = config.initial_positions + np.array([0.0, 0.0, 0.0, 0.0, 2.5, 0.0, 3.0])
    goal[5] = config.model.upper[5] - 0.05
    tracker.follow(Goal(Mode.POINT, config.model.position(goal)))
    moved = 0.0
    for k in range(400):
        if k % every == 0:
            tracker.measure(NAMES, arm.tolist(), [], now, now)
        now += DT
        report = tracker.cycle(now)
        arm = arm + report.command_velocity * DT
        moved = max(moved, float(np.abs(arm - config.initial_positions).max()))
        np.testing.assert_allclose(arm, report.q, atol=1e-9)      # where it was commanded
    assert moved > 0.5          # it moved far


@pytest.mark.parametrize('every', [1, 10])
def test_an_integrating_arm_that_falls_behind_between_sparse_states_is_brought_to_its_commands(
        every):
    """Its velocity loop gives 0.8 of each command: the correction makes up the drift, once."""
    config = load_config(overrides={'feedback': True, 'command_interface': 'velocity'})
    tracker, now = GoalTracker(config), 0.0
    arm = config.initial_positions.copy()
    goal = config.initial_positions + np.array([0.3, -0.2, 0.2, 0.3, 0.5, -0.3, 0.5])
    tracker.follow(Goal(Mode.POINT, config.model.position(goal)))
    gaps = []
    for k in range(600):
        if k % every == 0:
            tracker.measure(NAMES, arm.tolist(), [], now, now)
        now += DT
        report = tracker.cycle(now)
        arm = arm + 0.8 * report.command_velocity * DT
        gaps.append(float(np.abs(arm - report.q).max()))
    assert max(gaps[:100]) > 0.01            # it fell behind while it moved
    assert max(gaps[-50:]) < 1e-3            # and was brought to its commands at rest


def assert_velocity_commands_within_limits(sent, model):
    assert np.all(np.abs(sent) <= model.velocity_limits * (1 + 1e-9))
    change = np.diff(np.vstack([np.zeros(model.n), sent]), axis=0) / DT
    limit = np.maximum(model.acceleration_limits, model.deceleration_limits)
    assert np.all(np.abs(change) <= limit * (1 + 1e-9) + 1e-9)


@pytest.mark.parametrize('start, delay, time_constant', [
    (2.6, 0, 0.0), (2.6, 2, 0.0), (2.6, 5, 0.0), (2.5, 1, 0.0), (2.5, 3, 0.0), (2.4, 10, 0.0),
    (2.5, 0, 0.02), (2.5, 0, 0.05), (2.4, 3, 0.05)])
def test_velocity_commands_keep_an_arm_measured_late_or_lagging_inside_its_limits(
        start, delay, time_constant):
    """Pressed on a limit from near its velocity limit, the arm measured late or lagging."""
    overrides, target = PRESSING
    config = load_config(overrides={'feedback': True, 'command_interface': 'velocity',
                                    **overrides,
                                    'initial_positions': [start, 0, 0, 0.8, 0, 0.5, 0]})
    arm, sent = velocity_arm(config, target, delay, time_constant)
    assert arm[:, 0].max() <= config.model.upper[0] + 1e-9
    assert arm[:, 0].max() > config.model.upper[0] - 0.01      # it did press on the limit
    assert_velocity_commands_within_limits(sent, config.model)


def test_velocity_commands_the_arm_did_not_take_neither_hold_it_short_nor_take_it_past():
    """One command in five lost on the way to a limit: the arm nearly reaches it, no farther."""
    overrides, target = PRESSING
    config = load_config(overrides={'feedback': True, 'command_interface': 'velocity',
                                    **overrides,
                                    'initial_positions': [2.4, 0, 0, 0.8, 0, 0.5, 0]})
    tracker, now, arm = GoalTracker(config), 0.0, config.initial_positions.copy()
    tracker.follow(Goal(Mode.POINT, target))
    highest = arm[0]
    for k in range(600):
        tracker.measure(NAMES, arm.tolist(), [], now, now)
        now += DT
        report = tracker.cycle(now)
        if k % 5 != 4:
            arm = arm + report.command_velocity * DT
        highest = max(highest, arm[0])
    assert highest <= config.model.upper[0] + 1e-9
    assert arm[0] > config.model.upper[0] - 5e-3       # the lost ones leave it a little short


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.floats(-0.95, 0.95), min_size=7, max_size=7), st.integers(0, 6),
       st.sampled_from([0.0, 0.02, 0.05]), st.integers(0, 10**6))
def test_velocity_commands_keep_every_limit_however_late_or_lagging_the_arm(
        start, delay, time_constant, seed):
    """From anywhere in the joint ranges towards any target, the arm integrating the commands."""
    middle, half = (MODEL.upper + MODEL.lower) / 2, (MODEL.upper - MODEL.lower) / 2
    q0 = middle + np.array(start) * half
    config = load_config(overrides={'feedback': True, 'command_interface': 'velocity',
                                    'initial_positions': q0.tolist()})
    rng = np.random.default_rng(seed)
    target = MODEL.position(middle + rng.uniform(-1.2, 1.2, MODEL.n) * half)   # some beyond
    arm, sent = velocity_arm(config, target, delay, time_constant, periods=150)
    tail = lag_tail(time_constant) + 1e-9
    assert np.all(arm >= MODEL.lower - tail) and np.all(arm <= MODEL.upper + tail)
    assert_velocity_commands_within_limits(sent, MODEL)


def test_a_blocked_joint_resyncs_while_another_sits_a_hair_past_its_limit():
    """Only the joints that left the commands decide whether a resync may start from them."""
    start = CONFIG.initial_positions.copy()
    start[1] = MODEL.upper[1] - 0.05          # joint2 commanded near its limit
    config = load_config(overrides={'feedback': True, 'initial_positions': start.tolist()})
    loop = Loop(SimulatedArm(start), config)
    loop.period()
    q = start.copy()
    q[0] += 2 * TOLERANCE                     # joint1 pushed away
    q[1] = MODEL.upper[1] + 1e-3              # joint2 a hair past its limit, on its command
    loop.tracker.measure(NAMES, q.tolist(), [], loop.now, loop.now)
    report = loop.period(measured=False)
    assert report.feedback == Feedback.TRACKING and report.resyncs == 1
    assert report.resync_joints == ('joint1',)


def test_velocity_commands_come_to_rest_while_stale_after_a_state_beyond_a_limit():
    """No drift correction, nor its bound from the last state, while the state is stale."""
    config = load_config(overrides={'feedback': True, 'command_interface': 'velocity'})
    arm = config.initial_positions.copy()
    arm[1] = MODEL.upper[1] + 0.05
    tracker, now = GoalTracker(config), 0.0
    for k in range(300):
        if k < 10:                                  # then the driver is silent
            tracker.measure(NAMES, arm.tolist(), [], now, now)
        now += DT
        report = tracker.cycle(now)
        if report.command:
            arm = arm + report.command_velocity * DT
    assert report.feedback == Feedback.STALE
    np.testing.assert_array_equal(report.command_velocity, np.zeros(MODEL.n))
    assert arm[1] <= MODEL.upper[1] + 0.05 + 1e-12        # no farther beyond than it was
    arm[1] = MODEL.upper[1]
    assert MODEL.within_limits(arm)


def _pushed_past_the_limit_and_released(config):
    """joint2 pushed by hand at 0.5 rad/s to 0.15 rad past its upper limit; it stays there."""
    arm = config.initial_positions.copy()
    arm[1] = 1.2
    tracker, now = GoalTracker(config), 0.0
    for k in range(1000):
        if 10 <= k and arm[1] < MODEL.upper[1] + 0.15:
            arm[1] += 0.5 * DT
        if k == 200:
            tracker.follow(Goal(Mode.POINT, TARGET))
        tracker.measure(NAMES, arm.tolist(), [], now, now)
        now += DT
        report = tracker.cycle(now)
    return report


def test_limits_not_enforced_do_not_hold_an_arm_pushed_past_them():
    config = load_config(overrides={'feedback': True, 'enforce_limits': False})
    report = _pushed_past_the_limit_and_released(config)
    assert report.feedback == Feedback.TRACKING, report.message


def test_a_delayed_state_older_than_the_newest_is_not_started_from_after_a_short_silence():
    """A state held up 0.4 s, after a silence longer than state_timeout: refused."""
    arm = CONFIG.initial_positions.copy()
    tracker, now = GoalTracker(CONFIG), 0.0
    goal = arm.copy()
    goal[0] = 2.5
    tracker.follow(Goal(Mode.POINT, MODEL.position(goal)))
    history = {}
    for k in range(132):
        history[k] = (arm.copy(), now)
        if k < 100:
            tracker.measure(NAMES, arm.tolist(), [], now, now)
        elif k == 131:
            old_q, old_stamp = history[60]
            try:
                tracker.measure(NAMES, old_q.tolist(), [], old_stamp, now)
            except RequestError:
                pass
        now += DT
        report = tracker.cycle(now)
        if report.command:
            arm = report.q.copy()
    assert report.resyncs == 0


def test_states_that_name_none_of_the_chain_are_refused_until_the_first_good_one():
    """A robot whose joints are named otherwise is told why nothing is commanded."""
    tracker = GoalTracker(CONFIG)
    with pytest.raises(RequestError, match=r"none of the chain joints .* named: \['arm_joint1'"):
        tracker.measure(['arm_' + n for n in NAMES], CONFIG.initial_positions.tolist(), [],
                        0.0, 0.0)
    report = tracker.cycle(DT)
    assert report.feedback == Feedback.WAITING and report.measured_rejected == 1


def test_a_silent_arm_goes_stale_after_the_nodes_clock_went_back():
    """A simulator reset (the clock back to 0) after which no state comes: stale all the same."""
    tracker, now = GoalTracker(CONFIG), 100.0
    for _ in range(20):
        now += DT
        tracker.measure(NAMES, CONFIG.initial_positions.tolist(), [], now, now)
        tracker.cycle(now)
    tracker.follow(Goal(Mode.POINT, TARGET))
    now = 0.0                                    # the clock went back; the arm is silent
    timeout = CONFIG.feedback.state_timeout
    for _ in range(round(4 * timeout / DT)):
        now += DT
        report = tracker.cycle(now)
    assert report.feedback == Feedback.STALE, (
        f'feedback {report.feedback!r} after {now:.2f} s without a measured state '
        f'(measured_age {report.measured_age:.2f} s)')


def test_a_velocity_command_computed_while_the_limits_change_keeps_the_new_limits():
    """
    A ros2 param set lowering joint1's max_velocity to its current speed, during a period.

    The period's step is dropped for braking under the new limits, and so is its command.
    """
    config = load_config(overrides={'feedback': True, 'command_interface': 'velocity'})
    tracker, now, arm = GoalTracker(config), 0.0, config.initial_positions.copy()
    tracker.follow(Goal(Mode.POINT, TARGET))
    for _ in range(12):
        tracker.measure(NAMES, arm.tolist(), [], now, now)
        now += DT
        report = tracker.cycle(now)
        arm = arm + report.command_velocity * DT
    speed = abs(float(report.command_velocity[0]))
    assert 0.1 < speed < MODEL.velocity_limits[0]          # accelerating, below its limit
    slower = load_config(overrides={'feedback': True, 'command_interface': 'velocity',
                                    'joint_limits.joint1.has_velocity_limits': True,
                                    'joint_limits.joint1.max_velocity': speed})
    step = tracker._step

    def changed_meanwhile(*args, **kwargs):
        tracker.reconfigure(slower)        # the parameter service, while the loop computes
        tracker._step = step
        return step(*args, **kwargs)

    tracker._step = changed_meanwhile
    tracker.measure(NAMES, arm.tolist(), [], now, now)
    report = tracker.cycle(now + DT)
    assert tracker.config is slower
    sent = abs(float(report.command_velocity[0]))
    assert sent <= speed * (1 + 1e-9), (
        f'joint1 commanded at {sent:.4f} rad/s, max_velocity now {speed:.4f} '
        f'(the tracker itself brakes to {report.velocity[0]:.4f})')


@pytest.mark.parametrize('interface', ['joint_state', 'velocity'])
def test_an_arm_moving_at_start_up_is_not_commanded_to_stop_in_one_period(interface):
    """
    ik_node (re)started while the arm moves: its first state says 0.5 rad/s on joint1.

    Pushed, or a velocity controller still running an earlier command: the first command
    goes on from that motion, within the acceleration limits.
    """
    config = load_config(overrides={'feedback': True, 'command_interface': interface})
    tracker = GoalTracker(config)
    moving = np.zeros(MODEL.n)
    moving[0] = 0.5
    tracker.measure(NAMES, config.initial_positions.tolist(), moving.tolist(), 0.0, 0.0)
    report = tracker.cycle(DT)
    commanded = report.command_velocity if interface == 'velocity' else report.velocity
    change = np.abs(commanded - moving) / DT
    assert np.all(change <= MODEL.acceleration_limits * (1 + 1e-9)), (
        f'first command {commanded[0]:.3f} rad/s from a measured 0.5 rad/s: '
        f'{change[0]:.3g} rad/s^2 against {MODEL.acceleration_limits[0]:g}')


def sent(report) -> np.ndarray:
    """Return the velocity command ik_node publishes for a period (conversions.command)."""
    return report.velocity if report.command_velocity is None else report.command_velocity


def test_velocity_commands_around_a_failed_control_cycle_keep_the_acceleration_limits():
    """
    A control cycle that raises brakes instead (doc/design.md, "A control cycle that fails").

    With velocity commands, from the one sent last, the arm measured a period late (its
    correction under way): the stream keeps the acceleration limits through the failure.
    """
    config = load_config(overrides={'feedback': True, 'command_interface': 'velocity'})
    tracker, now, arm = GoalTracker(config), 0.0, config.initial_positions.copy()
    history = [arm, arm]
    tracker.follow(Goal(Mode.POINT, TARGET))
    stream = []

    def period():
        nonlocal now, arm
        tracker.measure(NAMES, history[-2].tolist(), [], now, now)
        now += DT
        try:
            report = tracker.cycle(now)
        except ZeroDivisionError as error:          # the node's _cycle does this
            report = tracker.fault(error)
        arm = arm + sent(report) * DT
        history.append(arm)
        stream.append(sent(report))

    for _ in range(15):
        period()
    step = tracker._ik.step_period

    def fails(*args, **kwargs):
        tracker._ik.step_period = step
        raise ZeroDivisionError('a solver bug')

    tracker._ik.step_period = fails
    tracker.follow(Goal(Mode.POINT, TARGET))
    for _ in range(3):
        period()
    change = np.abs(np.diff(np.array(stream), axis=0)) / DT
    limit = np.maximum(MODEL.acceleration_limits, MODEL.deceleration_limits)
    worst = np.unravel_index(np.argmax(change / limit), change.shape)
    assert np.all(change <= limit * (1 + 1e-9) + 1e-9), (
        f'period {worst[0] + 1}, joint{worst[1] + 1}: the velocity command changed by '
        f'{change[worst]:.3g} rad/s^2 against {limit[worst[1]]:.3g}')


class CountedName(str):
    """A joint name that counts the comparisons made with names of its kind."""

    comparisons = 0

    def __eq__(self, other):
        CountedName.comparisons += 1
        return str.__eq__(self, other)

    __hash__ = str.__hash__


def test_a_joint_named_twice_among_many_is_found_in_linear_time():
    """The loop reads the states itself: one JointState of many names must not stall it."""
    names = [CountedName(name) for name in NAMES + [f'extra{k}' for k in range(5000)]]
    names.append(CountedName('extra0'))
    CountedName.comparisons = 0
    with pytest.raises(RequestError, match=r"^1 joints named more than once: \['extra0'\]$"):
        ChainOrder(tuple(NAMES)).state(names, [0.0] * len(names), [])
    assert CountedName.comparisons < 10 * len(names)      # each name with every other: 25e6


def test_a_state_of_finite_decimal_positions_is_followed_on_floats():
    """The Python API: a Decimal passes the checks, and would then fail in float arithmetic."""
    commands = []
    for kind in (float, Decimal):
        tracker = GoalTracker(CONFIG)
        tracker.measure(NAMES, list(map(kind, CONFIG.initial_positions.tolist())), [], 0.0, 0.0)
        tracker.follow(Goal(Mode.POINT, TARGET))
        commands.append([tracker.cycle(k * DT).q for k in (1, 2, 3)])
    np.testing.assert_array_equal(commands[1], commands[0])

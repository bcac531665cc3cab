# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""Velocity commands: their braking bound, and an arm that integrates them kept inside."""

import math

from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
from pa10_active_set_ik import ConfigError
from pa10_active_set_ik.ik.motion_limits import BRAKING_MARGIN, braking_reach, stopping_distance
from pa10_active_set_ik.ros.files import load_config
from pa10_active_set_ik.ros.tracker import Goal, GoalTracker, Mode
from pa10_active_set_ik.ros.velocity_commands import held_reach
import pytest

from test_feedback import DT, lag_tail, MODEL, NAMES, TARGET


@given(st.floats(0.0, 10.0), st.floats(1e-8, 1.0))
def test_a_step_held_one_period_more_still_stops_within_the_room(room, h):
    d = held_reach(room, h)
    assert 0.0 <= d <= braking_reach(room, h)
    assert d + stopping_distance(np.array(d), np.array(h)) <= room + 1e-12 * (1 + room)
    if room > 2 * BRAKING_MARGIN:
        assert d > 0.0                      # it closes in on the limit however near


def test_without_a_position_limit_the_step_is_unbounded():
    assert held_reach(np.inf, 1e-4) == np.inf


VELOCITY = {'feedback': True, 'command_interface': 'velocity'}


def _delayed_velocity_arm(delay=3, periods=20):
    """Run an arm that integrates the commands exactly, measured ``delay`` periods late."""
    config = load_config(overrides=VELOCITY)
    tracker, now, arm = GoalTracker(config), 0.0, config.initial_positions.copy()
    history = [arm] * (delay + 1)
    tracker.follow(Goal(Mode.POINT, TARGET))
    state = {'tracker': tracker, 'now': now, 'arm': arm, 'history': history, 'sent': []}

    def period():
        tracker.measure(NAMES, state['history'][-1 - delay].tolist(), [], state['now'],
                        state['now'])
        state['now'] += DT
        report = tracker.cycle(state['now'])
        state['arm'] = state['arm'] + report.command_velocity * DT
        state['history'].append(state['arm'])
        state['sent'].append(report.command_velocity)
        return report

    for _ in range(periods):
        report = period()
    return tracker, period, state, report


def test_a_lower_max_velocity_accepted_mid_motion_is_kept_by_the_velocity_commands():
    """
    Lower joint1's max_velocity to just above the tracker's own speed: refused, or kept.

    The velocity commands, correcting an arm measured 3 periods late, run faster than it.
    """
    tracker, period, state, report = _delayed_velocity_arm()
    own, sent = float(report.velocity[0]), float(report.command_velocity[0])
    assert 0.0 < own < sent - 0.1                   # the correction runs the commands faster
    limit = own + 0.02
    slower = load_config(overrides={**VELOCITY, 'joint_limits.joint1.has_velocity_limits': True,
                                    'joint_limits.joint1.max_velocity': limit})
    try:
        tracker.reconfigure(slower)
    except ConfigError:
        return                                      # refused: fine
    commanded = [float(period().command_velocity[0]) for _ in range(10)]
    worst = max(map(abs, commanded))
    assert worst <= limit * (1 + 1e-9), (
        f'joint1 commanded at {worst:.4f} rad/s after max_velocity became {limit:.4f} '
        f'(tracker {own:.4f}, last command {sent:.4f}): {np.round(commanded, 4)}')


def test_a_nearer_position_limit_accepted_mid_motion_is_not_passed_by_the_integrating_arm():
    """
    Bring joint1's max_position to where the tracker's state can still brake: refused, or kept.

    The commands sent, faster, correcting a 3-period delay, have taken the arm farther.
    """
    tracker, period, state, report = _delayed_velocity_arm()
    q, v = float(report.q[0]), float(report.velocity[0])
    b = MODEL.deceleration_limits[0]
    upper = q + v * v / (2 * b) + 0.01      # the tracker brakes well inside it
    nearer = load_config(overrides={**VELOCITY, 'joint_limits.joint1.max_position': upper})
    integral = float(state['arm'][0])
    try:
        tracker.reconfigure(nearer)
    except ConfigError:
        return                                      # refused: fine
    assert integral <= upper                      # the arm is inside the new limit
    top = integral
    for _ in range(100):
        period()
        top = max(top, float(state['arm'][0]))
    assert top <= upper + 1e-9, (
        f'the integrating arm went {top - upper:.4f} rad past the new max_position {upper:.4f} '
        f'(the tracker at {q:.4f} moving {v:.3f} rad/s, the arm at {integral:.4f} moving '
        f'{float(report.command_velocity[0]):.3f} rad/s when it was accepted)')


MIDDLE, HALF = (MODEL.upper + MODEL.lower) / 2, (MODEL.upper - MODEL.lower) / 2


def _integrating_arm(seed, periods=300):
    """
    Run an arm that integrates the velocity commands; return how far it went past a limit.

    Exactly (tau 0) or through a lagging loop, measured ``delay`` periods late, from a random
    start inside the ranges towards a random target (some beyond the limits), with events: a
    hand pushing a joint by 0.21-0.5 rad towards the middle of its range, a blocked joint (its
    drive holds: it neither moves nor integrates) then released, silences, new targets.

    Return (how far the arm went past a limit at most, at which period and joint, the
    scenario).
    """
    rng = np.random.default_rng(seed)
    q0 = MIDDLE + rng.uniform(-0.97, 0.97, MODEL.n) * HALF
    config = load_config(overrides={**VELOCITY, 'initial_positions': q0.tolist()})
    delay = int(rng.integers(0, 7))
    tau = float(rng.choice([0.0, 0.0, 0.02, 0.05]))
    give_velocity = bool(rng.integers(0, 2))
    tracker, now = GoalTracker(config), 0.0
    arm = integral = q0.copy()
    velocity = np.zeros(MODEL.n)
    history = [(arm, velocity)] * (delay + 1)
    share = 1.0 if tau == 0 else 1.0 - math.exp(-DT / tau)
    events = {int(rng.integers(0, periods)): str(e) for e in rng.choice(
        ['push', 'push', 'block', 'release', 'silent', 'speak', 'target'],
        size=int(rng.integers(1, 8)))}
    target = MODEL.position(MIDDLE + rng.uniform(-1.2, 1.2, MODEL.n) * HALF)
    tracker.follow(Goal(Mode.POINT, target))
    blocked, silent = np.zeros(MODEL.n, bool), False
    worst, where = 0.0, None
    for k in range(periods):
        event = events.get(k)
        if event == 'push':
            j = int(rng.integers(0, MODEL.n))
            toward = np.sign(MIDDLE[j] - arm[j]) * rng.uniform(0.21, 0.5)
            arm, integral = arm.copy(), integral.copy()
            arm[j] += toward
            integral[j] += toward
        elif event == 'block':
            blocked = rng.uniform(size=MODEL.n) < 0.4
        elif event == 'release':
            blocked[:] = False
        elif event == 'silent':
            silent = True
        elif event == 'speak':
            silent = False
        elif event == 'target':
            target = MODEL.position(MIDDLE + rng.uniform(-1.2, 1.2, MODEL.n) * HALF)
            tracker.follow(Goal(Mode.POINT, target))
        q, v = history[-1 - delay]
        if not silent:
            tracker.measure(NAMES, q.tolist(), v.tolist() if give_velocity else [], now, now)
        now += DT
        report = tracker.cycle(now)
        if report.command:
            step = report.command_velocity * DT
            step = np.where(blocked, 0.0, step)      # a blocked joint's drive holds
            integral = integral + step
        moved = np.where(blocked, arm, arm + share * (integral - arm))
        velocity, arm = (moved - arm) / DT, moved
        history.append((arm, velocity))
        beyond = np.maximum(arm - MODEL.upper, MODEL.lower - arm)
        if beyond.max() > worst:
            worst, where = float(beyond.max()), (k, f'joint{int(np.argmax(beyond)) + 1}')
    scenario = {'delay': delay, 'tau': tau, 'velocities': give_velocity,
                'events': sorted(events.items()), 'resyncs': report.resyncs}
    return worst, where, scenario


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**32 - 1))
def test_an_integrating_arm_is_not_driven_past_a_limit_by_pushes_blocks_and_silences(seed):
    """
    Resyncs mid-motion from states measured late, blocked joints, silences, new targets.

    A lagging loop's tail is not allowed for (:func:`test_feedback.lag_tail`).
    """
    worst, where, scenario = _integrating_arm(seed)
    assert worst <= lag_tail(scenario['tau']).max() + 1e-9, (
        f'the arm went {worst:.5f} rad past a limit at period/joint {where}: {scenario}')


@pytest.mark.parametrize('seed', [121, 271, 330, 245, 388])
def test_an_integrating_arm_is_not_driven_past_a_limit_after_a_push_or_a_blocked_joint(seed):
    """Seeds that once did: a resync restarted the sum of the commands from a late state."""
    worst, where, scenario = _integrating_arm(seed)
    assert worst <= 1e-9, (f'the arm went {worst:.5f} rad past a limit at period/joint '
                           f'{where}: {scenario}')

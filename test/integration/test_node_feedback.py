# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
ik_node with ``feedback: true`` against a fake arm (fake_arm.py).

Every command is checked against the limits and against what the arm measured when it
arrived.
"""

import bisect
import math
import subprocess
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from fake_arm import assert_commands_within_limits, FakeArm
from geometry_msgs.msg import Point
from nav_msgs.msg import Path
from node_harness import assert_stream_within_limits, Client, EXECUTABLE, IKNodeProcess, \
    line_path, packaged_model, packaged_parameters, point, pose, SpunActionClient, stream_until
import numpy as np
from pa10_active_set_ik.ros.node import BRAKE_WAIT
from pa10_active_set_ik_interfaces.action import FollowPath
from pa10_active_set_ik_interfaces.msg import IKStatus
from pa10_active_set_ik_interfaces.srv import SolveIK
import pytest
from rclpy.time import Time
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

MODEL = packaged_model()
PARAMETERS = packaged_parameters()
PERIOD = 1.0 / PARAMETERS['control_rate']
TOLERANCE = 0.2          # resync_tolerance's default
# s: longer than state_timeout's default, so that only a test's silence is stale, not a pause
# of this process (a garbage collection under load), which is the fake arm's host
STATE_TIMEOUT = 1.0
NAMES = list(MODEL.joint_names)
HOME = np.array(PARAMETERS['initial_positions'])
FAR = np.array([1.0, 0.2, -0.5, 1.8, 0.3, -0.4, 0.6])      # far from initial_positions
TARGET = np.array([0.45, 0.15, 0.75])


def start(tmp_path, q, interface='joint_state', silent=False, namespace='/arm'):
    """
    Start ik_node with feedback and a fake arm at ``q``, both in ``namespace``; return both.

    A namespace of their own: the module's other node and arm run beside them.
    """
    node = IKNodeProcess(tmp_path / 'ik_node.log', '-p', 'feedback:=true',
                         '-p', f'command_interface:={interface}',
                         '-p', f'state_timeout:={STATE_TIMEOUT}', '-r', f'__ns:={namespace}')
    arm = FakeArm(NAMES, q, interface, silent, namespace)
    arm.status = arm.subscribe(IKStatus, 'ik_status')
    arm.diagnostics = arm.subscribe(DiagnosticArray, '/diagnostics')
    arm.points = arm.publisher(Point, 'target_point')
    arm.paths = arm.publisher(Path, 'target_path')
    try:
        arm.status.wait_for(timeout=30.0)
        arm.wait_for_subscriber(arm.points)
    except AssertionError:
        arm.close()
        node.stop()
        raise AssertionError(f'ik_node does not start:\n{node.output()}')
    return node, arm


@pytest.fixture(scope='module')
def shared_loop(tmp_path_factory):
    """One ik_node (joint_state commands) and its fake arm at FAR."""
    node, arm = start(tmp_path_factory.mktemp('feedback'), FAR, namespace='/loop')
    arm.ignored = 0         # bad states sent, which the node is to warn about
    yield arm
    arm.close()
    assert node.interrupt() == 0
    assert 'Traceback' not in node.output()
    assert not arm.ignored or 'joint_states ignored: ' in node.output()


@pytest.fixture
def loop(shared_loop):
    """Yield the module's arm; clear its faults after each test, one that failed included."""
    yield shared_loop
    shared_loop.blocked, shared_loop.silent, shared_loop.shuffled = set(), False, False


def streamed_until(arm, target, timeout=20.0):
    """Stream ``target`` until the arm, as it measures itself, reaches it at rest."""
    deadline = time.monotonic() + timeout
    while True:
        arm.points.publish(point(target))
        status = arm.status.wait_for()
        if status.converged and np.linalg.norm(MODEL.position(arm.q) - target) < 2e-3:
            return status
        assert time.monotonic() < deadline, \
            f'{target} not reached: at {MODEL.position(arm.q)}, {status.message}'


def test_it_waits_for_a_measured_state_then_its_first_command_is_that_state(tmp_path):
    node, arm = start(tmp_path, FAR, silent=True, namespace='/waiting')
    try:
        status = arm.status.wait_for()
        assert status.feedback == IKStatus.FEEDBACK_WAITING
        assert status.message.startswith('waiting for a measured joint state')
        time.sleep(0.3)
        assert not arm.commands                        # nothing commanded while waiting
        request = SolveIK.Request()
        request.target = pose(TARGET)
        answer = arm.call(SolveIK, 'solve_ik', request)       # no seed: the arm's, not known
        assert not answer.success
        assert answer.message.startswith('invalid request: no measured joint state yet')
        arm.silent = False
        arm.wait_for_commands(5)
        first, _, measured = arm.commands[0]
        np.testing.assert_array_equal(first.position, FAR)   # exactly where the arm is, at rest
        np.testing.assert_array_equal(first.velocity, np.zeros(MODEL.n))
        np.testing.assert_array_equal(measured, FAR)
        assert arm.status.wait_for(
            lambda s: s.feedback == IKStatus.FEEDBACK_TRACKING).resyncs == 0
    finally:
        arm.close()
        node.stop()


def test_a_lagging_arm_chasing_a_moving_target_stays_within_the_tolerance(loop):
    loop.lag = 5 * PERIOD                  # a first-order lag of five periods
    streamed_until(loop, TARGET)
    loop.status.clear()
    count = len(loop.commands)
    start = time.monotonic()
    while time.monotonic() - start < 3.0:      # a 0.15 m circle in 3 s
        angle = 2 * math.pi * (time.monotonic() - start) / 3.0
        loop.points.publish(point(TARGET + 0.15 * np.array([math.cos(angle), math.sin(angle),
                                                            0.0])))
        time.sleep(PERIOD)
    commands = loop.commands[count:]
    gaps = [np.max(np.abs(np.array(msg.position) - measured)) for msg, _, measured in commands]
    # The arm measured itself when each command arrived: a lag, bounded by the tolerance.
    assert 0.005 < max(gaps) <= TOLERANCE, max(gaps)
    last = loop.status.last()
    assert last.resyncs == 0 and last.measured_gap <= TOLERANCE
    # Its age counts from its arrival, after the arm stamped and sent it, to a period's start.
    sent = last.measured_stamp.sec + 1e-9 * last.measured_stamp.nanosec
    assert 0.0 <= last.measured_age <= time.time() - sent
    assert_stream_within_limits(MODEL, [msg for msg, _, _ in commands], PERIOD)
    loop.lag = 0.0


def test_a_joint_blocked_mid_path_resynchronises_stops_the_path_and_does_not_jump(loop):
    streamed_until(loop, TARGET)
    resyncs = loop.status.last().resyncs
    path = Path(poses=[pose(TARGET + s * np.array([-0.3, 0.2, -0.1]))
                       for s in np.linspace(0, 1, 300)])       # 3 s
    loop.paths.publish(path)
    loop.status.wait_for(lambda s: s.mode == IKStatus.MODE_PATH)
    loop.blocked = {'joint1'}         # it turns 0.48 rad on this path
    blocked_at = loop.q[0]
    resynced = loop.status.wait_for(lambda s: s.resyncs > resyncs, timeout=10.0)
    assert 'joint1' in resynced.resync_joints
    assert resynced.message.startswith('path stopped: resynchronised: joint1')
    time.sleep(0.5)
    count = len(loop.commands)
    loop.blocked = set()
    loop.wait_for_commands(50)
    after = [msg for msg, _, _ in loop.commands[count:]]
    assert_stream_within_limits(MODEL, after, PERIOD)      # released: no jump
    # The resync period's command (stamped as its status) starts from the blocked joint, at
    # rest: one period's acceleration from it at most.
    command = next(msg for msg, _, _ in loop.commands if msg.header.stamp == resynced.header.stamp)
    reach = MODEL.acceleration_limits[0] * PERIOD ** 2
    assert abs(command.position[0] - blocked_at) <= reach * (1 + 1e-9), (command.position[0],
                                                                         blocked_at)


def test_use_sim_time_is_refused_at_run_time_and_a_silent_arm_still_goes_stale(loop):
    """A real robot, where no /clock runs: simulator time would stop the node's clock at 0."""
    refused = loop.set_parameters('pa10_ik', {'use_sim_time': True})
    assert not refused.successful and 'use_sim_time is read only at start-up' in refused.reason
    assert loop.set_parameters('pa10_ik', {'use_sim_time': False}).successful    # as it is
    loop.status.wait_for(lambda s: s.feedback == IKStatus.FEEDBACK_TRACKING)
    loop.silent = True
    stale = loop.status.wait_for(lambda s: s.feedback == IKStatus.FEEDBACK_STALE, timeout=5.0)
    assert stale.header.stamp.sec > 0 and stale.measured_age >= STATE_TIMEOUT
    loop.silent = False
    loop.status.wait_for(lambda s: s.feedback == IKStatus.FEEDBACK_TRACKING)


def test_a_silent_arm_is_braked_to_rest_and_held_then_followed_on_without_a_jump(loop):
    streamed_until(loop, TARGET)
    loop.points.publish(point(TARGET + [0.0, 0.2, 0.0]))
    loop.wait_for_commands(5)
    resyncs = loop.status.last().resyncs
    loop.silent = True
    stale = loop.status.wait_for(lambda s: s.feedback == IKStatus.FEEDBACK_STALE, timeout=5.0)
    assert stale.message.startswith('no good measured joint state for')
    silent_since = time.monotonic()
    report = loop.diagnostics.wait_for(lambda d: d.status[0].name == '/loop/pa10_ik: control '
                                       'loop and solvers', timeout=3.0).status[0]
    age = float({pair.key: pair.value for pair in report.values}['measured state age (s)'])
    assert STATE_TIMEOUT <= age <= time.monotonic() - silent_since + STATE_TIMEOUT + 1.0
    count = len(loop.commands)
    time.sleep(0.5)
    held = [msg for msg, _, _ in loop.commands[count:]]
    assert held and not np.any(held[-1].velocity)               # at rest, holding
    assert_stream_within_limits(MODEL, [msg for msg, _, _ in loop.commands[count - 20:]],
                                PERIOD)
    loop.silent = False
    back = loop.status.wait_for(lambda s: s.feedback == IKStatus.FEEDBACK_TRACKING)
    assert back.resyncs == resyncs
    assert back.message.startswith('measured joint state back within resync_tolerance')
    streamed_until(loop, TARGET)
    assert_stream_within_limits(MODEL, [msg for msg, _, _ in loop.commands[count - 20:]],
                                PERIOD)


def test_an_arm_that_stalls_and_comes_back_from_where_it_stopped_is_not_jumped_back(loop):
    """Silent and not following (its host stalled), then on again from its old state."""
    resyncs = streamed_until(loop, TARGET).resyncs
    count = len(loop.commands)
    loop.blocked, loop.silent = set(NAMES), True
    loop.points.publish(point(TARGET + [0.0, 0.2, 0.0]))
    loop.status.wait_for(lambda s: s.feedback == IKStatus.FEEDBACK_STALE, timeout=5.0)
    loop.silent = False             # first from where it stopped, then following again
    time.sleep(0.1)
    loop.blocked = set()
    back = streamed_until(loop, TARGET + [0.0, 0.2, 0.0])
    assert_stream_within_limits(MODEL, [msg for msg, _, _ in loop.commands[count:]], PERIOD)
    assert back.resyncs == resyncs


def test_joints_in_another_order_with_a_gripper_joint_are_followed(loop):
    loop.shuffled = True
    streamed_until(loop, TARGET + [0.05, -0.05, 0.0])
    loop.shuffled = False


def test_a_grippers_joint_states_beside_the_arms_are_passed_over(loop):
    """Another driver floods joint_states with its own joints: ten messages a period."""
    rejected = loop.status.wait_for().measured_rejected
    flooding = threading.Event()

    def flood():
        while not flooding.is_set():
            loop.publish_state(['gripper_left', 'gripper_right'], [0.04, 0.04])
            time.sleep(PERIOD / 10)
    thread = threading.Thread(target=flood)
    thread.start()
    try:
        loop.status.clear()
        streamed_until(loop, TARGET + [0.0, 0.05, 0.0])
    finally:
        flooding.set()
        thread.join()
    statuses = loop.status.messages()
    assert all(s.feedback == IKStatus.FEEDBACK_TRACKING for s in statuses)
    assert statuses[-1].measured_rejected == rejected


@pytest.mark.parametrize('names, positions, offset', [
    (NAMES, [0.0, math.nan, 0.0, 0.0, 0.0, 0.0, 0.0], 0),      # a chain joint not finite
    (NAMES[1:], [0.0] * 6, 0),                                   # a chain joint missing
    (NAMES, [0.0] * 6, 0),                                       # names and positions differ
    (NAMES + ['joint3'], [0.0] * 8, 0),                          # a joint named twice
    (NAMES, [0.0] * 7, -10**9),                                  # a stamp older than the last
])
def test_a_bad_measured_message_is_ignored_and_counted(loop, names, positions, offset):
    rejected = loop.status.last().measured_rejected
    loop.silent = True      # the newest at a period's start: one behind a good state is not read
    time.sleep(3 * PERIOD)
    now = loop.node.get_clock().now().nanoseconds
    loop.publish_state(list(names), list(positions), now + offset)
    counted = loop.status.wait_for(lambda s: s.measured_rejected == rejected + 1)
    loop.ignored += 1
    loop.silent = False
    assert counted.feedback == IKStatus.FEEDBACK_TRACKING       # within state_timeout
    streamed_until(loop, TARGET)


def test_a_state_beyond_a_limit_moves_only_back_inside(tmp_path):
    outside = HOME.copy()
    outside[1] = MODEL.upper[1] + 0.01
    node, arm = start(tmp_path, outside)
    try:
        status = arm.status.wait_for(lambda s: 'beyond its upper limit' in s.message)
        assert 'measured joint2 0.01 rad beyond its upper limit: moving it only back inside' \
            in status.message
        arm.points.publish(point(MODEL.position(outside)))     # a target out there
        arm.wait_for_commands(50)
        joint2 = arm.command_positions()[:, 1]
        assert np.all(np.diff(joint2) <= 1e-15) and joint2[0] == outside[1]
    finally:
        arm.close()
        node.stop()


@pytest.mark.parametrize('interface', ['position', 'velocity', 'trajectory'])
def test_each_command_interface_reaches_a_target_within_the_limits(tmp_path, interface):
    node, arm = start(tmp_path, HOME, interface)
    try:
        arm.wait_for_commands(5)
        assert f'commands on joint_command as {interface}' in node.output()
        streamed_until(arm, TARGET)
        messages = [msg for msg, _, _ in arm.commands]
        if interface == 'velocity':
            # Unstamped: a message lost under load would shift any sum of them, so the check
            # is each command's speed and where the arm that integrated them went.
            velocity = np.array([m.data for m in messages])
            assert np.all(np.abs(velocity) <= MODEL.velocity_limits * (1 + 1e-9))
            moved = np.array([q for _, _, q in arm.commands] + [arm.q])
            assert np.all(moved >= MODEL.lower - 1e-9) and np.all(moved <= MODEL.upper + 1e-9)
        else:
            assert_commands_within_limits(MODEL, arm.command_positions(), PERIOD)
        if interface == 'trajectory':
            for msg in messages:
                assert msg.header.stamp.sec == msg.header.stamp.nanosec == 0   # start now
                assert list(msg.joint_names) == NAMES and len(msg.points) == 1
                assert not msg.points[0].velocities        # Jazzy's end-velocity default
                t = msg.points[0].time_from_start
                assert t.sec + 1e-9 * t.nanosec == pytest.approx(PERIOD)
    finally:
        arm.close()
        node.stop()


class Simulator:
    """A simulator's /clock and the fake arm's states stamped by it, driven from the test."""

    def __init__(self, arm, start: float = 1000.0):
        self.arm, self.now = arm, start
        self.clock = arm.publisher(Clock, '/clock')
        self.ticks = [(-math.inf, start)]       # (time.monotonic(), the clock's time from then)

    def run(self, seconds: float, speed: float = 1.0, states: bool = True, ticking: bool = True):
        """Run ``seconds`` of the host's time: the clock ``speed`` times as fast, 100 Hz."""
        for _ in range(round(seconds * 100)):
            if ticking:
                self.now += 0.01 * speed
                self.clock.publish(Clock(clock=Time(seconds=self.now).to_msg()))
                self.ticks.append((time.monotonic(), self.now))
            if states:
                self.measured = self.arm.q.copy()
                self.arm.publish_state(self.arm.names, self.measured.tolist(),
                                       stamp_ns=round(self.now * 1e9))
            time.sleep(0.01)

    def at(self, monotonic: float) -> float:
        """Return the clock's time at a ``time.monotonic()`` instant."""
        return self.ticks[bisect.bisect_right(self.ticks, (monotonic, math.inf)) - 1][1]

    def lag(self) -> float:
        """
        Return how far the node's clock lagged this one at most, so far.

        Its commands' stamps against this clock's time at their arrival, which is later than
        their publication: an upper bound.
        """
        return max(self.at(arrived) - stamp(msg) for msg, arrived, _ in list(self.arm.commands)
                   if stamp(msg))


def stamp(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def measured(status) -> float:
    return status.measured_stamp.sec + 1e-9 * status.measured_stamp.nanosec


def on_sim_time(tmp_path, q, namespace: str):
    """Start ik_node on sim time with a silent fake arm at ``q`` and a simulator's clock."""
    node = IKNodeProcess(tmp_path / 'ik_node.log', '-p', 'feedback:=true', '-p',
                         'use_sim_time:=true', '-p', f'state_timeout:={STATE_TIMEOUT}',
                         '-r', f'__ns:={namespace}')
    arm = FakeArm(NAMES, q, silent=True, namespace=namespace)
    return node, arm, arm.subscribe(IKStatus, 'ik_status'), Simulator(arm)


def test_on_sim_time_stamps_ages_and_state_timeout_follow_the_simulators_clock(tmp_path):
    node, arm, status, sim = on_sim_time(tmp_path, FAR, '/sim')
    try:
        arm.wait_for_subscriber(sim.clock)
        started = sim.now
        sim.run(1.5)
        tracking = status.wait_for(lambda s: s.feedback == IKStatus.FEEDBACK_TRACKING)
        assert started <= stamp(tracking) <= sim.now + 0.05
        arm.points = arm.publisher(Point, 'target_point')
        arm.wait_for_subscriber(arm.points)
        arm.points.publish(point(TARGET))
        sim.run(1.0)
        assert arm.commands
        stamps = [stamp(msg) for msg, _, _ in arm.commands]
        # 0, ROS's "no time yet", only before the node's clock has the simulator's first time
        assert stamps == sorted(stamps)
        assert all(started <= s <= sim.now + 0.05 for s in stamps if s), stamps
        # On the simulator's clock: no older than the state's own stamp at the period's end
        # (its arrival may wait for the node's clock to take the simulator's newest time, and
        # a loaded node's clock may lag the stamps: then the state is new on it), and than
        # the lag of the node's clock when it took the state.
        lag = sim.lag()
        ages = [(s.measured_age, stamp(s) - measured(s)) for s in status.messages()
                if s.feedback == IKStatus.FEEDBACK_TRACKING]
        assert ages and not [(age, behind) for age, behind in ages
                             if not 0.0 <= age <= max(behind, 0.0) + lag + 0.05], lag
        # No state is taken before the first /clock: it would age from 0.
        assert all(stamp(s) > 0 for s in status.messages()
                   if s.feedback != IKStatus.FEEDBACK_WAITING)
        # Paused: no time passes on the node's clock, so nothing goes stale; the commands
        # towards a new target keep within the band around the last measured state.
        status.clear()
        count = len(arm.commands)
        stream_until(arm, TARGET + [0.0, 0.2, 0.0], status, lambda s: s.position_error > 0.1)
        sim.run(2 * STATE_TIMEOUT, states=False, ticking=False)
        assert status.messages()
        assert all(s.feedback == IKStatus.FEEDBACK_TRACKING for s in status.messages())
        paused = arm.command_positions()[count:]
        assert np.abs(paused - sim.measured).max() <= 0.5 * TOLERANCE + 1e-9
        assert np.abs(paused[-1] - sim.measured).max() > 0.25 * TOLERANCE    # it moved
        # Running at twice the host's speed without states: stale once state_timeout has
        # passed on the simulator's clock.
        status.clear()
        silent_since = sim.now
        sim.run(1.5, speed=2.0, states=False)
        stale = status.wait_for(lambda s: s.feedback == IKStatus.FEEDBACK_STALE, timeout=1.0)
        assert STATE_TIMEOUT <= stale.measured_age <= sim.now - silent_since + sim.lag() + 0.05
        sim.run(1.0)
        status.wait_for(lambda s: s.feedback == IKStatus.FEEDBACK_TRACKING, timeout=1.0)
        commands = [msg for msg, _, _ in list(arm.commands)]     # it grows meanwhile
        assert_commands_within_limits(MODEL, [msg.position for msg in commands], PERIOD,
                                      [msg.velocity for msg in commands])
    finally:
        arm.close()
        code = node.interrupt()
    assert code == 0 and 'Traceback' not in node.output()


@pytest.mark.parametrize('clients', [0, 3], ids=['alone', 'goals sent meanwhile'])
def test_velocity_commands_stopped_by_sigint_mid_motion_leave_the_arm_at_rest(tmp_path, clients):
    """A velocity controller holds its last command: the arm brakes, then the last one is zero."""
    node, arm = start(tmp_path, HOME, 'velocity', namespace='/velocity')
    action = SpunActionClient(arm, FollowPath, 'follow_path')
    sending = threading.Event()

    def send_goals():        # back to back, as a behaviour tree retrying
        while sending.is_set():
            sent = action.send_goal_async(FollowPath.Goal(path=line_path(300)))
            deadline = time.monotonic() + 1.0
            while not sent.done() and time.monotonic() < deadline:
                time.sleep(0.001)
    try:
        arm.wait_for_commands(5)
        stream_until(arm, np.array([-0.4, -0.4, 0.9]), arm.status,
                     lambda s: np.abs(arm.commands[-1][0].data).max() > 0.1)
        sending.set()
        for _ in range(clients):
            threading.Thread(target=send_goals, daemon=True).start()
        time.sleep(0.5 if clients else 0.0)
        signalled = time.monotonic()
        assert node.interrupt() == 0
        sending.clear()
        commands = list(arm.commands)
        q = arm.q.copy()
        time.sleep(0.3)
    finally:
        sending.clear()
        action.destroy()
        arm.close()
        node.stop()
    assert not np.any(commands[-1][0].data) and np.array_equal(arm.q, q)
    # Braked within the acceleration window from the signal on, the final zero included,
    # unless BRAKE_WAIT cut it short (a loaded machine runs fewer periods in that time). With
    # paths preempting each other at full speed until the signal, a resync may restart the
    # commands from the arm's velocity then, as it may at any time.
    sent = np.array([msg.data for msg, _, _ in commands])
    window = np.maximum(MODEL.acceleration_limits, MODEL.deceleration_limits) * PERIOD
    braking = sent[[arrival >= signalled for _, arrival, _ in commands].index(True) - 1:]
    assert np.abs(braking).max() > 0.05      # it was moving at the signal
    if not clients and commands[-1][1] - signalled < 0.9 * BRAKE_WAIT:
        assert np.all(np.abs(np.diff(braking, axis=0)) <= window * (1 + 1e-6) + 1e-9), braking
    # Meanwhile the arm runs on at the last moving command: the final one is not held up.
    moving = [arrival for msg, arrival, _ in commands if np.any(msg.data)]
    assert commands[-1][1] - moving[-1] < 0.2, commands[-1][1] - moving[-1]


# joint2 at 0.9 rad and a target beyond its upper limit: the commands press joint2 on it
PRESSED_FROM = np.array([0.0, 0.9, 0.0, 1.2, 0.0, 0.5, 0.0])
PRESSING = MODEL.position(PRESSED_FROM + [0.0, MODEL.upper[1] + 0.5 - 0.9, 0, 0, 0, 0, 0])


def pressed(publish, highest, settle: float = 1.0, timeout: float = 30.0) -> float:
    """
    Stream PRESSING until joint2 is near its limit and ``settle`` s on; return its highest.

    Near: within 0.1 rad, however slowly a loaded machine lets the arm get there.
    """
    deadline, near = time.monotonic() + timeout, None
    while time.monotonic() < (deadline if near is None else near + settle):
        publish(point(PRESSING))
        if near is None and highest() > MODEL.upper[1] - 0.1:
            near = time.monotonic()
        time.sleep(0.005)
    assert near is not None, f'joint2 at {highest():.4f} rad, not near its limit'
    return highest()


def test_velocity_commands_keep_a_lagging_arm_that_integrates_them_inside_its_limits(
        tmp_path):
    """The fake arm follows the integral of the commands with a 30 ms lag (a velocity loop)."""
    node, arm = start(tmp_path, PRESSED_FROM, 'velocity', namespace='/pressed')
    arm.lag = 0.03
    try:
        highest = pressed(arm.points.publish, lambda: max(
            [arm.q[1], *(q[1] for _, _, q in list(arm.commands))]))
        assert 'Traceback' not in node.output()
        assert highest <= MODEL.upper[1] + 1e-9
    finally:
        arm.close()
        node.stop()


@pytest.mark.parametrize('lag', ['none', 'first_order'])
def test_velocity_commands_keep_mock_arm_inside_its_limits(tmp_path, lag):
    """mock_arm integrating the commands, at once or with its first-order lag (0.05 s)."""
    mock = subprocess.Popen(
        [str(EXECUTABLE.parent / 'mock_arm'), '--ros-args', '-r', '__ns:=/mock',
         '-p', 'command_interface:=velocity', '-p', f'lag:={lag}',
         '-p', f'initial_positions:={PRESSED_FROM.tolist()}'],
        stdout=open(tmp_path / 'mock_arm.log', 'w'), stderr=subprocess.STDOUT)
    node = IKNodeProcess(tmp_path / 'ik_node.log', '-p', 'feedback:=true',
                         '-p', 'command_interface:=velocity', '-r', '__ns:=/mock')
    client = Client('pressing_client', '/mock')
    states = client.subscribe(JointState, 'joint_states')
    status = client.subscribe(IKStatus, 'ik_status')
    points = client.publisher(Point, 'target_point')
    try:
        status.wait_for(lambda s: s.feedback == IKStatus.FEEDBACK_TRACKING, timeout=30.0)
        client.wait_for_subscriber(points)
        highest = pressed(points.publish, lambda: max(
            (dict(zip(m.name, m.position))['joint2'] for m in states.messages()), default=0.0))
        # mock_arm holds each command for its own updates: a command the loaded node sends
        # late is held longer than the one period the commands allow for (up to 7 mrad past
        # on a loaded machine; the correction without the braking bound took it 40-60 mrad
        # past with its lag).
        assert highest <= MODEL.upper[1] + 0.02
    finally:
        client.close()
        node.stop()
        mock.send_signal(2)
        assert mock.wait(10) == 0


def test_on_sim_time_a_silent_arm_after_a_simulator_reset_goes_stale(tmp_path):
    """/clock goes back from 1000 s to 0 and runs on; no joint_states follow: stale."""
    node, arm, status, sim = on_sim_time(tmp_path, HOME, '/reset')
    points = arm.publisher(Point, 'target_point')
    try:
        arm.wait_for_subscriber(sim.clock)
        sim.run(1.5)
        status.wait_for(lambda s: s.feedback == IKStatus.FEEDBACK_TRACKING, timeout=5.0)
        arm.wait_for_subscriber(points)
        points.publish(point(TARGET))
        sim.now = 0.0                              # the reset; the arm's driver is silent
        sim.run(2 * STATE_TIMEOUT + 0.5, states=False)
        assert 'Traceback' not in node.output()
        assert status.last().feedback == IKStatus.FEEDBACK_STALE, status.last()
    finally:
        arm.close()
        node.stop()

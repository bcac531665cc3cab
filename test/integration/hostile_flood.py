# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
A hostile client: seeded random targets, paths, solve_ik calls and follow_path goals.

Each number is uniform in [-2, 2] or one of NaN, +-inf, +-1e308, 0, 1e-300, +-5, 100; frame ids
are empty, the base frame, other frames or 300 characters long; paths have 0 to 2000 poses.
A flood begins with one target of each absurd kind (NaN, 1e308, a foreign frame, a NaN
quaternion), so that every reason is met however few messages a loaded machine lets through.
:func:`run` floods a freshly started ik_node for a while, then checks that it is alive, that
every JointState it published stayed inside the limits and that it still follows a sane target.
test_hostile_flood.py runs it briefly; run it longer from the command line:

    scripts/with_env.sh python test/integration/hostile_flood.py --runs 20 --seconds 30
"""

import argparse
from dataclasses import dataclass
import json
import math
import pathlib
import random
import re
import subprocess
import sys
import tempfile
import time

from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import Path
import numpy as np
from pa10_active_set_ik_demo.ros_domain import isolate
from pa10_active_set_ik_interfaces.action import FollowPath
from pa10_active_set_ik_interfaces.srv import SolveIK
from rclpy.action import ActionClient
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import node_harness  # noqa: E402, I100  (found beside this file when run as a script)

SPECIAL = (math.nan, math.inf, -math.inf, 1e308, -1e308, 0.0, 1e-300, 5.0, -5.0, 100.0)
FRAMES = ('', 'base_link', 'world', 'map', 'tool0', 'x' * 300)
JOINTS = [f'joint{i}' for i in range(1, 8)]
KINDS = ('target_point', 'target_pose', 'target_path', 'solve_ik', 'follow_path')
SANE_TARGET = np.array([0.45, 0.15, 0.75])
DRAIN_TIME = 120.0      # s the node may take to answer the solve_ik calls a flood queued
PREAMBLE_GAP = 0.1      # s between the preamble's messages: ik_status shows each one


def number(rng: random.Random) -> float:
    return rng.uniform(-2, 2) if rng.random() < 0.5 else rng.choice(SPECIAL)


def point(rng: random.Random) -> Point:
    return Point(x=number(rng), y=number(rng), z=number(rng))


def pose(rng: random.Random, stamp: float = 0.0) -> PoseStamped:
    msg = PoseStamped()
    msg.header.frame_id = rng.choice(FRAMES)
    seconds = min(max(stamp, 0.0), 2.0**31 - 1)
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(seconds), int(seconds % 1 * 1e9)
    msg.pose.position = point(rng)
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = (number(rng) for _ in range(4))
    return msg


def path(rng: random.Random) -> Path:
    """Return a path of 0-2000 poses: untimed, timed, decreasing or absurdly long."""
    count = rng.choice((0, 1, 2, rng.randint(3, 50), rng.randint(50, 2000)))
    spacing = rng.choice((0.0, 0.01, 0.5, -0.1, 1e6))
    msg = Path()
    msg.header.frame_id = rng.choice(FRAMES)
    msg.poses = [pose(rng, k * spacing) for k in range(count)]
    if rng.random() < 0.5:        # mostly sane poses, so that some paths are followed
        for k, each in enumerate(msg.poses):
            each.header.frame_id = ''
            each.pose.position = Point(x=0.4 + 0.1 * math.sin(k / 50), y=0.1, z=0.7)
            each.pose.orientation.x = each.pose.orientation.y = each.pose.orientation.z = 0.0
            each.pose.orientation.w = 1.0
    return msg


def preamble() -> list:
    """Return one message of each kind of absurdity: (topic, message)."""
    far, bad_frame, bad_quaternion = (node_harness.pose(SANE_TARGET) for _ in range(3))
    far.pose.position.x = 1e308
    bad_frame.header.frame_id = FRAMES[-1]
    bad_quaternion.pose.orientation.x = math.nan
    return [('target_point', Point(x=math.nan, y=0.0, z=0.5)),
            ('target_point', Point(x=0.0, y=-1e308, z=0.5)),
            ('target_pose', far), ('target_pose', bad_frame), ('target_pose', bad_quaternion)]


def seed(rng: random.Random) -> JointState:
    names = rng.choice(([], JOINTS, JOINTS[::-1], JOINTS[:3], JOINTS + ['joint1'], ['x'] * 7))
    count = rng.choice((len(names), 7, 3))
    return JointState(name=names, position=[number(rng) for _ in range(count)])


def solve_request(rng: random.Random) -> SolveIK.Request:
    # Budgets up to 68 years: max_iterations ends such a search.
    timeout = Duration(sec=rng.choice((0, 0, 1, 2**31 - 1)),
                       nanosec=rng.choice((0, 1, 20_000_000, 999_999_999)))
    return SolveIK.Request(target=pose(rng), use_orientation=rng.random() < 0.5,
                           seed=seed(rng), timeout=timeout)


@dataclass
class Counts:
    """Messages sent, per kind."""

    sent: dict

    def total(self) -> int:
        return sum(self.sent.values())


def flood(seconds: float, rng: random.Random) -> Counts:
    """Send hostile messages of every kind for ``seconds``; do not wait for any answer."""
    client = node_harness.Client('hostile_client')
    publishers = {kind: client.publisher(msg_type, kind, 10) for kind, msg_type in (
        ('target_point', Point), ('target_pose', PoseStamped), ('target_path', Path))}
    for publisher in publishers.values():
        client.wait_for_subscriber(publisher)
    solver = client.node.create_client(SolveIK, 'solve_ik', qos_profile=QoSProfile(depth=1000))
    action = ActionClient(client.node, FollowPath, 'follow_path')
    make = {'target_point': point, 'target_pose': pose, 'target_path': path}
    sent = dict.fromkeys(KINDS, 0)
    for kind, msg in preamble():      # each reason once, a few periods apart, then at random
        publishers[kind].publish(msg)
        sent[kind] += 1
        time.sleep(PREAMBLE_GAP)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        kind = rng.choice(KINDS)
        if kind in publishers:
            publishers[kind].publish(make[kind](rng))
        elif kind == 'solve_ik':
            solver.call_async(solve_request(rng))
        elif action.server_is_ready():
            action.send_goal_async(FollowPath.Goal(path=path(rng),
                                                   use_orientation=rng.random() < 0.5))
        sent[kind] += 1
        time.sleep(rng.uniform(0.0, 0.02))
    client.close()
    return Counts(sent)


def flooder(seconds: float, seed_value: int) -> Counts:
    """Run :func:`flood` in a process of its own, so that it does not starve the recorder."""
    command = [sys.executable, __file__, '--flood', '--seconds', str(seconds),
               '--seed', str(seed_value)]
    output = subprocess.run(command, capture_output=True, text=True, timeout=seconds + 60,
                            check=True).stdout
    return Counts(json.loads(output.strip().splitlines()[-1]))


def accept_after_the_flood(action: ActionClient):
    """Send a sane follow_path goal and wait until it is accepted, after the flood's goals."""
    assert action.wait_for_server(10.0), 'no follow_path server after the flood'
    goal = FollowPath.Goal(path=Path(poses=[node_harness.pose(SANE_TARGET) for _ in 'ab']))
    for second, each in enumerate(goal.path.poses):
        each.header.stamp.sec, each.pose.orientation.w = second, 1.0
    accepted = action.send_goal_async(goal)
    deadline = time.monotonic() + DRAIN_TIME
    while not accepted.done():
        assert time.monotonic() < deadline, 'follow_path does not answer after the flood'
        time.sleep(0.01)
    assert accepted.result().accepted, 'a sane follow_path goal is rejected after the flood'


def why_not_trapped(client, model) -> list[str]:
    """
    Return what is not so of the flood leaving the arm where streaming cannot reach SANE_TARGET.

    Streaming is local: at rest with joints at their limits, the closest point found can be
    a local minimum. Then ik_status says so with the distance the joint state shows, and
    solve_ik from that state, which restarts, reaches the target (given the time a loaded
    machine may need). An empty list: all of it is so.
    """
    state = client.joint_states.messages()[-1]
    q = np.array(state.position)
    at_limits = np.isclose(q, model.lower, atol=1e-6) | np.isclose(q, model.upper, atol=1e-6)
    distance = np.linalg.norm(model.position(q) - SANE_TARGET)
    message = client.status.messages()[-1].message
    said = re.fullmatch(r'target not reached: (\S+) m away at the closest point found', message)
    request = SolveIK.Request(target=node_harness.pose(SANE_TARGET),
                              seed=JointState(name=list(state.name), position=list(q)),
                              timeout=Duration(sec=2))
    solved = client.call(SolveIK, 'solve_ik', request, timeout=DRAIN_TIME)
    checks = {f'moving: {state.velocity.tolist()}': not np.any(state.velocity),
              f'no joint at a limit: {q.tolist()}': bool(at_limits.any()),
              f'ik_status says {message!r}': said is not None,
              f'ik_status distance against {distance:.6f} m': said is not None and abs(
                  float(said.group(1)) - distance) <= 1e-3,
              f'solve_ik: {solved.message}': solved.success}
    return [what for what, holds in checks.items() if not holds]


@dataclass
class Outcome:
    """What one run found."""

    counts: Counts
    joint_states: int
    rejections: set        # the distinct reasons ik_status gave for rejected input


def run(log: pathlib.Path, seconds: float, seed_value: int) -> Outcome:
    """Start ik_node, flood it, then check it streams sanely; AssertionError if not."""
    model = node_harness.packaged_model()
    process = node_harness.IKNodeProcess(log)
    try:
        client = node_harness.ik_client(process)
        action = node_harness.SpunActionClient(client, FollowPath, 'follow_path')
        try:
            counts = flooder(seconds, seed_value)
            assert process.process.poll() is None, f'ik_node died:\n{process.output()}'
            # The calls queued by the flood are answered before this one.
            drained = client.call(SolveIK, 'solve_ik', SolveIK.Request(), timeout=DRAIN_TIME)
            assert not drained.success and 'invalid request' not in drained.message
            accept_after_the_flood(action)
            rejections = {msg.message for msg in client.status.messages()
                          if 'rejected' in msg.message}
            parameters = node_harness.packaged_parameters()
            try:
                node_harness.stream_until_reached(client, model, SANE_TARGET,
                                                  parameters['position_tolerance'], timeout=30.0)
            except AssertionError as error:
                untrapped = why_not_trapped(client, model)
                if untrapped:
                    statuses = [msg.message for msg in client.status.messages()[-5:]]
                    raise AssertionError(f'{error}; not trapped: {untrapped}; the last ik_status '
                                         f'messages: {statuses}; '
                                         f'the log ends:\n{process.output()[-3000:]}') from None
            states = client.joint_states.messages()
            period = 1.0 / parameters['control_rate']
            node_harness.assert_stream_within_limits(model, states, period)
        finally:
            client.close()
            action.destroy()        # after the client's executor, which waits on it, stopped
        assert process.process.poll() is None, f'ik_node died:\n{process.output()}'
        assert process.interrupt() == 0
    finally:
        process.stop()
    output = process.output()
    for sign in ('RuntimeWarning', 'Traceback', 'FATAL'):
        at = output.find(sign)
        assert at < 0, f'{sign} in the log of ik_node:\n{output[max(0, at - 1500):at + 1500]}'
    return Outcome(counts, len(states), rejections)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--runs', type=int, default=20)
    parser.add_argument('--seconds', type=float, default=30.0)
    parser.add_argument('--seed', type=int, default=1, help='seed of the first run')
    parser.add_argument('--flood', action='store_true',
                        help='only flood a running ik_node (one run, --seconds, --seed)')
    args = parser.parse_args()
    isolate()
    if args.flood:
        print(json.dumps(flood(args.seconds, random.Random(args.seed)).sent))
        return 0
    failures = 0
    with tempfile.TemporaryDirectory() as folder:
        for k in range(args.runs):
            seed_value = args.seed + k
            try:
                outcome = run(pathlib.Path(folder) / f'run{k}.log', args.seconds, seed_value)
            except AssertionError as error:
                failures += 1
                print(f'seed {seed_value}: FAILED {str(error)[:2000]}', flush=True)
                continue
            print(f'seed {seed_value}: alive, {outcome.counts.total()} messages '
                  f'{outcome.counts.sent}, {outcome.joint_states} JointStates inside the '
                  f'limits, {len(outcome.rejections)} distinct rejections, no RuntimeWarning',
                  flush=True)
    print(f'{args.runs - failures} of {args.runs} runs passed')
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())

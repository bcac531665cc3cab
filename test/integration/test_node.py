# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""ik_node as users meet it: the installed executable with the packaged YAML, over DDS."""

import math
import threading
import time

from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import Path
from node_harness import assert_stream_within_limits, assert_within_limits, ik_client, \
    IKNodeProcess, packaged_model, packaged_parameters, point, pose, stream_until, \
    stream_until_reached, wait_until
import numpy as np
from pa10_active_set_ik import rotation_to_quaternion
from pa10_active_set_ik.ros.node import SERVICE_QOS, STREAMING_QOS
from pa10_active_set_ik_interfaces.msg import IKStatus
from pa10_active_set_ik_interfaces.srv import SolveIK
import pytest
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.qos import DurabilityPolicy, QoSPolicyKind, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

MODEL = packaged_model()
PARAMETERS = packaged_parameters()
TOLERANCE = PARAMETERS['position_tolerance']
PERIOD = 1.0 / PARAMETERS['control_rate']
REACHABLE_Q = np.array([0.4, 0.3, -0.3, 0.9, 0.2, 0.7, 0.0])


@pytest.fixture(scope='module')
def ik_node(tmp_path_factory):
    process = IKNodeProcess(tmp_path_factory.mktemp('ik_node') / 'ik_node.log')
    yield process
    process.stop()


@pytest.fixture(scope='module')
def client(ik_node):
    client = ik_client(ik_node)
    yield client
    client.close()


def tip(msg: JointState) -> np.ndarray:
    return MODEL.position(np.array(msg.position))


def go_to(client, position, timeout=20.0) -> JointState:
    return stream_until_reached(client, MODEL, position, TOLERANCE, timeout)


def solve(client, position, seed=None, timeout=Duration(sec=2)) -> SolveIK.Response:
    """Call solve_ik; the generous budget keeps the answers independent of the machine's load."""
    request = SolveIK.Request(target=pose(position), timeout=timeout)
    if seed is not None:
        request.seed = seed
    return client.call(SolveIK, 'solve_ik', request)


def test_starts_idle_at_initial_positions(client):
    first = client.joint_states.messages()[0]
    assert list(first.name) == PARAMETERS['joint_names']
    np.testing.assert_allclose(first.position, PARAMETERS['initial_positions'])
    assert not np.any(first.velocity)
    assert client.status.messages()[0].mode == IKStatus.MODE_IDLE


def test_target_point_converges_inside_the_limits(client):
    client.joint_states.clear()
    target = MODEL.position(REACHABLE_Q)
    final = go_to(client, target)
    assert np.linalg.norm(tip(final) - target) <= TOLERANCE
    received = client.joint_states.messages()
    assert len(received) > 10
    assert_stream_within_limits(MODEL, received, PERIOD)


def test_a_step_target_preempted_mid_motion_ramps_within_every_limit(client):
    """Start from rest, reverse mid-motion, stop: every message checked by differences."""
    go_to(client, MODEL.position(REACHABLE_Q))
    client.joint_states.clear()
    far = MODEL.position(REACHABLE_Q) + np.array([0.0, 0.3, 0.0])
    stream_until(client, far, client.joint_states, lambda msg: np.abs(msg.velocity).max() > 0.3)
    go_to(client, MODEL.position(REACHABLE_Q))      # preempts the moving arm; ends at rest
    received = client.joint_states.messages()
    assert_stream_within_limits(MODEL, received, PERIOD)
    accelerations = np.diff([msg.velocity for msg in received], axis=0) / PERIOD
    assert np.abs(accelerations).max() > 0.5 * MODEL.acceleration_limits.min()   # it ramped


def test_bad_streaming_targets_are_rejected_and_the_goal_is_kept(client):
    target = MODEL.position(REACHABLE_Q)
    go_to(client, target)
    client.points.publish(Point(x=math.nan, y=0.0, z=1.0))
    status = client.status.wait_for(lambda s: 'target_point rejected' in s.message)
    assert status.mode == IKStatus.MODE_POINT
    client.poses.publish(pose(target + 0.1, frame_id='world'))
    status = client.status.wait_for(lambda s: 'target_pose rejected' in s.message)
    assert "'world'" in status.message and status.mode == IKStatus.MODE_POINT
    bad_quaternion = pose(target)
    bad_quaternion.pose.orientation.w = 0.0
    client.poses.publish(bad_quaternion)
    client.status.wait_for(lambda s: 'quaternion' in s.message)
    client.joint_states.clear()
    assert np.linalg.norm(tip(client.joint_states.wait_for()) - target) <= TOLERANCE


def test_target_pose_from_a_best_effort_publisher_is_followed(client):
    publisher = client.publisher(PoseStamped, 'target_pose', STREAMING_QOS)
    client.wait_for_subscriber(publisher)
    target = MODEL.position(REACHABLE_Q) + np.array([-0.05, 0.05, 0.0])
    for _ in range(200):        # a stream, as a best-effort publisher sends it
        publisher.publish(pose(target, frame_id='base_link'))
        status = client.status.wait_for()
        if status.mode == IKStatus.MODE_POSE and status.converged:
            break
    assert status.mode == IKStatus.MODE_POSE and status.converged, status
    assert status.position_error <= TOLERANCE and status.message == ''
    client.node.destroy_publisher(publisher)


def test_an_incompatible_qos_is_reported_at_the_other_end(client):
    """The node has no QoS event handlers (README): the other end is told of a mismatch."""
    offered, requested = [], []
    publisher = client.node.create_publisher(
        Path, 'target_path', QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT),
        event_callbacks=PublisherEventCallbacks(incompatible_qos=offered.append))
    subscription = client.node.create_subscription(
        IKStatus, 'ik_status', lambda msg: None,
        QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL),
        event_callbacks=SubscriptionEventCallbacks(incompatible_qos=requested.append))
    wait_until(lambda: offered and requested, 10.0, 'both incompatible-QoS events')
    assert offered[-1].last_policy_kind == QoSPolicyKind.RELIABILITY
    assert requested[-1].last_policy_kind == QoSPolicyKind.DURABILITY
    client.node.destroy_publisher(publisher)
    client.node.destroy_subscription(subscription)


def test_unreachable_target_is_tracked_to_the_closest_point(client):
    far = np.array([3.0, 0.0, 1.0])
    client.joint_states.clear()
    status = stream_until(client, far, client.status, lambda s: 'not reached' in s.message)
    assert status.mode == IKStatus.MODE_POINT and not status.converged
    assert status.position_error > 1.0
    assert_stream_within_limits(MODEL, client.joint_states.messages(), PERIOD)


def test_solve_ik_reachable_is_verified_and_deterministic(client):
    target = MODEL.position(REACHABLE_Q) + np.array([0.0, -0.1, 0.05])
    seed = JointState(name=PARAMETERS['joint_names'], position=[0.0, 0.5, 0.0, 1.2, 0.0, 0.5, 0.0])
    first = solve(client, target, seed=seed)
    assert first.success, first.message
    q = np.array(first.solution.position)
    assert list(first.solution.name) == PARAMETERS['joint_names']
    assert np.linalg.norm(MODEL.position(q) - target) <= TOLERANCE
    assert MODEL.within_limits(q)
    assert first.position_error <= TOLERANCE and first.iterations > 0
    again = solve(client, target, seed=seed)
    assert list(again.solution.position) == list(first.solution.position)


def test_solve_ik_unreachable_nan_and_bad_seeds_fail_cleanly(client):
    unreachable = solve(client, [3.0, 0.0, 1.0])
    assert not unreachable.success and 'not reached' in unreachable.message
    assert unreachable.position_error > 1.0
    assert MODEL.within_limits(np.array(unreachable.solution.position))
    nan = solve(client, [math.nan, 0.0, 1.0])
    assert not nan.success and 'finite' in nan.message
    unknown = solve(client, [0.5, 0.0, 1.0], seed=JointState(name=['elbow'], position=[0.0]))
    assert not unknown.success and "unknown ['elbow']" in unknown.message
    partial = solve(client, [0.5, 0.0, 1.0],
                    seed=JointState(name=['joint1', 'joint2'], position=[0.0, 0.1]))
    assert not partial.success and 'missing' in partial.message
    twice = solve(client, [0.5, 0.0, 1.0],
                  seed=JointState(name=['joint1'] * 7, position=[0.0] * 7))
    assert not twice.success and 'more than once' in twice.message
    frame = client.call(SolveIK, 'solve_ik', SolveIK.Request(target=pose([0.5, 0, 1], 'map')))
    assert not frame.success and "'map'" in frame.message
    assert solve(client, MODEL.position(REACHABLE_Q)).success      # still answers


def test_solve_ik_honours_fractions_of_a_second(client):
    target = MODEL.position(REACHABLE_Q) + np.array([0.0, -0.1, 0.05])
    seed = JointState(name=PARAMETERS['joint_names'], position=[0.0, 0.5, 0.0, 1.2, 0.0, 0.5, 0.0])
    rushed = solve(client, target, seed=seed, timeout=Duration(sec=0, nanosec=1000))
    assert not rushed.success and 'time_budget' in rushed.message
    assert solve(client, target, seed=seed, timeout=Duration(sec=0, nanosec=500_000_000)).success


def test_solve_ik_with_orientation(client):
    target = MODEL.pose(REACHABLE_Q)
    request = SolveIK.Request(use_orientation=True, timeout=Duration(sec=2))
    request.seed = JointState(name=PARAMETERS['joint_names'],
                              position=(REACHABLE_Q + 0.2).tolist())
    request.target = pose(target[:3, 3])
    x, y, z, w = rotation_to_quaternion(target[:3, :3])
    request.target.pose.orientation.x, request.target.pose.orientation.y = x, y
    request.target.pose.orientation.z, request.target.pose.orientation.w = z, w
    response = client.call(SolveIK, 'solve_ik', request)
    assert response.success, response.message
    reached = MODEL.pose(np.array(response.solution.position))
    assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) <= TOLERANCE
    angle = math.acos(np.clip((np.trace(reached[:3, :3].T @ target[:3, :3]) - 1) / 2, -1, 1))
    assert angle <= PARAMETERS['orientation_tolerance'] + 1e-9


def test_solve_ik_checks_an_unused_orientation_only_for_finiteness(client):
    request = SolveIK.Request(target=pose(MODEL.position(REACHABLE_Q)), timeout=Duration(sec=2))
    request.target.pose.orientation.w = 0.0            # a zero quaternion, not used
    response = client.call(SolveIK, 'solve_ik', request)
    assert response.success, response.message
    request.target.pose.orientation.x = math.inf
    response = client.call(SolveIK, 'solve_ik', request)
    assert not response.success and 'orientation not finite' in response.message
    request.use_orientation = True
    request.target.pose.orientation.x = 0.0
    response = client.call(SolveIK, 'solve_ik', request)
    assert not response.success and 'non-zero norm' in response.message


def test_solve_ik_normalises_a_quaternion_whose_norm_overflows(client):
    target = MODEL.pose(REACHABLE_Q)
    request = SolveIK.Request(target=pose(target[:3, 3]), use_orientation=True,
                              timeout=Duration(sec=2))
    request.seed = JointState(name=PARAMETERS['joint_names'],
                              position=(REACHABLE_Q + 0.2).tolist())
    quaternion = rotation_to_quaternion(target[:3, :3])
    x, y, z, w = quaternion / np.max(np.abs(quaternion)) * 1.7e308     # norm > float max
    orientation = request.target.pose.orientation
    orientation.x, orientation.y, orientation.z, orientation.w = x, y, z, w
    response = client.call(SolveIK, 'solve_ik', request)
    assert response.success, response.message
    assert response.orientation_error <= PARAMETERS['orientation_tolerance']


def test_no_solve_ik_call_is_lost_in_bursts_of_concurrent_calls(client):
    # 20 clients call at once, again and again: the service's queues take every request.
    # (The clients' own response queues are deep, as a client that cares must make them.)
    clients = [client.node.create_client(SolveIK, 'solve_ik', qos_profile=SERVICE_QOS)
               for _ in range(20)]
    request = SolveIK.Request(target=pose(MODEL.position(REACHABLE_Q)))
    try:
        for each in clients:
            assert each.wait_for_service(10.0)
        for burst in range(15):
            futures = [each.call_async(request) for each in clients]
            deadline = time.monotonic() + 5.0
            while not all(f.done() for f in futures) and time.monotonic() < deadline:
                time.sleep(0.002)
            lost = sum(not f.done() for f in futures)
            assert not lost, f'burst {burst}: {lost} of {len(clients)} calls lost'
            assert all(f.result().success for f in futures)
    finally:
        for each in clients:
            client.node.destroy_client(each)


def test_solve_ik_does_not_move_the_streamed_state(client):
    held = go_to(client, MODEL.position(REACHABLE_Q))
    assert solve(client, [0.3, -0.4, 0.8]).success
    client.joint_states.clear()
    np.testing.assert_array_equal(client.joint_states.wait_for().position, held.position)


def test_a_flood_of_targets_keeps_the_rate_and_the_service(client):
    rng = np.random.default_rng(7)
    last = MODEL.position(REACHABLE_Q)
    flood = [point(target) for target in last + rng.uniform(-0.1, 0.1, (10_000, 3))]
    seed = JointState(name=PARAMETERS['joint_names'], position=(REACHABLE_Q + 0.1).tolist())
    go_to(client, last)
    answers = []

    def call_service():
        while len(answers) < 5:
            answers.append(solve(client, last, seed=seed))

    caller = threading.Thread(target=call_service)
    start = client.node.get_clock().now().nanoseconds
    caller.start()
    sent, t0 = 0, time.monotonic()
    while sent < len(flood) or time.monotonic() - t0 < 2.0:     # >= 10,000 targets, >= 2 s
        client.points.publish(flood[sent % len(flood)])
        sent += 1
    client.points.publish(point(last))
    caller.join(30.0)
    end = client.node.get_clock().now().nanoseconds
    assert len(answers) == 5 and all(answer.success for answer in answers), answers[-1].message
    # Count what the node published during the flood by its stamps (this process was busy
    # publishing, so its own reception lags). Loose on purpose, as the machine may be busy
    # (81-96 % measured at load 2-2.5): a node that blocked on the flood would publish next to
    # nothing.
    time.sleep(0.5)
    received = client.joint_states.messages()
    during = [msg for msg in received
              if start <= msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec <= end]
    assert len(during) >= 0.5 * (end - start) * 1e-9 / PERIOD, (len(during), end - start)
    assert_within_limits(MODEL, received)
    skipped = [status.overruns for status in client.status.messages()]   # counted, never reset
    assert skipped == sorted(skipped)
    # No backlog: the newest target wins (the stream goes on with it, best effort).
    go_to(client, last, timeout=10.0)
    # (Discovery shows a subscription's reliability, not its history depth.)
    qos = client.node.get_subscriptions_info_by_topic('/target_point')[0].qos_profile
    assert qos.reliability == ReliabilityPolicy.BEST_EFFORT

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Start the installed ik_node the way ``ros2 run`` does, and talk to it over loopback DDS.

conftest.py has put this pytest process (and so every ik_node it starts) on loopback, in a
domain of its own.
"""

import os
import pathlib
import signal
import subprocess
import threading
import time

from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import Path
import numpy as np
from pa10_active_set_ik import ArmModel
from pa10_active_set_ik.ros.files import executable_path, load_config, packaged_parameters_file
from pa10_active_set_ik_interfaces.msg import IKStatus
import pytest
from rcl_interfaces.srv import SetParametersAtomically
import rclpy
from rclpy.action import ActionClient
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory
import yaml

EXECUTABLE = executable_path()     # where ros2 run looks
PARAMS_FILE = packaged_parameters_file()
STARTUP_TIMEOUT = 30.0   # s; a cold Python start with Pinocchio and rclpy on a busy machine


def packaged_parameters() -> dict:
    """Return the ros__parameters of the packaged YAML file, nested as written (to edit)."""
    return yaml.safe_load(PARAMS_FILE.read_text())['/**']['ros__parameters']


def packaged_model() -> ArmModel:
    """Return the PA-10 model with the limits of the packaged YAML file."""
    return load_config(PARAMS_FILE).model


def write_parameters(path: pathlib.Path, parameters: dict) -> pathlib.Path:
    """Write a parameter file in the shape ``--params-file`` reads."""
    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': parameters}}))
    return path


class SpunActionClient(ActionClient):
    """
    An ActionClient of ``client``'s node whose requests go out from its spin thread.

    rclpy's ActionClient records a request's future only after sending the request: a
    response that the spin thread takes in between is dropped ("Ignoring unexpected cancel
    response") and the future never completes. In the spin thread the two cannot interleave.
    """

    def __init__(self, client: 'Client', action_type, name: str):
        super().__init__(client.node, action_type, name)
        self._in_spin = client.in_spin

    def send_goal_async(self, goal, feedback_callback=None, goal_uuid=None):
        return self._in_spin(super().send_goal_async, goal, feedback_callback, goal_uuid)

    def _cancel_goal_async(self, goal_handle):
        return self._in_spin(super()._cancel_goal_async, goal_handle)

    def _get_result_async(self, goal_handle):
        return self._in_spin(super()._get_result_async, goal_handle)


def wait_until(condition, timeout: float = 10.0, what: str = 'condition'):
    """Poll ``condition()`` until it is true (the ROS graph is discovered asynchronously)."""
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, f'{what}: not within {timeout} s'
        time.sleep(0.02)


def result_of(future, timeout: float = 30.0):
    """Return the result of an rclpy future, which a client's executor completes."""
    wait_until(future.done, timeout, 'an answer')
    return future.result()


class IKNodeProcess:
    """``ik_node --ros-args --params-file ... <ros_args>`` as a subprocess."""

    def __init__(self, log: pathlib.Path, *ros_args: str, params_file: pathlib.Path = PARAMS_FILE,
                 ignore_sigint: bool = False, new_session: bool = False):
        """
        ``ignore_sigint``: start with SIGINT ignored, as a shell's background job does.

        ``new_session``: in a process group of its own, with its workers (as a service's).
        """
        self.log = log
        command = [str(EXECUTABLE), '--ros-args', '--params-file', str(params_file), *ros_args]
        with open(log, 'w') as output:
            self.process = subprocess.Popen(
                command, stdout=output, stderr=subprocess.STDOUT,
                env={**os.environ, 'PYTHONUNBUFFERED': '1'},
                preexec_fn=(lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
                if ignore_sigint else None, start_new_session=new_session)

    def output(self) -> str:
        return self.log.read_text()

    def wait(self, timeout: float = STARTUP_TIMEOUT) -> int:
        return self.process.wait(timeout)

    def interrupt(self, timeout: float = 10.0) -> int:
        """Ctrl-C, as a terminal (or ros2 launch) sends it; return the exit code."""
        self.process.send_signal(signal.SIGINT)
        return self.process.wait(timeout)

    def stop(self):
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()


class Inbox:
    """Messages of one subscription, appended by the client's spin thread."""

    def __init__(self):
        self._lock = threading.Lock()
        self._messages = []

    def __call__(self, msg):
        with self._lock:
            self._messages.append(msg)

    def messages(self) -> list:
        with self._lock:
            return list(self._messages)

    def clear(self):
        with self._lock:
            self._messages.clear()

    def last(self):
        with self._lock:
            return self._messages[-1] if self._messages else None

    def wait_for(self, predicate=lambda msg: True, timeout: float = 10.0):
        """Return the first message from now on that satisfies ``predicate``, or fail."""
        with self._lock:
            start = len(self._messages)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self._lock:
                new = self._messages[start:]
            for msg in new:
                if predicate(msg):
                    return msg
            start += len(new)
            time.sleep(0.005)
        raise AssertionError(f'no matching message within {timeout} s')


class Client:
    """A test-side node in a context of its own, spun in a background thread."""

    def __init__(self, name: str = 'ik_test_client', namespace: str = ''):
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = Node(name, namespace=namespace, context=self.context)
        self._executor = SingleThreadedExecutor(context=self.context)
        self._executor.add_node(self.node)
        self._closing = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        while not self._closing.is_set():
            self._executor.spin_once(timeout_sec=0.05)

    def in_spin(self, request, *args):
        """Call ``request(*args)`` in the spin thread; return what it returns."""
        if threading.current_thread() is self._thread:
            return request(*args)
        task = self._executor.create_task(request, *args)
        wait_until(task.done, 10.0, f'{request.__name__} called in the spin thread')
        return task.result()

    def subscribe(self, msg_type, topic: str, depth: int = 1000) -> Inbox:
        inbox = Inbox()
        self.node.create_subscription(msg_type, topic, inbox, depth)
        return inbox

    def publisher(self, msg_type, topic: str, qos=10):
        return self.node.create_publisher(msg_type, topic, qos)

    def wait_for_subscriber(self, publisher, timeout: float = 10.0):
        wait_until(lambda: publisher.get_subscription_count() > 0, timeout,
                   f'subscriber on {publisher.topic_name}')

    def call(self, srv_type, name: str, request, timeout: float = 10.0):
        client = self.node.create_client(srv_type, name)
        try:
            assert client.wait_for_service(timeout), f'service {name} not available'
            future = client.call_async(request)
            deadline = time.monotonic() + timeout
            while not future.done():
                assert time.monotonic() < deadline, f'no answer from {name} within {timeout} s'
                time.sleep(0.002)
            return future.result()
        finally:
            self.node.destroy_client(client)

    def set_parameters(self, node_name: str, values: dict):
        """Set ``values`` (name -> value) all at once (``set_parameters_atomically``)."""
        request = SetParametersAtomically.Request(parameters=[
            Parameter(name, value=value).to_parameter_msg() for name, value in values.items()])
        return self.call(SetParametersAtomically, f'{node_name}/set_parameters_atomically',
                         request).result

    def close(self):
        # The spin thread stops first: an executor shut down under it fails in its wait.
        self._closing.set()
        self._thread.join(5.0)
        self._executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def ik_client(process: IKNodeProcess, namespace: str = '') -> Client:
    """Connect a client to every topic of a started ik_node; wait until it streams."""
    client = Client()
    prefix = namespace.rstrip('/') + '/' if namespace else ''
    client.joint_states = client.subscribe(JointState, prefix + 'joint_states')
    client.status = client.subscribe(IKStatus, prefix + 'ik_status')
    client.trajectories = client.subscribe(JointTrajectory, prefix + 'joint_trajectory')
    client.points = client.publisher(Point, prefix + 'target_point')
    client.poses = client.publisher(PoseStamped, prefix + 'target_pose')
    client.paths = client.publisher(Path, prefix + 'target_path')
    try:
        client.joint_states.wait_for(timeout=STARTUP_TIMEOUT)
        wait_until(lambda: client.status.last() is not None, what='first ik_status')
    except AssertionError:
        client.close()
        raise AssertionError(f'ik_node does not stream:\n{process.output()}')
    for publisher in (client.points, client.poses, client.paths):
        client.wait_for_subscriber(publisher)
    return client


@pytest.fixture(scope='module')
def client(tmp_path_factory):
    """
    Start one ik_node with the packaged parameters per test module; yield its connected client.

    A test module takes it with ``client = node_harness.client``: pytest finds fixtures among
    a module's attributes, and flake8 would take every test's ``client`` argument for a
    redefinition of a name imported with ``from node_harness import client``.
    """
    process = IKNodeProcess(tmp_path_factory.mktemp('ik_node') / 'ik_node.log')
    client = ik_client(process)
    yield client
    client.close()
    process.stop()


def point(position) -> Point:
    return Point(x=float(position[0]), y=float(position[1]), z=float(position[2]))


def pose(position, frame_id: str = '') -> PoseStamped:
    msg = PoseStamped()
    msg.header.frame_id = frame_id
    msg.pose.position = point(position)
    return msg


def line_path(count: int) -> Path:
    """Return a path of ``count`` poses on a line in front of the arm, all stamped alike."""
    path = Path()
    for s in np.linspace(0.0, 1.0, count):
        path.poses.append(pose([0.3 + 0.2 * s, 0.2 - 0.3 * s, 0.6 - 0.1 * s]))
    return path


def stream_until(client: Client, position, inbox: Inbox, predicate, timeout: float = 20.0):
    """Stream ``position`` on target_point until a message of ``inbox`` satisfies ``predicate``."""
    deadline = time.monotonic() + timeout
    while True:
        client.points.publish(point(position))    # best effort: repeat, as a stream does
        msg = inbox.wait_for()
        if predicate(msg):
            return msg
        assert time.monotonic() < deadline, f'{position}: not there within {timeout} s: {msg}'


def stream_until_reached(client: Client, model: ArmModel, position, tolerance: float,
                         timeout: float = 20.0) -> JointState:
    """Stream ``position`` on target_point until the joint state reaches it at rest."""
    def reached(state: JointState) -> bool:
        return (np.linalg.norm(model.position(np.array(state.position)) - position) <= tolerance
                and not np.any(state.velocity))
    return stream_until(client, position, client.joint_states, reached, timeout)


def stamp_ns(msg) -> int:
    """Return a header stamp in integer nanoseconds."""
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def assert_stream_within_limits(model: ArmModel, joint_states, period: float) -> int:
    """
    Check every consecutive pair of JointStates by finite differences; return the gaps.

    Stamps are whole periods apart (more than one where the loop skipped periods, which
    move nothing); each message's velocity is its period's dq / dt, which over consecutive
    stamps is dq / dstamp; positions, those velocities and their changes per period stay in
    the position, velocity and acceleration (deceleration while slowing down) limits.
    """
    period_ns, gaps = round(period * 1e9), 0
    assert_within_limits(model, joint_states)
    previous_velocity = np.array(joint_states[0].velocity)
    for before, after in zip(joint_states, joint_states[1:]):
        periods, remainder = divmod(stamp_ns(after) - stamp_ns(before), period_ns)
        assert remainder == 0 and periods >= 1, (stamp_ns(before), stamp_ns(after))
        gaps += periods > 1
        moved = np.array(after.position) - np.array(before.position)
        velocity = moved / period
        if periods == 1:
            np.testing.assert_allclose(moved / ((stamp_ns(after) - stamp_ns(before)) * 1e-9),
                                       velocity, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(after.velocity, velocity, rtol=1e-6, atol=1e-6)
        assert np.all(np.abs(velocity) <= model.velocity_limits * (1 + 1e-9)), velocity
        change = np.abs(velocity - previous_velocity) / period
        slowing = (((velocity * previous_velocity >= 0) | (np.abs(velocity) < 1e-9))
                   & (np.abs(velocity) <= np.abs(previous_velocity)))
        limit = np.where(slowing, model.deceleration_limits, model.acceleration_limits)
        assert np.all(change <= limit * (1 + 1e-6) + 1e-6), (change, limit)
        previous_velocity = velocity
    return gaps


def assert_within_limits(model: ArmModel, joint_states, tol: float = 1e-9):
    """Assert every JointState is inside the position and velocity limits of ``model``."""
    for msg in joint_states:
        position, velocity = np.array(msg.position), np.array(msg.velocity)
        assert np.all(position >= model.lower - tol) and np.all(position <= model.upper + tol), \
            f'position outside the limits: {position}'
        assert np.all(np.abs(velocity) <= model.velocity_limits + tol), \
            f'velocity outside the limits: {velocity}'

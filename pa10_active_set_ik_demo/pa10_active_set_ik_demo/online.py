# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The demo's runs through a real ik_node process per run, over the local ROS graph.

doc/design.md, "The demo online and offline: one description of a run".
"""

from pathlib import Path as FilePath
import signal
import subprocess
import time

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
import numpy as np
from pa10_active_set_ik.ros.files import executable_path, packaged_parameters_file
from pa10_active_set_ik_interfaces.msg import IKStatus
import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from .paper_tasks import path_positions, played_targets, Run
from .series import Series

STARTUP_TIMEOUT = 30.0     # s until the node is up and connected
PLAYBACK_MARGIN = 30.0     # s beyond the path's duration before a run is declared stuck
STOP_TIMEOUT = 10.0        # s for the node to exit after SIGINT
RESEND_AFTER = 2.0         # s without the node taking the path before it is sent again


def node_command(namespace: str, overrides: dict) -> list:
    """Return the ik_node command line for one run."""
    command = [str(executable_path()), '--ros-args', '--params-file',
               str(packaged_parameters_file()), '-r', f'__ns:={namespace}']
    for name, value in overrides.items():
        command += ['-p', f'{name}:={_parameter_text(value)}']
    return command


def _parameter_text(value) -> str:
    """Write a parameter value as command-line YAML; repr keeps every bit of a float."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(repr(float(v)) for v in value) + ']'
    return repr(value)


def path_message(run: Run) -> Path:
    """
    Return the run's path in the base frame (empty frame_id), untimed.

    All stamps are zero, so the node spaces the poses by ``path_default_period``, which the
    run sets to the control period: every pose is then exactly one period's target, bit for
    bit the array the offline demo tracks. Stamped poses would be resampled from nanosecond
    stamps, moving the targets by about 1e-16 m; the fast constrained circle, with velocity
    limits binding in every period, amplifies that to about 1e-7 rad by the end of the path.
    """
    message = Path()
    for position in path_positions(run):
        pose = PoseStamped()
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = map(float, position)
        pose.pose.orientation.w = 1.0
        message.poses.append(pose)
    return message


class _Recorder(Node):
    """Sends one path to a node and keeps every status and joint state it sends back."""

    def __init__(self, namespace: str, samples: int):
        super().__init__('paper_demo', namespace=namespace)
        keep_all = QoSProfile(depth=samples + 1000, reliability=ReliabilityPolicy.RELIABLE)
        self.samples = samples     # played periods: the path's, then the node's path_length
        self.states = {}           # (sec, nanosec) -> JointState
        self.status = {}           # path index -> IKStatus of a played sample
        self.path_taken = False    # the node reports the path mode: the path arrived
        self._sent_at = -np.inf
        self._quarter = 0
        self.create_subscription(JointState, 'joint_states', self._on_state, keep_all)
        self.create_subscription(IKStatus, 'ik_status', self._on_status, keep_all)
        self._paths = self.create_publisher(
            Path, 'target_path', QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))

    def _on_state(self, message: JointState):
        self.states[_stamp(message)] = message

    def _on_status(self, message: IKStatus):
        if message.mode == IKStatus.MODE_PATH:
            self.path_taken = True
            if len(message.active_set):
                self.status[message.path_index] = message
                self.samples = message.path_length

    def connected(self) -> bool:
        """Return whether the node is publishing and listens to target_path."""
        return bool(self.states) and self._paths.get_subscription_count() > 0

    def deliver(self, path: Path, progress) -> bool:
        """
        Send ``path`` until the node has taken it, report progress; return whether all played.

        A path published just after discovery can miss a reader that has not matched this
        writer yet (volatile durability), hence the resend while the node has not reacted.
        """
        now = time.monotonic()
        if not self.path_taken and now - self._sent_at > RESEND_AFTER:
            self._paths.publish(path)
            self._sent_at = now
        done = 0
        while done in self.status and _stamp(self.status[done]) in self.states:
            done += 1
        if 4 * done // self.samples > self._quarter:
            self._quarter = 4 * done // self.samples
            progress(done, self.samples)
        return done == self.samples


def _stamp(message) -> tuple:
    return (message.header.stamp.sec, message.header.stamp.nanosec)


def record_run(run: Run, start, overrides: dict, joint_names, log_path: FilePath,
               progress) -> Series:
    """
    Start a node for ``run``, send its path and return what the node published.

    ``progress(done, total)`` is called as samples arrive. Raises ``RuntimeError`` with the
    node's log file named when the node exits early, stops publishing or publishes joints
    other than ``joint_names``.
    """
    namespace = f'/paper_demo/{run.name}'
    recorder = _Recorder(namespace, run.samples)
    path = path_message(run)
    with open(log_path, 'w') as log:
        process = subprocess.Popen(node_command(namespace, overrides), stdout=log,
                                   stderr=subprocess.STDOUT)
        try:
            _spin_until(recorder, process, recorder.connected, STARTUP_TIMEOUT, log_path,
                        'start')
            _spin_until(recorder, process, lambda: recorder.deliver(path, progress),
                        run.setting.duration + PLAYBACK_MARGIN, log_path, 'play its path')
        finally:
            stop_process(process)
            recorder.destroy_node()
    return _series(run, start, recorder, list(joint_names))


def _spin_until(recorder, process, condition, timeout, log_path, what):
    deadline = time.monotonic() + timeout
    while not condition():
        if process.poll() is not None:
            raise RuntimeError(f'ik_node exited with code {process.returncode} before it '
                               f'could {what}; see {log_path}')
        if time.monotonic() > deadline:
            raise RuntimeError(f'ik_node did not {what} within {timeout:g} s; see {log_path}')
        rclpy.spin_once(recorder, timeout_sec=0.05)


def stop_process(process: subprocess.Popen, timeout: float = STOP_TIMEOUT):
    """Interrupt a process as Ctrl-C does; kill it only if it does not exit in ``timeout`` s."""
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def _series(run: Run, start, recorder: _Recorder, joint_names: list) -> Series:
    status = [recorder.status[k] for k in range(recorder.samples)]
    states = [recorder.states[_stamp(message)] for message in status]
    for state in states:
        if list(state.name) != joint_names:
            raise RuntimeError(f'joint_states names {list(state.name)} are not {joint_names}')
    time, desired = played_targets(run, len(status))
    return Series(
        run=run, time=time, desired=desired,
        q=np.array([state.position for state in states]),
        velocity=np.array([state.velocity for state in states]),
        reported_error=np.array([message.position_error for message in status]),
        iterations=np.array([message.iterations for message in status]),
        converged=np.array([message.converged for message in status]),
        backtracked=np.array([message.backtracked for message in status]),
        start=np.asarray(start, dtype=float))

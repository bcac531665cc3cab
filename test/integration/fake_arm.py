# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
A fake robot for ik_node with ``feedback: true``, written here independently of mock_arm.

It takes ik_node's commands on joint_command in any command_interface, follows them as a robot
would (one update behind, or with a first-order lag; a joint can be blocked; it can go silent,
publish its joints in another order with a gripper joint, or publish bad messages), publishes
joint_states at its own rate (velocity commands: each moves its target by one control period's
worth when it arrives, as a controller that runs with the node does, whatever the timing),
and keeps every command with the state it measured then, so that the tests check what the
node commanded against what the arm did.
"""

import math
import threading
import time

import node_harness
import numpy as np
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

TYPES = {'joint_state': JointState, 'position': Float64MultiArray,
         'velocity': Float64MultiArray, 'trajectory': JointTrajectory}
RATE = 100.0      # Hz of joint_states
PERIOD = 1.0 / node_harness.packaged_parameters()['control_rate']     # s of a velocity command


class FakeArm(node_harness.Client):
    """The arm: commands in (``commands``: (command, measured state) pairs), states out."""

    def __init__(self, names, q, interface: str = 'joint_state', silent: bool = False,
                 namespace: str = ''):
        super().__init__('fake_arm', namespace)
        self.names, self.interface = list(names), interface
        self.q = np.array(q, dtype=float)
        self.target = self.q.copy()
        self.lag = 0.0                 # s; 0: the state is the last command
        self.blocked: set = set()
        self.silent = silent
        self.shuffled = False          # joints in reverse order, after a gripper joint
        self._lock = threading.Lock()
        self.commands = []             # (message, time.monotonic(), state when it arrived)
        self._states = self.publisher(JointState, 'joint_states', 10)
        self.node.create_subscription(TYPES[interface], 'joint_command', self._on_command, 1000)
        self.node.create_timer(1.0 / RATE, self._update)

    def _on_command(self, msg):
        with self._lock:
            self.commands.append((msg, time.monotonic(), self.q.copy()))
            if self.interface == 'joint_state':
                by_name = dict(zip(msg.name, msg.position))
                self.target = np.array([by_name[name] for name in self.names])
            elif self.interface == 'trajectory':
                by_name = dict(zip(msg.joint_names, msg.points[-1].positions))
                self.target = np.array([by_name[name] for name in self.names])
            elif self.interface == 'velocity':
                self.target = self.target + np.array(msg.data) * PERIOD
            else:
                self.target = np.array(msg.data)

    def _update(self):
        dt = 1.0 / RATE
        with self._lock:
            share = 1.0 if self.lag == 0 else 1.0 - math.exp(-dt / self.lag)
            held = np.array([name in self.blocked for name in self.names])
            self.q = np.where(held, self.q, self.q + share * (self.target - self.q))
            q = self.q.copy()
        if not self.silent:
            self.publish_state(self.names, q.tolist())

    def publish_state(self, names, positions, stamp_ns=None):
        """Publish one joint_states message as given (the stamp: now, unless given)."""
        if self.shuffled:
            names, positions = ['gripper'] + names[::-1], [0.04] + positions[::-1]
        msg = JointState(name=names, position=positions)
        if stamp_ns is None:
            msg.header.stamp = self.node.get_clock().now().to_msg()
        else:
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 10**9)
        self._states.publish(msg)

    def command_positions(self) -> np.ndarray:
        """Return the position of every command so far, in the arm's joint order."""
        with self._lock:
            messages = [msg for msg, _, _ in self.commands]
        if self.interface == 'joint_state':
            return np.array([[dict(zip(m.name, m.position))[n] for n in self.names]
                             for m in messages])
        if self.interface == 'trajectory':
            return np.array([[dict(zip(m.joint_names, m.points[-1].positions))[n]
                              for n in self.names] for m in messages])
        return np.array([m.data for m in messages])

    def wait_for_commands(self, count: int, timeout: float = 20.0):
        """Wait until ``count`` more commands than now have arrived."""
        start = len(self.commands)
        node_harness.wait_until(lambda: len(self.commands) >= start + count, timeout,
                                f'{count} commands')


def assert_commands_within_limits(model, positions, period: float, velocities=None):
    """
    Check consecutive commands, each one period's step of the node, against the limits.

    Positions, velocities by their differences, and accelerations (decelerations while
    slowing down).

    ``velocities``: the commands' own velocities (a JointState's, or a velocity command's),
    which must be those differences.
    """
    q = np.asarray(positions)
    assert np.all(q >= model.lower - 1e-9) and np.all(q <= model.upper + 1e-9), 'position'
    velocity = np.diff(q, axis=0) / period
    assert np.all(np.abs(velocity) <= model.velocity_limits * (1 + 1e-9)), 'velocity'
    if velocities is not None:
        np.testing.assert_allclose(np.asarray(velocities)[1:], velocity, rtol=1e-6, atol=1e-6)
    before, after = velocity[:-1], velocity[1:]
    change = np.abs(after - before) / period
    slowing = ((after * before >= 0) | (np.abs(after) < 1e-9)) & (np.abs(after) <= np.abs(before))
    limit = np.where(slowing, model.deceleration_limits, model.acceleration_limits)
    assert np.all(change <= limit * (1 + 1e-6) + 1e-6), 'acceleration'

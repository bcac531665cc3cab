# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
mock_arm: a stand-in robot for ik_node with ``feedback: true``, like ros2_control's mock hardware.

What it does and the faults it can show: doc/design.md, "The mock arm".
"""

from dataclasses import dataclass, field
from enum import StrEnum
import math
from pathlib import Path
import signal
import sys

import numpy as np
from numpy.typing import NDArray
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
import rclpy
from rclpy.executors import SingleThreadedExecutor
import rclpy.logging
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory
import yaml

from .feedback import CommandInterface
from .files import read_parameters_file
from ..exceptions import ConfigError

Array = NDArray[np.float64]
NODE_NAME = 'mock_arm'
PA10_JOINTS = [f'joint{i}' for i in range(1, 8)]
PA10_HOME = [0.0, 0.5, 0.0, 1.2, 0.0, 0.5, 0.0]


class Lag(StrEnum):
    """How the state follows the command each update."""

    NONE = 'none'                   # it is the last command (mock_components/GenericSystem)
    FIRST_ORDER = 'first_order'     # x += (1 - exp(-dt / time_constant)) (command - x)
    PROPORTIONAL = 'proportional'   # x += gain (command - x), as gz_ros2_control's position


@dataclass
class MockState:
    """The arm's state and how it follows its commands, without ROS."""

    q: Array
    lag: Lag = Lag.NONE
    time_constant: float = 0.05
    gain: float = 0.1
    offset: float = 0.0
    blocked: frozenset = frozenset()
    names: tuple = ()
    target: Array = field(init=False)

    def __post_init__(self):
        self.target = self.q.copy()

    def command_positions(self, positions) -> None:
        """Take a position command; a non-finite entry leaves its joint's target alone."""
        values = np.asarray(positions, dtype=float)
        self.target = np.where(np.isfinite(values), values, self.target)

    def command_velocities(self, velocities, dt: float) -> None:
        """Take a velocity command for one update: the target moves by it (integrated)."""
        values = np.asarray(velocities, dtype=float)
        self.target = self.target + np.where(np.isfinite(values), values, 0.0) * dt

    def update(self, dt: float) -> None:
        """Move the state towards the target for one update of ``dt`` s."""
        if self.lag is Lag.FIRST_ORDER:
            share = 1.0 - math.exp(-dt / self.time_constant)
        elif self.lag is Lag.PROPORTIONAL:
            share = self.gain
        else:
            share = 1.0
        moved = self.q + share * (self.target + self.offset - self.q)
        held = np.array([name in self.blocked for name in self.names], dtype=bool)
        self.q = np.where(held, self.q, moved)


class MockArm(Node):
    """The mock robot: joint_command in, joint_states out."""

    def __init__(self):
        super().__init__(NODE_NAME)
        ro = ParameterDescriptor(read_only=True)
        node = self._node_parameters(
            self.declare_parameter('node_parameters_file', '', ro).value)
        self._names = tuple(self.declare_parameter(
            'joint_names', node.get('joint_names', PA10_JOINTS), ro).value)
        # Dynamically typed: a parameters file may give whole numbers ([0, 1, 0, ...]).
        given = self.declare_parameter('initial_positions', node.get(
            'initial_positions', PA10_HOME), ParameterDescriptor(
                read_only=True, dynamic_typing=True)).value
        try:
            start = [float(v) for v in given]
        except (TypeError, ValueError):
            raise ConfigError(f'initial_positions must be numbers, got {given!r}') from None
        interface = self.declare_parameter('command_interface', 'joint_state', ro).value
        self._rate = float(self.declare_parameter('rate', 100.0, ro).value)
        if len(start) != len(self._names) or not self._rate > 0:
            raise ConfigError(f'initial_positions must have {len(self._names)} values and rate '
                              f'must be positive, got {start} and {self._rate}')
        self._interface = CommandInterface(interface)
        self._state = MockState(np.array(start, dtype=float), names=self._names)
        for name, default in (('lag', 'none'), ('time_constant', 0.05),
                              ('position_proportional_gain', 0.1), ('position_offset', 0.0),
                              ('blocked_joints', ''), ('publish_states', True),
                              ('shuffled', False), ('extra_joints', '')):
            self.declare_parameter(name, default)
        self._apply([self.get_parameter(name) for name in (
            'lag', 'time_constant', 'position_proportional_gain', 'position_offset',
            'blocked_joints', 'publish_states', 'shuffled', 'extra_joints')])
        self.add_on_set_parameters_callback(self._on_set)
        message_type = {CommandInterface.JOINT_STATE: JointState,
                        CommandInterface.TRAJECTORY: JointTrajectory}.get(
                            self._interface, Float64MultiArray)
        self.create_subscription(message_type, 'joint_command', self._on_command, 10)
        self._states = self.create_publisher(JointState, 'joint_states', 10)
        self._previous = self._state.q.copy()
        self._velocity = np.zeros(len(self._names))
        self.create_timer(1.0 / self._rate, self._update)
        self.get_logger().info(f'{len(self._names)} joints, {self._rate:g} Hz, commands as '
                               f'{self._interface}')

    def _on_set(self, parameters) -> SetParametersResult:
        try:
            self._apply(parameters)
        except ValueError as error:
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def _node_parameters(self, path: str) -> dict:
        """Return what ik_node's parameters file gives ik_node in this namespace ('': none)."""
        if not path:
            return {}
        try:
            return read_parameters_file(Path(path), self.get_namespace())
        except (OSError, yaml.YAMLError, AttributeError) as error:
            raise ConfigError(f'node_parameters_file {path}: '
                              + ' '.join(str(error).split())) from None

    def _apply(self, parameters) -> None:
        """Take run-time parameters (ConfigError for a bad one; nothing changes then)."""
        state, changes, own = self._state, {}, {}
        for parameter in parameters:
            name, value = parameter.name, parameter.value
            if name == 'lag':
                changes['lag'] = Lag(value)
            elif name == 'time_constant':
                if not (isinstance(value, float) and 0 < value < math.inf):
                    raise ConfigError(f'{name} must be a positive double, got {value!r}')
                changes['time_constant'] = value
            elif name == 'position_proportional_gain':
                # Each update moves by gain x the error: above 1 it overshoots, above 2 diverges.
                if not (isinstance(value, float) and 0 < value <= 1):
                    raise ConfigError(f'{name} must be a double in (0, 1], got {value!r}')
                changes['gain'] = value
            elif name == 'position_offset':
                if not math.isfinite(value):
                    raise ConfigError(f'{name} must be finite, got {value!r}')
                changes['offset'] = float(value)
            elif name == 'blocked_joints':
                changes['blocked'] = frozenset(self._joints(name, value, known=True))
            elif name == 'extra_joints':
                own[name] = self._joints(name, value, known=False)
            elif name in ('publish_states', 'shuffled'):
                own[name] = value
        for key, value in changes.items():
            setattr(state, key, value)
        for key, value in own.items():
            setattr(self, '_' + key, value)

    def _joints(self, parameter: str, value: str, known: bool) -> list[str]:
        """Return the names in ``value``: all of the arm's (``known``) or none of them."""
        names = _names(value)
        wrong = [n for n in names if (n in self._names) != known]
        if wrong:
            raise ConfigError(f'{parameter}: {wrong} ' + (
                'are not joints of the arm' if known else 'are joints of the arm already'))
        return names

    def _on_command(self, msg) -> None:
        if self._interface is CommandInterface.JOINT_STATE:
            by_name = dict(zip(msg.name, msg.position))
            positions = [by_name.get(name, math.nan) for name in self._names]
        elif self._interface is CommandInterface.TRAJECTORY:
            if not msg.points:
                return
            by_name = dict(zip(msg.joint_names, msg.points[-1].positions))
            positions = [by_name.get(name, math.nan) for name in self._names]
        elif len(msg.data) != len(self._names):
            self.get_logger().warning(f'joint_command ignored: {len(msg.data)} values for '
                                      f'{len(self._names)} joints',
                                      throttle_duration_sec=1.0)
            return
        elif self._interface is CommandInterface.VELOCITY:
            self._velocity = np.array(msg.data, dtype=float)
            return
        else:
            positions = list(msg.data)
        self._state.command_positions(positions)

    def _update(self) -> None:
        dt = 1.0 / self._rate
        state = self._state
        if self._interface is CommandInterface.VELOCITY:
            state.command_velocities(self._velocity, dt)
        self._previous = state.q.copy()
        state.update(dt)
        if not self._publish_states:
            return
        names, positions = list(self._names), state.q.tolist()
        velocities = ((state.q - self._previous) / dt).tolist()
        if self._shuffled:
            names, positions, velocities = names[::-1], positions[::-1], velocities[::-1]
        extra = list(self._extra_joints)
        msg = JointState(name=extra + names, position=[0.0] * len(extra) + positions,
                         velocity=[0.0] * len(extra) + velocities)
        msg.header.stamp = self.get_clock().now().to_msg()
        self._states.publish(msg)


def _names(text: str) -> list[str]:
    """Return the names of a comma-separated list ('' is none)."""
    return [name.strip() for name in str(text).split(',') if name.strip()]


def main(args=None) -> int:
    """Run mock_arm until SIGINT or SIGTERM (exit 0)."""
    rclpy.init(args=sys.argv if args is None else args,
               signal_handler_options=SignalHandlerOptions.NO)
    stop = []
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.append(True))
    try:
        node = MockArm()
    except ValueError as error:
        rclpy.logging.get_logger(NODE_NAME).fatal(f'invalid parameters: {error}')
        rclpy.try_shutdown()
        return 1
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    while not stop:
        executor.spin_once(timeout_sec=0.1)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The arm in the loop: the fast line through ik_node with ``feedback: true`` and a lagging mock_arm.

mock_arm (a first-order lag of LAG s, starting on the line's first point) publishes the
measured state; ik_node starts from it, follows the path as its commands (joint_command), and
keeps them within reach of what the arm measures. The figure and the results.md section
compare what was commanded with what the arm did, at the commands' stamps.
"""

from dataclasses import dataclass
from pathlib import Path
import subprocess
import time

from matplotlib.figure import Figure
import numpy as np
from pa10_active_set_ik.ros.files import executable_path
from pa10_active_set_ik_interfaces.msg import IKStatus
import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from .online import node_command, path_message, stop_process
from .paper_tasks import ACCELERATION_LIMITED

RUN = ACCELERATION_LIMITED[0]      # the fast line, with the packaged acceleration limits
LAG = 0.03                         # s: mock_arm's first-order time constant (3 periods)
NAMESPACE = '/paper_demo/closed_loop'
HEADING = '## The arm in the loop: the fast line on a lagging mock_arm'
TIMEOUT = 60.0                     # s for the whole run
SETTLE = 0.5                       # s recorded after the path has ended: 16 lags


@dataclass(frozen=True)
class ClosedLoop:
    """What ik_node commanded and what the arm measured, at the commands' stamps."""

    time: np.ndarray          # s from the first command
    commanded: np.ndarray     # (K, n) rad
    measured: np.ndarray      # (K, n) rad, interpolated at the commands' stamps
    resyncs: int
    message: str              # ik_status.message when the path had ended

    @property
    def gap(self) -> np.ndarray:
        """Return the largest |commanded - measured| over the joints, per command (rad)."""
        return np.max(np.abs(self.commanded - self.measured), axis=1)


class _Recorder(Node):
    def __init__(self):
        super().__init__('closed_loop_demo', namespace=NAMESPACE)
        keep = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
        self.commands, self.states, self.status = [], [], []
        self.create_subscription(JointState, 'joint_command', self.commands.append, keep)
        self.create_subscription(JointState, 'joint_states', self.states.append, keep)
        self.create_subscription(IKStatus, 'ik_status', self.status.append, keep)
        self.paths = self.create_publisher(
            type(path_message(RUN)), 'target_path',
            QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))


def record(start, logs: Path) -> ClosedLoop:
    """Run mock_arm at ``start`` and ik_node with feedback; send the line; return the record."""
    mock = [str(executable_path().parent / 'mock_arm'), '--ros-args', '-r',
            f'__ns:={NAMESPACE}', '-p', 'lag:=first_order', '-p', f'time_constant:={LAG}',
            '-p', 'initial_positions:=[' + ', '.join(repr(float(v)) for v in start) + ']']
    node = node_command(NAMESPACE, {'feedback': True, 'path_default_period': 0.01})
    recorder = _Recorder()
    processes = []
    try:
        for command, name in ((mock, 'mock_arm'), (node, 'ik_node_closed_loop')):
            processes.append(subprocess.Popen(command, stdout=open(logs / f'{name}.log', 'w'),
                                              stderr=subprocess.STDOUT))
        # mock_arm's states too: each pair of processes discovers the other on its own.
        _spin_until(recorder, lambda: recorder.commands and recorder.states and recorder.paths
                    .get_subscription_count(), 'start')
        recorder.paths.publish(path_message(RUN))
        _spin_until(recorder, lambda: _played(recorder.status), 'play the line')
        settled = time.monotonic() + SETTLE      # the lagging arm comes to rest too
        _spin_until(recorder, lambda: time.monotonic() > settled, 'settle')
    finally:
        for process in processes:
            stop_process(process)
        recorder.destroy_node()
    return _aligned(recorder)


def _played(status) -> bool:
    """Return whether the path was taken and has ended (the node idle again after it)."""
    modes = [s.mode for s in status]
    return IKStatus.MODE_PATH in modes and modes[-1] == IKStatus.MODE_IDLE and \
        modes.index(IKStatus.MODE_PATH) < len(modes) - 1


def _spin_until(recorder, condition, what: str) -> None:
    deadline = time.monotonic() + TIMEOUT
    while not condition():
        if time.monotonic() > deadline:
            raise RuntimeError(f'closed loop: ik_node and mock_arm did not {what} within '
                               f'{TIMEOUT:g} s')
        rclpy.spin_once(recorder, timeout_sec=0.05)


def _aligned(recorder) -> ClosedLoop:
    """Return the commands from the path's start, with the measured states at their stamps."""
    path = next(s for s in recorder.status if s.mode == IKStatus.MODE_PATH)
    begin = _seconds(path.header.stamp) - 0.2
    commands = [m for m in recorder.commands if _seconds(m.header.stamp) >= begin]
    stamps = np.array([_seconds(m.header.stamp) for m in commands])
    measured_at = np.array([_seconds(m.header.stamp) for m in recorder.states])
    measured = np.array([m.position for m in recorder.states])
    return ClosedLoop(
        time=stamps - stamps[0], commanded=np.array([m.position for m in commands]),
        measured=np.column_stack([np.interp(stamps, measured_at, measured[:, j])
                                  for j in range(measured.shape[1])]),
        resyncs=recorder.status[-1].resyncs, message=recorder.status[-1].message)


def _seconds(stamp) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def write_csv(loop: ClosedLoop, path: Path) -> Path:
    """Write time, commanded and measured angles (rad) and the gap as CSV."""
    n = loop.commanded.shape[1]
    header = ['time'] + [f'commanded_{j + 1}' for j in range(n)] + \
        [f'measured_{j + 1}' for j in range(n)] + ['gap']
    table = np.column_stack([loop.time, loop.commanded, loop.measured, loop.gap])
    np.savetxt(path, table, delimiter=',', header=','.join(header), comments='', fmt='%.17g')
    return path


def write_figure(loop: ClosedLoop, path: Path) -> Path:
    """Plot commanded (solid) and measured (dashed) joint angles, and the gap below."""
    figure = Figure(figsize=(9, 6), dpi=100, layout='constrained')
    angles, gap = figure.subplots(2, 1, sharex=True, height_ratios=(3, 1))
    for j in range(loop.commanded.shape[1]):
        line, = angles.plot(loop.time, np.degrees(loop.commanded[:, j]), label=f'joint {j + 1}')
        angles.plot(loop.time, np.degrees(loop.measured[:, j]), '--', color=line.get_color())
    angles.set_ylabel('angle (deg)')
    angles.set_title(f'{RUN.task}, {RUN.setting.name} setting, mock_arm lag {LAG:g} s: '
                     'commanded (solid), measured (dashed)')
    angles.legend(ncol=4, fontsize='small')
    gap.plot(loop.time, np.degrees(loop.gap), color='black')
    gap.set_ylabel('gap (deg)')
    gap.set_xlabel('time (s)')
    figure.savefig(path)
    return path


def markdown(loop: ClosedLoop, model, tolerance: float) -> str:
    """Return the results.md section of the closed loop."""
    velocity = np.diff(loop.commanded, axis=0) / np.diff(loop.time)[:, None]
    end_error = np.linalg.norm(model.position(loop.measured[-1])
                               - model.position(loop.commanded[-1]))
    return '\n'.join([
        HEADING, '',
        f'ik_node with `feedback: true` commands mock_arm (first-order lag {LAG:g} s, '
        f"{LAG / 0.01:g} periods), which starts on the line's first point; the fast line "
        f'({RUN.setting.duration:g} s) is sent as a path. The gap is the largest |commanded - '
        'measured| angle over the joints, with the measured state interpolated at each '
        "command's stamp.", '',
        '| commands | largest gap | resync_tolerance | resyncs | largest speed / limit | '
        'tip, measured vs commanded at the end |',
        '| --- | --- | --- | --- | --- | --- |',
        f'| {len(loop.time)} | {np.degrees(loop.gap.max()):.3g} deg | '
        f'{np.degrees(tolerance):.3g} deg | {loop.resyncs} | '
        f'{np.max(np.abs(velocity) / model.velocity_limits):.3f} | {end_error * 1e3:.3g} mm |',
        '', f'ik_status.message at the end: "{loop.message}"', ''])

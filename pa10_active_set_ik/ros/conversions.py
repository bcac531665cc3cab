# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""ROS messages to the core's arrays and back: plain functions, no node state."""

from collections.abc import Sequence

from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
import numpy as np
from numpy.typing import NDArray
from pa10_active_set_ik_interfaces.msg import IKStatus
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, Header
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from .feedback import CommandInterface
from .health import Report
from .tracker import CycleReport
from ..exceptions import RequestError
from ..ik.model import ArmModel
from ..ik.rotations import quaternion_to_rotation, quaternions_to_rotations
from ..ik.target import check_position, require_bounded

Array = NDArray[np.float64]
LATEST_NS = (2**31 - 1) * 10**9 + 999_999_999     # the latest builtin_interfaces/Time


def check_frame(frame_id: str, base_frame: str) -> None:
    """Refuse a frame other than the base frame (an empty frame_id means the base frame)."""
    if frame_id not in ('', base_frame):
        raise RequestError(f'frame_id {frame_id!r} is not {base_frame!r} (nor empty); this node '
                           'does not transform between frames')


def point_target(xyz: Sequence[float], model: ArmModel) -> Array:
    """Return a point's x, y, z as a target position (3,): finite, within the target_bound."""
    position = np.array(xyz, dtype=float)
    check_position(position, model.target_bound)
    return position


def unpack_pose(msg: PoseStamped, model: ArmModel,
                orientation: bool = True) -> tuple[Array, Array | None]:
    """
    Return the position (3,) and rotation (3, 3) of a PoseStamped in the model's base frame.

    The position must be within the arm's ``target_bound``. ``orientation`` False: the
    quaternion is not used, so only checked to be finite, and the rotation is None.
    """
    p, o = msg.pose.position, msg.pose.orientation
    return pose_target(msg.header.frame_id, (p.x, p.y, p.z, o.x, o.y, o.z, o.w), model,
                       orientation)


def pose_target(frame_id: str, numbers: Sequence[float], model: ArmModel,
                orientation: bool = True) -> tuple[Array, Array | None]:
    """
    Return the position and rotation of a pose's frame id and seven numbers (:func:`unpack_pose`).

    The numbers: the position's x, y, z and the orientation's x, y, z, w.
    """
    check_frame(frame_id, model.base_frame)
    position = point_target(numbers[:3], model)
    quaternion = list(numbers[3:])
    if orientation:
        return position, quaternion_to_rotation(quaternion)
    if not np.all(np.isfinite(quaternion)):
        raise RequestError(f'orientation not finite: {quaternion}')
    return position, None


def unpack_poses(frames: frozenset[str], values: Array,
                 model: ArmModel) -> tuple[Array, Array, Array]:
    """
    Return the stamps (N,) in seconds, positions (N, 3) and rotations (N, 3, 3) of many poses.

    The poses' frame ids and numbers as :mod:`.path_bytes` reads them; the checks of
    :func:`unpack_pose`, made on all of them at once.
    """
    for frame_id in frames:
        check_frame(frame_id, model.base_frame)
    positions = values[:, 2:5]
    bound = model.target_bound
    # Each coordinate first (NaN fails), so that the squared norms cannot overflow.
    inside = np.all(np.abs(positions) <= bound, axis=1)
    inside[inside] = np.einsum('ij,ij->i', positions[inside], positions[inside]) <= bound ** 2
    if not inside.all():
        k = int(np.flatnonzero(~inside)[0])
        try:
            check_position(positions[k], bound)
        except RequestError as error:
            raise RequestError(f'pose {k}: {error}') from None
    stamps = values[:, 0] + 1e-9 * values[:, 1]
    return stamps, positions, quaternions_to_rotations(values[:, 5:])


def seed_positions(seed: JointState, names: list[str]) -> Array | None:
    """Return the joint positions of a seed, matched by name; None for an empty seed."""
    if not seed.name and not seed.position:
        return None
    if len(seed.name) != len(seed.position):
        raise RequestError(f'seed has {len(seed.name)} names but {len(seed.position)} '
                           'positions; name every position')
    by_name = dict(zip(seed.name, seed.position))
    if len(by_name) != len(seed.name):
        raise RequestError(f'seed names a joint more than once: {list(seed.name)}')
    unknown = sorted(set(by_name) - set(names))
    missing = [name for name in names if name not in by_name]
    if unknown or missing:
        raise RequestError(f'seed joint names must be {names}; unknown {unknown}, '
                           f'missing {missing}')
    values = np.array([by_name[name] for name in names])
    require_bounded('seed positions', values)
    return values


def time_budget(timeout: Duration) -> float | None:
    """Return the seconds of a Duration, fractions included; None for zero (the default)."""
    if timeout.sec < 0 or timeout.nanosec >= 1_000_000_000:
        raise RequestError(f'timeout must be a non-negative Duration, got sec={timeout.sec} '
                           f'nanosec={timeout.nanosec}')
    seconds = timeout.sec + 1e-9 * timeout.nanosec
    return seconds if seconds > 0 else None


def period_stamp(epoch_ns: int, period: float, index: int) -> Time:
    """
    Return the nominal end of control period ``index``: epoch + (index + 1) whole periods.

    ``epoch_ns`` is the start of period 0 on the node's clock. A JointState's position is
    where the arm is at the end of its period and its velocity that period's dq / dt, so the
    stamp is that end; periods are whole nanoseconds, so stamps differ by whole periods.
    """
    nanoseconds = epoch_ns + (index + 1) * round(period * 1e9)
    return Time(sec=nanoseconds // 10**9, nanosec=nanoseconds % 10**9)


def joint_state(report: CycleReport, names: list[str], header: Header) -> JointState:
    """Return the JointState of one control period."""
    return JointState(header=header, name=names, position=report.q.tolist(),
                      velocity=report.velocity.tolist())


def ik_status(report: CycleReport, names: list[str], header: Header, overruns: int) -> IKStatus:
    """Return the IKStatus of one control period."""
    return IKStatus(
        header=header, mode=int(report.mode), position_error=report.position_error,
        orientation_error=report.orientation_error, converged=report.converged,
        iterations=report.iterations, backtracked=report.backtracked,
        compute_time=report.compute_time, joint_names=names, active_set=report.cases.tolist(),
        path_index=report.path_index, path_length=report.path_length, message=report.message,
        overruns=overruns, feedback=int(report.feedback), measured_age=report.measured_age,
        measured_stamp=time(report.measured_stamp), measured_gap=report.measured_gap,
        resyncs=report.resyncs,
        resync_joints=list(report.resync_joints), measured_rejected=report.measured_rejected)


def command(interface: CommandInterface, report: CycleReport, names: list[str],
            header: Header, period: float):
    """
    Return one control period's command on joint_command, in the form of ``interface``.

    joint_state: the period's end state (positions, and velocities dq / dt); position and
    velocity: Float64MultiArray in ``names`` order (a JointGroup*Controller's ~/commands), the
    velocity with the arm's drift corrected (``command_velocity``);
    trajectory: one point at the period's end, positions only, starting now (stamp 0), so that
    joint_trajectory_controller's Jazzy defaults take it (no velocity at the trajectory's end).
    """
    if interface is CommandInterface.JOINT_STATE:
        return joint_state(report, names, header)
    if interface is CommandInterface.POSITION:
        return Float64MultiArray(data=report.q.tolist())
    if interface is CommandInterface.VELOCITY:
        velocity = report.velocity if report.command_velocity is None else report.command_velocity
        return Float64MultiArray(data=velocity.tolist())
    return JointTrajectory(joint_names=names, points=[JointTrajectoryPoint(
        positions=report.q.tolist(), time_from_start=duration(period))])


def diagnostics(report: Report, name: str, stamp: Time) -> DiagnosticArray:
    """Return the node's health report as /diagnostics takes it: one status, its values."""
    status = DiagnosticStatus(level=bytes([int(report.level)]), name=name,
                              message=report.message, hardware_id='')
    status.values = [KeyValue(key=key, value=f'{value:.6g}' if isinstance(value, float)
                              else str(value)) for key, value in report.values.items()]
    return DiagnosticArray(header=Header(stamp=stamp), status=[status])


def duration(seconds: float) -> Duration:
    """Return a Duration of ``seconds`` (>= 0), to the nearest nanosecond."""
    nanoseconds = round(seconds * 1e9)
    return Duration(sec=nanoseconds // 10**9, nanosec=nanoseconds % 10**9)


def final_command(interface: CommandInterface, n: int) -> Float64MultiArray | None:
    """
    Return the command to send as the node stops, None where none is needed.

    A velocity controller holds its last command until another comes, so the arm would run on:
    it is left at rest. The position forms hold their last position themselves.
    """
    return Float64MultiArray(data=[0.0] * n) if interface is CommandInterface.VELOCITY else None


def command_type(interface: CommandInterface):
    """Return the message type of ``interface``'s commands."""
    return {CommandInterface.JOINT_STATE: JointState, CommandInterface.POSITION: Float64MultiArray,
            CommandInterface.VELOCITY: Float64MultiArray,
            CommandInterface.TRAJECTORY: JointTrajectory}[interface]


def time(seconds: float) -> Time:
    """
    Return seconds (>= 0; NaN: none) as a builtin_interfaces/Time, to the nanosecond.

    At most the latest time a Time holds (its sec is an int32): a stamp read from one rounds
    to the nanosecond, and may round past it.
    """
    if not seconds >= 0:
        return Time()
    nanoseconds = min(round(seconds * 1e9), LATEST_NS)
    return Time(sec=nanoseconds // 10**9, nanosec=nanoseconds % 10**9)

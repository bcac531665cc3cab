# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The parameters of ik_node and their checks, without ROS: one :class:`Spec` per parameter.

The node turns the values into a :class:`NodeConfig` with :func:`build_config` at start-up
and for every run-time change, so a YAML file and ``ros2 param set`` meet the same rules;
:mod:`.files` reads parameters files.
"""

from dataclasses import dataclass, replace
import difflib
import math
import numbers
import sys

import numpy as np

from .feedback import CommandInterface, FeedbackConfig
from ..exceptions import ConfigError, ModelError
from ..ik.model import ArmModel, DEFAULT_BASE_FRAME, DEFAULT_TIP_FRAME, MIN_ACCELERATION
from ..ik.settings import Method, PeriodStop, SolverSettings
from ..ik.solver import ActiveSetIK
from ..ik.target import bounded, MAX_COORDINATE

NODE_NAME = 'pa10_ik'
MAX_CONTROL_RATE = 1000.0  # Hz
MAX_THREAD_PRIORITY = 99   # Linux SCHED_FIFO
MAX_WORKERS = 8            # solve_ik worker processes
MAX_WEIGHT = 1e6           # largest q_gain and orientation_weight
MAX_SECONDS = 3600.0       # largest path_default_period and service_time_budget
MAX_STOPPING = 60.0        # s; the longest a joint may take to stop from its velocity limit
# Relative slack at a range's ends, rclpy's Node.PARAM_REL_TOL: a limit written with fewer digits
# than the URDF's counts as the URDF's.
RANGE_TOLERANCE = 1e-6
# Parameters every rclpy node declares itself.
ROS_PARAMETERS = ('use_sim_time', 'start_type_description_service')
# Keys of ros2_control's and MoveIt's joint_limits.yaml that this node does not use; accepted
# under a joint's entry so that such a file can be pasted.
UNUSED_JOINT_LIMIT_KEYS = (
    'has_jerk_limits', 'max_jerk', 'has_effort_limits', 'max_effort',
    'angle_wraparound', 'has_soft_limits', 'k_position', 'k_velocity', 'soft_lower_limit',
    'soft_upper_limit')


@dataclass(frozen=True)
class Spec:
    """One node parameter as ``ros2 param describe`` shows it."""

    name: str
    default: object
    description: str
    read_only: bool = False
    bounds: tuple | None = None     # inclusive (low, high) of a scalar number
    constraints: str = ''
    # An empty list default: declared a double array without a value (rclpy would type [] a
    # byte array), which reads as the default.
    unset_array: bool = False


ROBOT_SPECS = (
    Spec('robot_description', '',
         'URDF XML of the arm (as robot_state_publisher takes it); empty = '
         'robot_description_file', read_only=True),
    Spec('robot_description_file', '',
         'URDF file of the arm, used when robot_description is empty; empty = the packaged '
         'PA-10', read_only=True),
    Spec('base_frame', DEFAULT_BASE_FRAME,
         'URDF frame of every target (frame_id must be empty or this)', read_only=True),
    Spec('tip_frame', DEFAULT_TIP_FRAME, 'URDF frame driven to the target', read_only=True),
)

SETTINGS_SPECS = (
    Spec('method', 'coupled',
         'solver method: coupled (the exact coupled step) or paper '
         "(the paper's per-joint steps)", constraints='one of: ' + ', '.join(Method)),
    Spec('q_gain', [1.0], 'method paper: weights q_i > 0 of the joint steps, one for all joints '
         'or one each', bounds=(0.0, MAX_WEIGHT),
         constraints='1 or len(joint_names) values, each > 0'),
    Spec('learning_rate', 0.5, 'method paper: step size eta of each iteration (paper: 0.5)',
         bounds=(0.0, 1.0), constraints='0 < value <= 1'),
    Spec('position_tolerance', 1e-3,
         'm; converged below this tip position error (paper: squared error 1e-6)',
         bounds=(0.0, 1.0), constraints='0 < value <= 1'),
    Spec('orientation_tolerance', 1e-3,
         'rad; converged below this orientation error, when orientation is used',
         bounds=(0.0, math.pi), constraints='0 < value <= pi'),
    Spec('max_iterations', 1000, 'inner iterations per control period and per solve_ik call',
         bounds=(1, 1_000_000)),
    Spec('orientation_weight', 0.0,
         'm^2/rad^2; weight of the orientation error; 0 = position only (the paper)',
         bounds=(0.0, MAX_WEIGHT)),
    Spec('enforce_limits', True,
         "keep every joint within its position and velocity limits; false = the paper's "
         'unconstrained runs'),
    Spec('control_rate', 100.0, 'Hz; control periods per second (joint_states, ik_status)',
         read_only=True, bounds=(1.0, MAX_CONTROL_RATE)),
    Spec('initial_positions', [0.0, 0.5, 0.0, 1.2, 0.0, 0.5, 0.0],
         'rad; joint positions at start-up, one per joint', read_only=True,
         constraints='inside the position limits while enforce_limits is true'),
    Spec('cycle_budget_fraction', 0.5,
         'share of the control period the solver may spend in one period',
         bounds=(0.0, 1.0), constraints='0 < value <= 1'),
    Spec('path_default_period', 0.01, 's; spacing of target_path poses whose stamps are all equal',
         bounds=(0.0, MAX_SECONDS), constraints='0 < value'),
    Spec('service_time_budget', 0.05, 's; solve_ik time budget when the request gives none',
         bounds=(0.0, MAX_SECONDS), constraints='0 < value'),
    Spec('thread_priority', 50,
         'SCHED_FIFO priority of the control loop thread (needs CAP_SYS_NICE or an rtprio '
         "limit; ros2_control's default); 0 = normal scheduling", read_only=True,
         bounds=(0, MAX_THREAD_PRIORITY)),
    Spec('solver_workers', 1,
         'worker processes solving solve_ik calls, as many at once (paths have one more); '
         "the control loop's process only steps, takes messages and publishes",
         read_only=True, bounds=(1, MAX_WORKERS)),
    Spec('period_stop', 'continuous',
         'what ends a control period once the tolerances are met: continuous (the arm follows '
         "a moving target every period) or tolerance (the paper's rule: it stands still "
         'while within them)', constraints='one of: ' + ', '.join(PeriodStop)),
)


POSTURE_SPECS = (
    Spec('posture_weight', 0.0,
         'fraction of the way to rest_positions the joints the target leaves free move per '
         'control period that has met its target, in the null space of the target; 0 = off '
         '(the paper)',
         bounds=(0.0, 1.0)),
    Spec('rest_positions', [],
         'rad; the posture the free joints return to, one per joint; not set = '
         'initial_positions',
         constraints='not set or len(joint_names) values, inside the position limits while '
         'enforce_limits is true', unset_array=True),
)


FEEDBACK_SPECS = (
    Spec('feedback', False,
         "true: read the arm's measured state on joint_states and send commands on "
         'joint_command (a real robot, a simulator, mock_arm); false: publish the state the '
         'node integrates on joint_states', read_only=True),
    Spec('command_interface', CommandInterface.JOINT_STATE.value,
         'form of the commands on joint_command (feedback true): joint_state (positions and '
         'velocities), position or velocity (Float64MultiArray in joint_names order, for '
         "ros2_control's JointGroup*Controller), trajectory (JointTrajectory for "
         'joint_trajectory_controller)', read_only=True,
         constraints='one of: ' + ', '.join(CommandInterface)),
    Spec('resync_tolerance', 0.2,
         'rad; a command keeps within half of this of the measured state as far as its limits '
         'allow; further apart on any joint, the node starts again from the measured state',
         bounds=(0.0, math.pi), constraints='0 < value <= pi'),
    Spec('state_timeout', 0.25,
         "s on the node's clock; no measured state for this long: brake to rest and hold",
         bounds=(0.0, MAX_SECONDS), constraints='0 < value'),
)
# The parameters after the robot's and the joints' (whose specs come from the URDF).
NODE_SPECS = SETTINGS_SPECS + POSTURE_SPECS + FEEDBACK_SPECS


def joint_specs(model: ArmModel) -> tuple:
    """
    Specs of ``joint_names`` and of ``joint_limits.<joint>.*``, defaulting to the URDF.

    Their bounds are the URDF's limits: a configured limit may tighten them, never loosen them.
    """
    specs = [Spec('joint_names', list(model.joint_names),
                  'joints from base_frame to tip_frame, in URDF order', read_only=True)]
    for i, joint in enumerate(model.joint_names):
        prefix = f'joint_limits.{joint}.'
        positions = float(model.lower[i]), float(model.upper[i])
        within = f"{joint}'s URDF limits: a configured limit may tighten them, not loosen them"
        velocity = urdf_velocity_limit(model, i)
        specs += [
            Spec(prefix + 'has_position_limits', False,
                 'use min_position/max_position instead of the URDF limits'),
            Spec(prefix + 'min_position', float(model.lower[i]), 'rad; lower position limit',
                 bounds=positions, constraints=within),
            Spec(prefix + 'max_position', float(model.upper[i]), 'rad; upper position limit',
                 bounds=positions, constraints=within),
            Spec(prefix + 'has_velocity_limits', False,
                 'use max_velocity instead of the URDF limit'),
            Spec(prefix + 'max_velocity', float(model.velocity_limits[i]),
                 'rad/s; velocity limit, > 0', bounds=(0.0, velocity),
                 constraints=f"0 < value; the top is {joint}'s URDF limit: a configured "
                 'limit may tighten it, not loosen it'),
        ]
        specs += [
            Spec(prefix + 'has_acceleration_limits', False,
                 'limit the acceleration to max_acceleration (a URDF has none)'),
            Spec(prefix + 'max_acceleration', math.inf, 'rad/s^2; acceleration limit, > 0',
                 bounds=(0.0, math.inf)),
            Spec(prefix + 'has_deceleration_limits', False,
                 'limit slowing down to max_deceleration instead of max_acceleration'),
            Spec(prefix + 'max_deceleration', math.inf, 'rad/s^2; deceleration limit, > 0',
                 bounds=(0.0, math.inf)),
        ]
    return tuple(specs)


@dataclass(frozen=True)
class NodeConfig:
    """Everything the node runs with, valid by construction (see :func:`build_config`)."""

    model: ArmModel                 # the URDF chain with the configured limits
    settings: SolverSettings
    control_rate: float
    initial_positions: np.ndarray
    cycle_budget_fraction: float
    path_default_period: float
    service_time_budget: float
    thread_priority: int
    solver_workers: int = 1
    feedback: FeedbackConfig | None = None      # None: feedback false

    @property
    def period(self) -> float:
        """Control period in seconds."""
        return 1.0 / self.control_rate

    @property
    def cycle_budget(self) -> float:
        """Seconds the solver may spend in one control period."""
        return self.cycle_budget_fraction * self.period

    def outside_limits(self, q) -> str:
        """Describe the first joint of ``q`` outside the position limits; '' if none."""
        return outside_limits(self.model, q)

    def make_solver(self) -> ActiveSetIK:
        """Return a solver with its own copy of the model (Pinocchio data is not shareable)."""
        return ActiveSetIK(self.model.with_limits(), self.settings)


def load_model(values) -> ArmModel:
    """Load the URDF chain named by the robot parameters."""
    frames = values['base_frame'], values['tip_frame']
    text = values['robot_description'].strip()
    try:
        if text:
            return ArmModel.from_urdf_string(text, *frames)
        return ArmModel.from_urdf(values['robot_description_file'] or None, *frames)
    except ModelError as error:
        source = 'robot_description' if text else 'robot_description_file'
        raise ConfigError(f'{source}/base_frame/tip_frame: {error}') from error


def build_config(values, urdf: ArmModel) -> NodeConfig:
    """Validate parameter values (a mapping name -> value) against the URDF chain ``urdf``."""
    names = tuple(values['joint_names'])
    if names != urdf.joint_names:
        raise ConfigError(f'joint_names {list(names)} must be the joints from '
                          f'{urdf.base_frame} to {urdf.tip_frame}: {list(urdf.joint_names)}')
    model = urdf.with_limits(*_limits(values, urdf), *_acceleration_limits(values, urdf))
    stopping = model.velocity_limits / model.deceleration_limits       # s, from full speed
    slow = [name for name, seconds in zip(model.joint_names, stopping)
            if MAX_STOPPING < seconds < math.inf]
    if slow:
        raise ConfigError(f'{", ".join(slow)}: max_deceleration (or max_acceleration) must '
                          f'stop the joint from its max_velocity within {MAX_STOPPING:g} s')
    for spec in NODE_SPECS:
        _check_range(spec, values[spec.name])
    n = model.n

    gain = _floats(values, 'q_gain')
    if len(gain) not in (1, n):
        raise ConfigError(f'q_gain must have 1 or {n} values (one per joint), got {len(gain)}')
    initial = _floats(values, 'initial_positions')
    if len(initial) != n:
        raise ConfigError(f'initial_positions must have {n} values (one per joint of '
                          f'joint_names), got {len(initial)}')
    settings = SolverSettings(
        method=values['method'], q_gain=gain[0] if len(gain) == 1 else tuple(gain),
        learning_rate=values['learning_rate'],
        position_tolerance=values['position_tolerance'],
        orientation_tolerance=values['orientation_tolerance'],
        max_iterations=values['max_iterations'], enforce_limits=values['enforce_limits'],
        orientation_weight=values['orientation_weight'], period_stop=values['period_stop'])
    settings = replace(settings, **_posture(values, initial, model, settings.enforce_limits))
    fraction = values['cycle_budget_fraction']     # its range, rate and priority: checked above
    _check(fraction > 0, 'cycle_budget_fraction must be in (0, 1]', fraction)
    for name in ('path_default_period', 'service_time_budget'):
        _check(values[name] > 0, f'{name} must be a positive number of seconds', values[name])
    return NodeConfig(model, settings, float(values['control_rate']), initial, float(fraction),
                      float(values['path_default_period']), float(values['service_time_budget']),
                      int(values['thread_priority']), int(values['solver_workers']),
                      _feedback(values))


def _feedback(values) -> FeedbackConfig | None:
    """Return the feedback parameters, None while feedback is false."""
    try:
        interface = CommandInterface(values['command_interface'])
    except ValueError:
        raise ConfigError(f"command_interface must be one of {', '.join(CommandInterface)}, "
                          f"got {values['command_interface']!r}") from None
    for name in ('resync_tolerance', 'state_timeout'):
        _check(values[name] > 0, f'{name} must be positive', values[name])
    if not values['feedback']:
        return None
    return FeedbackConfig(interface, float(values['resync_tolerance']),
                          float(values['state_timeout']))


def outside_limits(model: ArmModel, q) -> str:
    """Describe the first joint of ``q`` outside the position limits of ``model``; '' if none."""
    outside = np.flatnonzero((q < model.lower) | (q > model.upper))
    if not len(outside):
        return ''
    i = outside[0]
    return (f'{model.joint_names[i]} = {q[i]:.6g} rad is outside [{model.lower[i]:.6g}, '
            f'{model.upper[i]:.6g}]')


def urdf_velocity_limit(urdf: ArmModel, i: int) -> float:
    """Return the URDF's velocity limit of joint ``i``; the largest float if it gives none."""
    limit = float(urdf.velocity_limits[i])
    return limit if math.isfinite(limit) and limit > 0 else sys.float_info.max


def _limits(values, urdf: ArmModel):
    """
    Joint limits: the URDF's, replaced where joint_limits.<joint>.has_*_limits is true.

    A configured limit may tighten the URDF's, never loosen it (every joint_limits value is
    checked, used or not, as rclpy checks its range); one within RANGE_TOLERANCE beyond the
    URDF's is the URDF's.
    """
    for spec in joint_specs(urdf):
        _check_range(spec, values[spec.name])
    lower, upper, velocity = urdf.lower.copy(), urdf.upper.copy(), urdf.velocity_limits.copy()
    for i, joint in enumerate(urdf.joint_names):
        prefix = f'joint_limits.{joint}.'
        if values[prefix + 'has_position_limits']:
            lower[i] = max(values[prefix + 'min_position'], urdf.lower[i])
            upper[i] = min(values[prefix + 'max_position'], urdf.upper[i])
            if not (math.isfinite(lower[i]) and math.isfinite(upper[i]) and lower[i] < upper[i]):
                raise ConfigError(f'{prefix}min_position ({lower[i]}) must be below '
                                  f'{prefix}max_position ({upper[i]}), both finite')
        if values[prefix + 'has_velocity_limits']:
            velocity[i] = min(values[prefix + 'max_velocity'], urdf_velocity_limit(urdf, i))
            _check(math.isfinite(velocity[i]) and velocity[i] > 0,
                   f'{prefix}max_velocity must be positive (rad/s)', velocity[i])
    return lower, upper, velocity


def _acceleration_limits(values, urdf: ArmModel):
    """Acceleration and deceleration limits (+inf: none); deceleration defaults to acceleration."""
    acceleration, deceleration = np.full(urdf.n, math.inf), np.full(urdf.n, math.inf)
    for i, joint in enumerate(urdf.joint_names):
        prefix = f'joint_limits.{joint}.'
        for kind, limits in (('acceleration', acceleration), ('deceleration', deceleration)):
            if values[f'{prefix}has_{kind}_limits']:
                limits[i] = values[f'{prefix}max_{kind}']
                _check(limits[i] >= MIN_ACCELERATION,
                       f'{prefix}max_{kind} must be at least {MIN_ACCELERATION:g} rad/s^2',
                       limits[i])
        if not values[prefix + 'has_deceleration_limits']:
            deceleration[i] = acceleration[i]
    return acceleration, deceleration


def _posture(values, initial: np.ndarray, model: ArmModel, enforce_limits: bool) -> dict:
    """Return the posture settings: the weight, and the rest (empty: the initial positions)."""
    weight = values['posture_weight']
    _check(0 <= weight <= 1, 'posture_weight must be in [0, 1]', weight)
    if not len(values['rest_positions']):       # initial_positions, checked by the tracker
        return {'posture_weight': float(weight), 'rest_positions': tuple(initial.tolist())}
    rest = _floats(values, 'rest_positions')
    if len(rest) != model.n:
        raise ConfigError(f'rest_positions must be unset or have {model.n} values (one per '
                          f'joint of joint_names), got {len(rest)}')
    outside = enforce_limits and outside_limits(model, rest)
    if outside:
        raise ConfigError(f'rest_positions: {outside}')
    return {'posture_weight': float(weight), 'rest_positions': tuple(rest.tolist())}


def range_error(spec: Spec, value) -> str:
    """Say why a value (or an element of a list) is outside ``spec.bounds``; '' if inside."""
    if spec.bounds is None or isinstance(value, (bool, str)):
        return ''
    low, high = spec.bounds
    tolerance = 0 if isinstance(low, int) else RANGE_TOLERANCE
    # Any sequence: rclpy gives a run-time array as an array.array.
    elements = ([value] if isinstance(value, numbers.Real) else
                value.tolist() if isinstance(value, np.ndarray) else list(value))
    for element in elements:
        if not low - tolerance * abs(low) <= element <= high + tolerance * abs(high):  # or NaN
            extra = f' ({spec.constraints})' if spec.constraints else ''
            shown = value if isinstance(value, numbers.Real) else elements
            return f'{spec.name} = {shown} is outside [{low:.10g}, {high:.10g}]{extra}'
    return ''


def _check_range(spec: Spec, value):
    message = range_error(spec, value)
    if message:
        raise ConfigError(message)


def unknown_parameters(given, urdf: ArmModel) -> str:
    """
    Name each parameter in ``given`` that this node does not have, with the closest one it has.

    '' if there are none. Unused keys of ros2_control's joint_limits.yaml are known (see
    UNUSED_JOINT_LIMIT_KEYS), under the URDF's joints only.
    """
    names = [spec.name for spec in
             ROBOT_SPECS + joint_specs(urdf) + NODE_SPECS]
    known = {*names, *ROS_PARAMETERS, *(f'joint_limits.{joint}.{key}' for joint in
                                        urdf.joint_names for key in UNUSED_JOINT_LIMIT_KEYS)}
    joints = [f'joint_limits.{joint}' for joint in urdf.joint_names]
    unknown: dict = {}       # name -> closest; an unknown joint once, not once per key
    for name in given:
        if name in known:
            continue
        entry = '.'.join(name.split('.')[:2])
        if name.startswith('joint_limits.') and entry not in joints:
            unknown[entry] = difflib.get_close_matches(entry, joints, 1, 0.0)[0]
        else:
            unknown[name] = difflib.get_close_matches(name, names, 1, 0.0)[0]
    return ', '.join(f'{name} (did you mean {unknown[name]}?)' for name in sorted(unknown))


def _floats(values, name) -> np.ndarray:
    """Return a list parameter as floats: finite, and within +-MAX_COORDINATE (rad, m)."""
    array = np.asarray(values[name], dtype=float)
    if array.ndim != 1 or not bounded(array, MAX_COORDINATE):
        raise ConfigError(f'{name} must be a list of finite numbers within '
                          f'+-{MAX_COORDINATE:g}, got {values[name]}')
    return array


def _check(condition, message, value):
    if not condition:
        raise ConfigError(f'{message}, got {value}')

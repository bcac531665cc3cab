# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Forward kinematics and Jacobians of a serial arm, from a URDF through Pinocchio.

Every quantity is in the base frame, in SI units and radians (REP 103); joints off the
base-to-tip chain are locked (:mod:`.chain`).
"""

from collections.abc import Mapping
from dataclasses import dataclass
import math
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray
import pinocchio as pin

from .chain import mimic_joints, PINOCCHIO_ERRORS, serial_chain
from .motion_limits import JointLimits
from .numerics import Array
from .target import as_floats
from ..exceptions import ConfigError, IKError, ModelError, RequestError

PACKAGE = 'pa10_active_set_ik'

PACKAGED_URDF_NAME = 'pa10.urdf'
DEFAULT_BASE_FRAME = 'base_link'
DEFAULT_TIP_FRAME = 'tool0'
_LOCAL_WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
# A target may be at most this many times the arm's reach from the base (target_bound).
TARGET_REACH_FACTOR = 10.0
MAX_TARGET_DISTANCE = 1e6      # m; target_bound of an arm whose reach is unbounded
# rad/s^2 (m/s^2); the smallest acceleration limit: braking distances stay finite floats.
MIN_ACCELERATION = 1e-6
MAX_LIMIT = 1e6         # the largest finite limit of any kind (rad, m, rad/s, rad/s^2)
# rad; an unbounded joint's seeds (solve's restarts) and default rest are within this of 0.
UNBOUNDED_HALF_RANGE = math.pi


def packaged_file(*parts: str) -> Path:
    """
    Return a file of the package's share/ (config/, urdf/), found without the ament index.

    The colcon install's copy when this module is installed, else the source tree's.
    """
    here = Path(__file__).resolve().parent
    # <prefix>/lib/python3.X/site-packages/pa10_active_set_ik/ik -> <prefix>/share/...
    if len(here.parents) > 4:
        installed = here.parents[4].joinpath('share', PACKAGE, *parts)
        if installed.is_file():
            return installed
    return here.parents[1].joinpath(*parts)


def packaged_urdf() -> Path:
    """Return the PA-10 URDF."""
    return packaged_file('urdf', PACKAGED_URDF_NAME)


@dataclass(frozen=True)
class FrameState:
    """
    The tip pose and 6-D Jacobian at one configuration, from a single Pinocchio pass.

    Attributes
    ----------
    position
        The tip position (3,), m.
    rotation
        The tip rotation (3, 3).
    jacobian
        (6, n): rows [linear; angular] velocity of the tip, both in base-frame axes.

    """

    position: Array
    rotation: Array
    jacobian: Array


class ArmModel:
    """
    Kinematics of the base-to-tip chain of a URDF, in the base frame.

    Usually made by :meth:`from_urdf` or :meth:`from_urdf_string`.

    Parameters
    ----------
    model
        The Pinocchio model of the whole URDF.
    base_frame, tip_frame
        The chain's ends, frames of the URDF.
    mimic
        Each mimic joint of the URDF and its leader (:func:`.chain.mimic_joints`), or None.

    Attributes
    ----------
    joint_names
        The chain's joints, base to tip; ``n`` is their number.
    lower, upper
        Position limits, rad (-inf and +inf for a continuous joint), from the URDF unless
        :meth:`with_limits` replaced them.
    velocity_limits
        rad/s, from the URDF unless replaced.
    acceleration_limits, deceleration_limits
        rad/s^2; +inf (none) unless :meth:`with_limits` gave them.
    finite_lower, finite_upper
        The limits with every infinite end replaced (:func:`finite_range`): where restart
        seeds are drawn and the default rest lies.
    reach
        An upper bound (m) on the tip's distance from the base over the joint limits: the
        chain's link lengths (joint origin to joint origin, then to the tip) and its
        prismatic joints' travel.
    target_bound
        How far (m) from the base a target may be: TARGET_REACH_FACTOR x ``reach``.

    Raises
    ------
    ModelError
        Frames that do not make a serial chain of 1-DoF joints (a Pinocchio error too).

    """

    def __init__(self, model: pin.Model, base_frame: str, tip_frame: str,
                 mimic: Mapping[str, str] | None = None):
        try:
            model, self._tip = serial_chain(model, base_frame, tip_frame, mimic or {})
        except IKError:
            raise
        except PINOCCHIO_ERRORS as error:
            raise ModelError(f'base_frame {base_frame!r}, tip_frame {tip_frame!r}: '
                             f'{_first_line(error)}') from error
        self._model = model
        self._use_data(model.createData())
        self.base_frame = base_frame
        self.tip_frame = tip_frame
        self.joint_names = tuple(model.names[1:])
        self.n = len(self.joint_names)       # joints in the chain
        try:
            self.lower, self.upper, self.velocity_limits = _position_velocity_limits(
                self.joint_names, model.lowerPositionLimit, model.upperPositionLimit,
                model.velocityLimit, ModelError)
        except ModelError as error:
            raise ModelError(f"the URDF's limits of the chain {base_frame!r} -> "
                             f'{tip_frame!r}: {error}') from None
        self.acceleration_limits = np.full(self.n, np.inf)
        self.deceleration_limits = np.full(self.n, np.inf)
        self._acceleration_limited = False
        self._links = _link_lengths(model, self._tip)
        self._position_limits_changed()

    @classmethod
    def from_urdf(cls, urdf_path: str | Path | None = None, base_frame: str = DEFAULT_BASE_FRAME,
                  tip_frame: str = DEFAULT_TIP_FRAME) -> 'ArmModel':
        """
        Load the chain of a URDF file.

        Parameters
        ----------
        urdf_path
            The URDF file; None: the packaged PA-10.
        base_frame, tip_frame
            The chain's ends.

        Returns
        -------
        ArmModel
            The chain's kinematics.

        Raises
        ------
        ModelError
            A file that cannot be read or parsed, or frames that make no supported chain.

        """
        path = Path(urdf_path) if urdf_path else packaged_urdf()
        if not path.is_file():
            raise ModelError(f'URDF file not found: {path}')
        try:
            text = path.read_text(encoding='utf-8')
        except (OSError, UnicodeDecodeError) as error:
            raise ModelError(f'cannot read URDF {path}: {error}') from error
        return cls._load(text, f'URDF {path}', base_frame, tip_frame)

    @classmethod
    def from_urdf_string(cls, urdf: str, base_frame: str = DEFAULT_BASE_FRAME,
                         tip_frame: str = DEFAULT_TIP_FRAME) -> 'ArmModel':
        """
        Load the chain of URDF XML text, e.g. ``robot_description``; as :meth:`from_urdf`.

        Parameters
        ----------
        urdf
            The URDF's XML.
        base_frame, tip_frame
            The chain's ends, as for :meth:`from_urdf`.

        Returns
        -------
        ArmModel
            The chain's model.

        Raises
        ------
        ModelError
            XML that does not parse, or frames that do not bound a supported chain.

        """
        return cls._load(urdf, 'the URDF text', base_frame, tip_frame)

    @classmethod
    def _load(cls, urdf: str, source: str, base_frame: str, tip_frame: str) -> 'ArmModel':
        """Build the model of URDF XML ``urdf``; every error a ModelError naming ``source``."""
        try:
            model = pin.buildModelFromXML(urdf)
        except PINOCCHIO_ERRORS as error:
            # urdfdom's own message names the XML error only on stderr; keep the first line.
            raise ModelError(f'cannot parse {source}: {_first_line(error)}') from error
        try:
            return cls(model, base_frame, tip_frame, mimic_joints(urdf))
        except ModelError as error:
            raise ModelError(f'{source}: {error}') from error

    def with_limits(self, lower: ArrayLike | None = None, upper: ArrayLike | None = None,
                    velocity_limits: ArrayLike | None = None,
                    acceleration_limits: ArrayLike | None = None,
                    deceleration_limits: ArrayLike | None = None) -> 'ArmModel':
        """
        Return a copy whose limits are replaced where given (each an array of n; inf: none).

        Parameters
        ----------
        lower, upper
            Position limits, rad (-inf, +inf: none).
        velocity_limits
            rad/s.
        acceleration_limits
            rad/s^2.
        deceleration_limits
            rad/s^2, how fast a joint may slow down; not given, they follow
            ``acceleration_limits`` when those are given (as in ros2_control), else stay.

        Returns
        -------
        ArmModel
            The copy, with Pinocchio data of its own.

        Raises
        ------
        ConfigError
            Wrong lengths, NaN, lower >= upper, a velocity limit <= 0, an acceleration or
            deceleration limit below MIN_ACCELERATION, or a finite limit beyond +-MAX_LIMIT.

        """
        new = object.__new__(ArmModel)
        new.__dict__.update(self.__dict__)
        new._use_data(self._model.createData())
        new.lower, new.upper, new.velocity_limits = _position_velocity_limits(
            self.joint_names, self.lower if lower is None else lower,
            self.upper if upper is None else upper,
            self.velocity_limits if velocity_limits is None else velocity_limits)
        new._position_limits_changed()
        if deceleration_limits is None and acceleration_limits is not None:
            deceleration_limits = acceleration_limits
        for name, given in (('acceleration_limits', acceleration_limits),
                            ('deceleration_limits', deceleration_limits)):
            limits = _limits(name, self.n, getattr(self, name) if given is None else given)
            if np.any(limits < MIN_ACCELERATION):
                raise ConfigError(f'{name} must be {self.n} values >= {MIN_ACCELERATION:g} '
                                  f'(inf: none), got {limits.tolist()}')
            setattr(new, name, limits)
        # Known once here: step_period asks every control period.
        new._acceleration_limited = bool(np.isfinite(new.acceleration_limits).any()
                                         or np.isfinite(new.deceleration_limits).any())
        return new

    @property
    def limits(self) -> JointLimits:
        """Return the position, velocity, acceleration and deceleration limits, per joint."""
        return JointLimits(self.lower, self.upper, self.velocity_limits,
                           self.acceleration_limits, self.deceleration_limits)

    @property
    def unbounded(self) -> NDArray[np.bool_]:
        """Return, per joint, whether it has no position limit on a side (a continuous joint)."""
        return ~(np.isfinite(self.lower) & np.isfinite(self.upper))

    def _position_limits_changed(self) -> None:
        """Derive what the position limits decide, once: every request reads it."""
        self.finite_lower, self.finite_upper = finite_range(self.lower, self.upper)
        travel = np.maximum(abs(self.lower), abs(self.upper))
        self.reach = float(self._links[0] + np.sum(travel[self._links[1]]))
        self.target_bound = min(TARGET_REACH_FACTOR * self.reach, MAX_TARGET_DISTANCE)

    @property
    def acceleration_limited(self) -> bool:
        """Return whether some joint has an acceleration or deceleration limit."""
        return self._acceleration_limited

    def within_limits(self, q: ArrayLike, tol: float = 0.0) -> bool:
        """
        Return whether every joint of ``q`` (n,) is inside [lower - tol, upper + tol].

        Raises
        ------
        RequestError
            ``q`` is not n finite values.

        """
        q = self._checked('q', q)
        return bool(np.all(q >= self.lower - tol) and np.all(q <= self.upper + tol))

    def frame_state(self, q: ArrayLike, validate: bool = True) -> FrameState:
        """
        Return the tip position, rotation and 6-D Jacobian from one Pinocchio pass.

        Parameters
        ----------
        q
            The configuration (n,).
        validate
            False skips the input checks, for loops whose iterates are finite by construction.

        Returns
        -------
        FrameState
            Copies, in the base frame.

        Raises
        ------
        RequestError
            ``q`` is not n finite values (with ``validate``).

        """
        configuration = self._checked('q', q) if validate else np.asarray(q)
        jacobian, position, rotation = self.tip_state(configuration)
        return FrameState(position.copy(), rotation.copy(), jacobian)

    def tip_state(self, q: Array) -> tuple[Array, Array, Array]:
        """
        Return (jacobian, position, rotation) at ``q``: :meth:`frame_state` for solver loops.

        No input checks and no copies, for iterates that are finite arrays of n values by
        construction. ``jacobian`` is a new array; ``position`` and ``rotation`` are views of
        Pinocchio's data, which the next call on this model overwrites: use them at once or
        copy them. Pinocchio's frame Jacobian pass also updates the tip placement, so one C++
        call gives all three (in the base frame: the chain's world).
        """
        jacobian = pin.computeFrameJacobian(self._model, self._data, q, self._tip,
                                            _LOCAL_WORLD_ALIGNED)
        if jacobian.ndim == 1:      # eigenpy hands a 6 x 1 matrix over as a vector
            jacobian = jacobian.reshape(6, 1)
        return jacobian, self._tip_position, self._tip_rotation

    def position(self, q: ArrayLike) -> Array:
        """Return the tip position at ``q`` (n,): (3,), m; RequestError for a bad ``q``."""
        return self._placement(q).translation.copy()

    def pose(self, q: ArrayLike) -> Array:
        """Return the tip pose at ``q`` (n,) as a 4x4 homogeneous transform (RequestError)."""
        return self._placement(q).homogeneous.copy()

    def position_jacobian(self, q: ArrayLike) -> Array:
        """Return the Jacobian (3, n) of the tip position at ``q`` (n,) (RequestError)."""
        return self.frame_state(q).jacobian[:3]

    def jacobian(self, q: ArrayLike) -> Array:
        """Return the Jacobian (6, n) at ``q``: rows [linear; angular], base-frame axes."""
        return self.frame_state(q).jacobian

    def _placement(self, q: ArrayLike) -> pin.SE3:
        pin.framesForwardKinematics(self._model, self._data, self._checked('q', q))
        return self._data.oMf[self._tip]

    def _use_data(self, data: pin.Data) -> None:
        """
        Compute in ``data`` from now on, and keep views of its tip placement for tip_state.

        Pinocchio returns the translation and rotation of ``data.oMf[tip]`` as numpy views of
        its storage (each access costs a Python-level call), which stays in place for the life
        of ``data``.
        """
        self._data = data
        tip = data.oMf[self._tip]
        self._tip_position, self._tip_rotation = tip.translation, tip.rotation

    def _checked(self, name: str, values: ArrayLike) -> Array:
        array = as_floats(name, values)
        if array.shape != (self.n,):
            raise RequestError(f'{name} must have {self.n} values (one per joint '
                               f'{list(self.joint_names)}), got shape {array.shape}')
        if not np.all(np.isfinite(array)):
            raise RequestError(f'{name} must be finite, got {array.tolist()}')
        return array


def finite_range(lower: Array, upper: Array) -> tuple[Array, Array]:
    """
    Return the joint ranges with each infinite end replaced, for seeds and the default rest.

    An unbounded joint (a continuous one) gets [-UNBOUNDED_HALF_RANGE, +UNBOUNDED_HALF_RANGE]
    about 0; a joint bounded on one side only, the range of that length ending at its limit.
    """
    span = 2.0 * UNBOUNDED_HALF_RANGE
    finite_lower = np.where(np.isfinite(lower), lower,
                            np.where(np.isfinite(upper), upper - span, -UNBOUNDED_HALF_RANGE))
    finite_upper = np.where(np.isfinite(upper), upper,
                            np.where(np.isfinite(lower), lower + span, UNBOUNDED_HALF_RANGE))
    return finite_lower, finite_upper


def _limits(name: str, n: int, values: ArrayLike, error: type[IKError] = ConfigError) -> Array:
    """
    Return a copy of ``values`` as n limits: infinite (none) or within +-MAX_LIMIT.

    A finite limit beyond MAX_LIMIT would overflow the products of a period (limit dt^2).
    """
    limits = np.array(values, dtype=float)
    if limits.shape != (n,) or np.any(np.isnan(limits)) or np.any(
            np.isfinite(limits) & (np.abs(limits) > MAX_LIMIT)):
        raise error(f'{name} must be {n} numbers, each infinite (none) or within '
                    f'+-{MAX_LIMIT:g}, got {limits.tolist()}')
    return limits


def _position_velocity_limits(names: tuple[str, ...], lower: ArrayLike, upper: ArrayLike,
                              velocity: ArrayLike, error: type[IKError] = ConfigError
                              ) -> tuple[Array, Array, Array]:
    """Return checked position and velocity limits: lower < upper, velocity > 0."""
    n = len(names)
    lower, upper, velocity = (_limits(name, n, values, error) for name, values in (
        ('lower', lower), ('upper', upper), ('velocity_limits', velocity)))
    if np.any(lower >= upper):
        bad = [names[i] for i in np.flatnonzero(lower >= upper)]
        raise error(f'lower limit must be below upper limit for joints {bad}')
    if np.any(velocity <= 0):
        bad = [names[i] for i in np.flatnonzero(velocity <= 0)]
        raise error(f'velocity limits must be positive for joints {bad}')
    return lower, upper, velocity


def _first_line(error: Exception) -> str:
    return str(error).splitlines()[0] if str(error) else type(error).__name__


def _link_lengths(model: pin.Model, tip: int) -> tuple[float, NDArray[np.bool_]]:
    """Return the chain's summed link lengths (m) and which of its joints are prismatic."""
    lengths = sum(float(np.linalg.norm(model.jointPlacements[j].translation))
                  for j in range(1, model.njoints))       # from the base frame, the world
    lengths += float(np.linalg.norm(model.frames[tip].placement.translation))
    # Of the 1-DoF joints, the prismatic ones: JointModelPX, PY, PZ, PrismaticUnaligned.
    prismatic = np.array([model.joints[j].shortname().startswith('JointModelP')
                          for j in range(1, model.njoints)])
    return lengths, prismatic


def pose_errors(model: ArmModel, q: ArrayLike, position: ArrayLike,
                rotation: ArrayLike | None = None) -> tuple[float, float]:
    """Return the position error (m) and orientation error (rad, 0 without ``rotation``) of q."""
    pose = model.pose(q)
    position_error = float(np.linalg.norm(pose[:3, 3] - np.asarray(position, dtype=float)))
    if rotation is None:
        return position_error, 0.0
    return position_error, float(np.linalg.norm(pin.log3(np.asarray(rotation).T @ pose[:3, :3])))

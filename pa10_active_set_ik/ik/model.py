# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Forward kinematics and Jacobians of a serial arm, from a URDF through Pinocchio.

``ArmModel`` is ROS-free: it imports numpy and Pinocchio only. Every quantity is
expressed in the base frame, in SI units and radians (REP 103). Joints of the URDF
that are not on the base-to-tip chain are locked at zero (Pinocchio's reduced
model), so any serial arm described in a larger URDF can be used.
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray
import pinocchio as pin

from ..exceptions import ConfigError, ModelError, RequestError

Array = NDArray[np.float64]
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

    ``jacobian`` rows are [linear; angular] velocity of the tip, both in base-frame axes.
    """

    position: Array
    rotation: Array
    jacobian: Array


class ArmModel:
    """
    Kinematics of the base-to-tip chain of a URDF, in the base frame.

    Attributes ``joint_names``, ``lower``, ``upper`` (rad) and ``velocity_limits``
    (rad/s) come from the URDF and can be overridden with :meth:`with_limits`, which also
    sets ``acceleration_limits`` and ``deceleration_limits`` (rad/s^2; +inf, none, unless
    given: a URDF has no acceleration limits).
    """

    def __init__(self, model: pin.Model, base_frame: str, tip_frame: str):
        for name in (base_frame, tip_frame):
            if not model.existFrame(name):
                raise ModelError(f'unknown frame {name!r}; the URDF has '
                                 f'{sorted(f.name for f in model.frames)}')
        base_joint = model.frames[model.getFrameId(base_frame)].parentJoint
        tip_joint = model.frames[model.getFrameId(tip_frame)].parentJoint
        chain = _joint_path(model, tip_joint)
        if base_joint not in (0, *chain):
            raise ModelError(f'base frame {base_frame!r} is not on the path from the root '
                             f'to tip frame {tip_frame!r}: not a serial chain')
        chain = chain[chain.index(base_joint) + 1:] if base_joint else chain
        if not chain:
            raise ModelError(f'no joint between {base_frame!r} and {tip_frame!r}')
        for j in chain:
            if model.nqs[j] != 1 or model.nvs[j] != 1:
                raise ModelError(f'joint {model.names[j]!r} has {model.nqs[j]} position '
                                 'coordinates; only 1-DoF joints (revolute, prismatic) are '
                                 'supported')
        locked = [j for j in range(1, model.njoints) if j not in chain]
        if locked:
            model = pin.buildReducedModel(model, locked, pin.neutral(model))
        self._model = model
        self._tip = model.getFrameId(tip_frame)
        self._base = model.getFrameId(base_frame)
        self._use_data(model.createData())
        self.base_frame = base_frame
        self.tip_frame = tip_frame
        self.joint_names = tuple(model.names[1:])
        self.n = len(self.joint_names)       # joints in the chain
        self.lower = np.array(model.lowerPositionLimit, dtype=float)
        self.upper = np.array(model.upperPositionLimit, dtype=float)
        self.velocity_limits = np.array(model.velocityLimit, dtype=float)
        self.acceleration_limits = np.full(self.n, np.inf)
        self.deceleration_limits = np.full(self.n, np.inf)
        self._acceleration_limited = False
        # The base frame is fixed once the chain is cut above it.
        pin.framesForwardKinematics(model, self._data, pin.neutral(model))
        world_base = self._data.oMf[self._base]
        self._base_inv = None if world_base.isIdentity() else world_base.inverse()
        self._links = _link_lengths(model, self._data, world_base, self._tip)

    @classmethod
    def from_urdf(cls, urdf_path: str | Path | None = None, base_frame: str = DEFAULT_BASE_FRAME,
                  tip_frame: str = DEFAULT_TIP_FRAME) -> 'ArmModel':
        """Load a URDF file; ``urdf_path=None`` loads the packaged PA-10."""
        path = Path(urdf_path) if urdf_path else packaged_urdf()
        if not path.is_file():
            raise ModelError(f'URDF file not found: {path}')
        try:
            model = pin.buildModelFromUrdf(str(path))
        except (RuntimeError, ValueError) as error:
            raise ModelError(f'cannot parse URDF {path}: {error}') from error
        return cls(model, base_frame, tip_frame)

    @classmethod
    def from_urdf_string(cls, urdf: str, base_frame: str = DEFAULT_BASE_FRAME,
                         tip_frame: str = DEFAULT_TIP_FRAME) -> 'ArmModel':
        """Load URDF XML text, e.g. the ``robot_description`` robot_state_publisher serves."""
        try:
            model = pin.buildModelFromXML(urdf)
        except (RuntimeError, ValueError) as error:
            # urdfdom's own message names the XML error only on stderr; keep the first line.
            raise ModelError(f'cannot parse the URDF text: {str(error).splitlines()[0]}') \
                from error
        return cls(model, base_frame, tip_frame)

    def with_limits(self, lower: ArrayLike | None = None, upper: ArrayLike | None = None,
                    velocity_limits: ArrayLike | None = None,
                    acceleration_limits: ArrayLike | None = None,
                    deceleration_limits: ArrayLike | None = None) -> 'ArmModel':
        """
        Return a copy whose limits are replaced where given (each array of length n).

        ``deceleration_limits`` bound how fast a joint may slow down; not given, they follow
        ``acceleration_limits`` when those are given (as in ros2_control), else stay. +inf is
        no acceleration (deceleration) limit. Raises ConfigError for wrong lengths, non-finite
        values (but those infinities), lower >= upper, a velocity limit <= 0 or an acceleration
        or deceleration limit below MIN_ACCELERATION.
        """
        new = object.__new__(ArmModel)
        new.__dict__.update(self.__dict__)
        new._use_data(self._model.createData())
        new.lower = self._checked('lower', self.lower if lower is None else lower, ConfigError)
        new.upper = self._checked('upper', self.upper if upper is None else upper, ConfigError)
        new.velocity_limits = self._checked(
            'velocity_limits', self.velocity_limits if velocity_limits is None
            else velocity_limits, ConfigError)
        if np.any(new.lower >= new.upper):
            bad = [self.joint_names[i] for i in np.flatnonzero(new.lower >= new.upper)]
            raise ConfigError(f'lower limit must be below upper limit for joints {bad}')
        if np.any(new.velocity_limits <= 0):
            raise ConfigError('velocity limits must be positive')
        if deceleration_limits is None and acceleration_limits is not None:
            deceleration_limits = acceleration_limits
        for name, given in (('acceleration_limits', acceleration_limits),
                            ('deceleration_limits', deceleration_limits)):
            limits = getattr(self, name) if given is None else np.asarray(given, dtype=float)
            if (limits.shape != (self.n,) or np.any(np.isnan(limits))
                    or np.any(limits < MIN_ACCELERATION)):
                raise ConfigError(f'{name} must be {self.n} values >= {MIN_ACCELERATION:g} '
                                  f'(inf: none), got {np.asarray(limits).tolist()}')
            setattr(new, name, limits.copy())
        # Known once here: step_period asks every control period.
        new._acceleration_limited = bool(np.isfinite(new.acceleration_limits).any()
                                         or np.isfinite(new.deceleration_limits).any())
        return new

    @property
    def reach(self) -> float:
        """
        Return an upper bound (m) on the tip's distance from the base over the joint limits.

        The sum of the chain's link lengths (joint origin to joint origin, then to the tip)
        and of its prismatic joints' travel.
        """
        travel = np.maximum(abs(self.lower), abs(self.upper))
        return float(self._links[0] + np.sum(travel[self._links[1]]))

    @property
    def target_bound(self) -> float:
        """Return how far (m) from the base a target may be: TARGET_REACH_FACTOR x reach."""
        return min(TARGET_REACH_FACTOR * self.reach, MAX_TARGET_DISTANCE)

    @property
    def acceleration_limited(self) -> bool:
        """Return whether some joint has an acceleration or deceleration limit."""
        return self._acceleration_limited

    def within_limits(self, q: ArrayLike, tol: float = 0.0) -> bool:
        """Return whether every joint of ``q`` is inside [lower - tol, upper + tol]."""
        q = self._checked('q', q)
        return bool(np.all(q >= self.lower - tol) and np.all(q <= self.upper + tol))

    def frame_state(self, q: ArrayLike, validate: bool = True) -> FrameState:
        """
        Return the tip position, rotation and 6-D Jacobian from one Pinocchio pass.

        ``validate=False`` skips the input checks (a few microseconds) for solver loops whose
        iterates are finite by construction.
        """
        configuration = self._checked('q', q) if validate else np.asarray(q)
        jacobian, position, rotation = self.tip_state(configuration)
        return FrameState(position.copy(), rotation.copy(), jacobian)

    def tip_state(self, q: Array) -> tuple[Array, Array, Array]:
        """
        Return (jacobian, position, rotation) at ``q``: :meth:`frame_state` for solver loops.

        No input checks and no copies, for iterates that are finite arrays of n values by
        construction. ``jacobian`` is a new array; ``position`` and ``rotation`` are, when the
        base frame is the model's root (the PA-10), views of Pinocchio's data, which the next
        call on this model overwrites: use them at once or copy them. Pinocchio's frame
        Jacobian pass also updates the tip placement, so one C++ call gives all three.
        """
        jacobian = pin.computeFrameJacobian(self._model, self._data, q, self._tip,
                                            _LOCAL_WORLD_ALIGNED)
        if self._base_inv is None:
            return jacobian, self._tip_position, self._tip_rotation
        tip = self._base_inv * self._data.oMf[self._tip]
        rot = self._base_inv.rotation
        jacobian = np.vstack((rot @ jacobian[:3], rot @ jacobian[3:]))
        return jacobian, tip.translation.copy(), tip.rotation.copy()

    def position(self, q: ArrayLike) -> Array:
        """Return the tip position, shape (3,), in metres."""
        return self._placement(q).translation.copy()

    def pose(self, q: ArrayLike) -> Array:
        """Return the tip pose as a 4x4 homogeneous transform."""
        return self._placement(q).homogeneous.copy()

    def position_jacobian(self, q: ArrayLike) -> Array:
        """Return the Jacobian (3, n) of the tip position."""
        return self.frame_state(q).jacobian[:3]

    def jacobian(self, q: ArrayLike) -> Array:
        """Return the Jacobian (6, n): rows [linear; angular], base-frame axes."""
        return self.frame_state(q).jacobian

    def _placement(self, q: ArrayLike) -> pin.SE3:
        pin.framesForwardKinematics(self._model, self._data, self._checked('q', q))
        tip = self._data.oMf[self._tip]
        return tip if self._base_inv is None else self._base_inv * tip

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

    def _checked(self, name: str, values: ArrayLike,
                 error: type[ValueError] = RequestError) -> Array:
        array = np.asarray(values, dtype=float)
        if array.shape != (self.n,):
            raise error(f'{name} must have {self.n} values (one per joint '
                        f'{list(self.joint_names)}), got shape {array.shape}')
        if not np.all(np.isfinite(array)):
            raise error(f'{name} must be finite, got {array.tolist()}')
        return array


def _joint_path(model: pin.Model, joint: int) -> list[int]:
    """Joint indices from the root (excluded) down to ``joint`` (included)."""
    path = []
    while joint:
        path.append(joint)
        joint = model.parents[joint]
    return path[::-1]


def _link_lengths(model: pin.Model, data: pin.Data, world_base: pin.SE3,
                  tip: int) -> tuple[float, NDArray[np.bool_]]:
    """Return the chain's summed link lengths (m) and which of its joints are prismatic."""
    lengths = float(np.linalg.norm(data.oMi[1].translation - world_base.translation))
    lengths += sum(float(np.linalg.norm(model.jointPlacements[j].translation))
                   for j in range(2, model.njoints))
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

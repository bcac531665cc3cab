# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Active-set inverse kinematics for the PA-10 (or any serial URDF arm) under joint limits.

The package has three layers:

* :mod:`pa10_active_set_ik.ik`, the math core (numpy and Pinocchio only), whose public API is
  exported here: a model, a solver with its settings, results and errors;
* :mod:`pa10_active_set_ik.ros`, the ROS 2 adapter: the ``ik_node`` executable over a
  ROS-free goal tracker and parameter checks;
* the paper's demo, in the sibling package ``pa10_active_set_ik_demo``.

Example::

    from pa10_active_set_ik import ActiveSetIK, ArmModel, SolverSettings

    ik = ActiveSetIK(ArmModel.from_urdf(), SolverSettings(method='coupled'))
    result = ik.solve([0.3, 0.2, 0.6], seed=[0, 0.5, 0, 1.2, 0, 0.5, 0])
"""

from .exceptions import ConfigError, IKError, ModelError, RequestError
from .ik.bounds import Case
from .ik.loop import PeriodBudget
from .ik.model import ArmModel, FrameState
from .ik.motion_limits import Leash
from .ik.results import IKResult, PeriodResult, Status, TrackResult
from .ik.rotations import quaternion_to_rotation, rotation_to_quaternion
from .ik.settings import Method, PeriodStop, SolverSettings
from .ik.solver import ActiveSetIK

__all__ = [
    'ActiveSetIK',
    'ArmModel',
    'Case',
    'ConfigError',
    'FrameState',
    'IKError',
    'IKResult',
    'Leash',
    'Method',
    'ModelError',
    'PeriodBudget',
    'PeriodResult',
    'PeriodStop',
    'RequestError',
    'SolverSettings',
    'Status',
    'TrackResult',
    'quaternion_to_rotation',
    'rotation_to_quaternion',
]

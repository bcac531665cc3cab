# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Six arms of ``example-robot-data`` (a test and benchmark dependency) and an oracle for them.

The wheel installs the Pinocchio team's URDFs under ``share/example-robot-data/robots/`` of its
prefix; a ROS installation has the same package in its ament index. Base and tip frames are
links: the arm's mounting link and its flange or hand, grippers and fingers left off the
chain (Panda's mimic finger, TALOS's gripper). Kinova's j2s6s200 has three continuous joints;
Z1's gripperStator is both a link and a fixed joint.
"""

from dataclasses import dataclass
from importlib import metadata
import math
from pathlib import Path

import numpy as np
from pa10_active_set_ik import ArmModel
import pinocchio as pin

PACKAGE = 'example-robot-data'


@dataclass(frozen=True)
class ExampleArm:
    """One arm: its URDF under robots/, the chain's frames and its joint count."""

    name: str
    urdf: str
    base_frame: str
    tip_frame: str
    joints: int

    @property
    def path(self) -> Path:
        """Return the URDF file."""
        return robots_directory() / self.urdf

    def model(self) -> ArmModel:
        """Load the arm as a user would."""
        return ArmModel.from_urdf(self.path, self.base_frame, self.tip_frame)


ARMS = (
    ExampleArm('panda', 'panda_description/urdf/panda.urdf', 'panda_link0', 'panda_hand_tcp', 7),
    ExampleArm('ur5', 'ur_description/urdf/ur5_robot.urdf', 'base_link', 'tool0', 6),
    ExampleArm('kinova', 'kinova_description/robots/kinova.urdf', 'j2s6s200_link_base',
               'j2s6s200_end_effector', 6),
    ExampleArm('xarm7', 'xarm_description/urdf/xarm7.urdf', 'link_base', 'link_eef', 7),
    ExampleArm('z1', 'z1_description/urdf/z1.urdf', 'link00', 'gripperStator', 6),
    ExampleArm('talos_left_arm', 'talos_data/robots/talos_left_arm.urdf', 'arm_left_1_link',
               'gripper_left_base_link', 6),
)


def robots_directory() -> Path:
    """Return example-robot-data's robots/ folder: the PyPI wheel's, else the ament index's."""
    try:
        distribution = metadata.distribution(PACKAGE)
    except metadata.PackageNotFoundError:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory(PACKAGE)) / 'robots'
    return Path(str(distribution.locate_file(f'cmeel.prefix/share/{PACKAGE}/robots')))


class Oracle:
    """
    Forward kinematics of the original URDF by Pinocchio's own model of all of it.

    Independent of the chain the library builds: every joint of the URDF is there, continuous
    ones with their (cos, sin) coordinates, off-chain joints at their neutral position, and the
    tip pose is taken relative to the base link in the world.
    """

    def __init__(self, arm: ExampleArm, joint_names):
        self.model = pin.buildModelFromUrdf(str(arm.path))
        self.data = self.model.createData()
        self.joints = [self.model.getJointId(name) for name in joint_names]
        self.base = self.model.getFrameId(arm.base_frame, pin.FrameType.BODY)
        self.tip = self.model.getFrameId(arm.tip_frame, pin.FrameType.BODY)

    def limits(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the URDF's lower, upper (+-inf: a continuous joint) and velocity limits."""
        lower, upper, velocity = [], [], []
        for j in self.joints:
            continuous = self.model.nqs[j] == 2
            q, v = self.model.idx_qs[j], self.model.idx_vs[j]
            lower.append(-math.inf if continuous else self.model.lowerPositionLimit[q])
            upper.append(math.inf if continuous else self.model.upperPositionLimit[q])
            velocity.append(self.model.velocityLimit[v])
        return np.array(lower), np.array(upper), np.array(velocity)

    def pose(self, q) -> np.ndarray:
        """Return the tip pose in the base link's frame (4x4) at chain angles ``q``."""
        configuration = pin.neutral(self.model)
        for j, angle in zip(self.joints, q):
            i = self.model.idx_qs[j]
            if self.model.nqs[j] == 2:
                configuration[i:i + 2] = math.cos(angle), math.sin(angle)
            else:
                configuration[i] = angle
        pin.framesForwardKinematics(self.model, self.data, configuration)
        return (self.data.oMf[self.base].inverse() * self.data.oMf[self.tip]).homogeneous


def rotation_angle(a, b) -> float:
    """Return the angle of the rotation from a to b, from its trace."""
    return float(np.arccos(np.clip((np.trace(a.T @ b) - 1.0) / 2.0, -1.0, 1.0)))

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
ik_node with other arms: Kinova j2s6s200 by robot_description_file, Panda by robot_description.

Given only the URDF, its frames, the joint names the URDF has and initial positions, the
installed ik_node starts, publishes those joints and drives the arm to a target; every
published JointState is checked against an independent Pinocchio model of the original URDF
(example_arms.Oracle). Kinova's joint 1 is continuous and is driven past pi, unwrapped.
"""

import math
import time

from example_arms import ARMS, Oracle, rotation_angle
from geometry_msgs.msg import PoseStamped
from node_harness import ik_client, IKNodeProcess, point, write_parameters
import numpy as np
from pa10_active_set_ik import rotation_to_quaternion
from pa10_active_set_ik_interfaces.msg import IKStatus
import pytest

ARM = {arm.name: arm for arm in ARMS}
TOLERANCE = 1e-3             # m, rad: the node's default position and orientation tolerances


def pose_message(pose, frame_id) -> PoseStamped:
    msg = PoseStamped()
    msg.header.frame_id = frame_id
    msg.pose.position = point(pose[:3, 3])
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = (float(v) for v in rotation_to_quaternion(pose[:3, :3]))
    return msg


# name, how the URDF is given, initial positions, goal (a pose goal for Kinova, weighted 1).
CASES = {
    'kinova': ('robot_description_file', [2.9, 2.5, 2.0, 0.5, 2.5, 0.3],
               [3.5, 2.7, 1.8, 0.7, 2.3, 0.6]),
    'panda': ('robot_description', [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8],
              [0.4, -0.1, 0.2, -1.7, 0.1, 1.6, 0.8]),
}


@pytest.mark.parametrize('name', list(CASES))
def test_ik_node_runs_another_arm_from_its_urdf(tmp_path, name):
    arm = ARM[name]
    source, initial, goal = CASES[name]
    joints = list(arm.model().joint_names)
    oracle = Oracle(arm, joints)
    lower, upper, velocity_limits = oracle.limits()
    urdf = str(arm.path) if source == 'robot_description_file' else arm.path.read_text()
    parameters = {source: urdf, 'base_frame': arm.base_frame, 'tip_frame': arm.tip_frame,
                  'joint_names': joints, 'initial_positions': initial,
                  'orientation_weight': 1.0 if name == 'kinova' else 0.0}
    process = IKNodeProcess(tmp_path / 'ik_node.log', '-r', f'__ns:=/{name}',
                            params_file=write_parameters(tmp_path / f'{name}.yaml', parameters))
    client = ik_client(process, name)
    try:
        first = client.joint_states.wait_for()
        assert list(first.name) == joints
        np.testing.assert_array_equal(first.position, initial)
        target = oracle.pose(goal)
        client.joint_states.clear()
        deadline = time.monotonic() + 30.0
        while True:               # streamed, as a best-effort target is
            if name == 'kinova':
                client.poses.publish(pose_message(target, arm.base_frame))
            else:
                client.points.publish(point(target[:3, 3]))
            status = client.status.wait_for()
            if status.converged and status.mode != IKStatus.MODE_IDLE:
                state = client.joint_states.wait_for()
                if not np.any(state.velocity):
                    break
            assert time.monotonic() < deadline, f'not reached:\n{process.output()}'
        states = client.joint_states.messages()
        for msg in states:
            position = np.array(msg.position)
            assert np.all(position >= lower) and np.all(position <= upper), position
            assert np.all(np.abs(msg.velocity) <= velocity_limits * (1 + 1e-9))
        reached = oracle.pose(state.position)
        assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) <= TOLERANCE
        if name == 'kinova':
            assert rotation_angle(reached[:3, :3], target[:3, :3]) <= TOLERANCE
            assert state.position[0] > math.pi       # past pi, not wrapped to -2.78
    finally:
        client.close()
        process.stop()

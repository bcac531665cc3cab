# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""ArmModel against an independent Denavit-Hartenberg oracle and finite differences."""

import math

import numpy as np
from pa10_active_set_ik import ArmModel, ConfigError
from pa10_active_set_ik.ik.model import packaged_urdf, pose_errors
import pinocchio as pin
import pytest

# Standard DH of the PA-10 (7C) written out by hand, independent of the URDF:
# T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i); a_i = 0 for every link.
DH_D = [0.317, 0.0, 0.45, 0.0, 0.48, 0.0, 0.07]
DH_ALPHA = [-math.pi / 2, math.pi / 2] * 3 + [0.0]
TABLE1_DEG = [177, 91, 174, 137, 255, 165, 360]
TABLE1_VEL = [1, 1, 2, 2, 2 * math.pi, 2 * math.pi, 2 * math.pi]


def dh_pose(q):
    pose = np.eye(4)
    for theta, d, alpha in zip(q, DH_D, DH_ALPHA):
        ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
        pose = pose @ np.array([[ct, -st * ca, st * sa, 0.0],
                                [st, ct * ca, -ct * sa, 0.0],
                                [0.0, sa, ca, d],
                                [0.0, 0.0, 0.0, 1.0]])
    return pose


@pytest.fixture(scope='module')
def arm():
    return ArmModel.from_urdf()


def random_configurations(arm, count, seed=7):
    rng = np.random.default_rng(seed)
    return rng.uniform(arm.lower, arm.upper, size=(count, arm.n))


def test_zero_pose_is_straight_up(arm):
    np.testing.assert_allclose(arm.position(np.zeros(7)), [0, 0, 1.317], atol=1e-12)
    np.testing.assert_allclose(arm.pose(np.zeros(7)), dh_pose(np.zeros(7)), atol=1e-9)


def test_forward_kinematics_matches_dh_oracle(arm):
    for q in random_configurations(arm, 100):
        np.testing.assert_allclose(arm.pose(q), dh_pose(q), atol=1e-9)
        np.testing.assert_allclose(arm.frame_state(q).position, dh_pose(q)[:3, 3], atol=1e-9)


def test_tip_state_is_frame_state_without_copies(arm):
    # The solver's loop reads the tip through views of Pinocchio's data: they must follow
    # every new configuration (a Pinocchio that returned copies would freeze them).
    for q in random_configurations(arm, 20, seed=5):
        state = arm.frame_state(q)
        jacobian, position, rotation = arm.tip_state(q)
        np.testing.assert_array_equal(jacobian, state.jacobian)
        np.testing.assert_array_equal(position, state.position)
        np.testing.assert_array_equal(rotation, state.rotation)
        np.testing.assert_allclose(position, dh_pose(q)[:3, 3], atol=1e-9)
    narrow = arm.with_limits(lower=arm.lower / 2)
    q, elsewhere = random_configurations(arm, 2, seed=6)
    expected = arm.position(q)
    arm.tip_state(elsewhere)           # a copy computes in its own data, read through its views
    np.testing.assert_array_equal(narrow.tip_state(q)[1], expected)
    forearm = ArmModel.from_urdf(base_frame='link4', tip_frame='tool0')
    q = np.array([0.3, -0.4, 0.5])
    np.testing.assert_allclose(forearm.tip_state(q)[1], forearm.pose(q)[:3, 3], atol=1e-15)


def test_limits_are_table_1(arm):
    assert arm.joint_names == tuple(f'joint{i}' for i in range(1, 8))
    np.testing.assert_allclose(arm.upper, np.radians(TABLE1_DEG), rtol=1e-9)
    np.testing.assert_allclose(arm.lower, -np.radians(TABLE1_DEG), rtol=1e-9)
    np.testing.assert_allclose(arm.velocity_limits, TABLE1_VEL, rtol=1e-9)


def test_jacobians_match_central_differences(arm):
    h = 1e-6
    for q in random_configurations(arm, 20, seed=3):
        jac = arm.jacobian(q)
        np.testing.assert_allclose(arm.position_jacobian(q), jac[:3])
        for i in range(arm.n):
            dq = np.zeros(arm.n)
            dq[i] = h
            plus, minus = arm.pose(q + dq), arm.pose(q - dq)
            np.testing.assert_allclose(jac[:3, i], (plus[:3, 3] - minus[:3, 3]) / (2 * h),
                                       atol=1e-7)
            # Angular velocity: vee of dR/dtheta R^T.
            omega = (plus[:3, :3] - minus[:3, :3]) / (2 * h) @ arm.pose(q)[:3, :3].T
            np.testing.assert_allclose(jac[3:, i], [omega[2, 1], omega[0, 2], omega[1, 0]],
                                       atol=1e-7)


@pytest.mark.parametrize('q, message', [
    (np.zeros(6), 'must have 7 values'),
    ([0, 0, float('nan'), 0, 0, 0, 0], 'finite'),
    ([0, 0, 0, float('inf'), 0, 0, 0], 'finite'),
])
def test_bad_configuration_is_rejected(arm, q, message):
    with pytest.raises(ValueError, match=message):
        arm.position(q)


def test_unknown_frame_and_missing_file_are_rejected():
    with pytest.raises(ValueError, match="unknown frame 'nowhere'"):
        ArmModel.from_urdf(tip_frame='nowhere')
    with pytest.raises(ValueError, match='URDF file not found'):
        ArmModel.from_urdf('/nonexistent/arm.urdf')


def test_urdf_text_loads_the_same_arm_as_the_file(arm):
    text = ArmModel.from_urdf_string(packaged_urdf().read_text())
    assert text.joint_names == arm.joint_names
    np.testing.assert_array_equal(text.lower, arm.lower)
    np.testing.assert_array_equal(text.velocity_limits, arm.velocity_limits)
    for q in np.random.default_rng(3).uniform(arm.lower, arm.upper, (20, 7)):
        np.testing.assert_array_equal(text.pose(q), arm.pose(q))
    with pytest.raises(ValueError, match='cannot parse the URDF text'):
        ArmModel.from_urdf_string('<robot name="broken"><link name="a"></robot>')


def test_base_frame_off_the_tip_chain_is_rejected(tmp_path):
    urdf = tmp_path / 'branch.urdf'
    urdf.write_text("""<robot name="branch">
      <link name="root"/><link name="a"/><link name="b"/>
      <joint name="ja" type="revolute"><parent link="root"/><child link="a"/>
        <axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1" effort="1"/></joint>
      <joint name="jb" type="revolute"><parent link="root"/><child link="b"/>
        <axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1" effort="1"/></joint>
    </robot>""")
    with pytest.raises(ValueError, match='not a serial chain'):
        ArmModel.from_urdf(urdf, base_frame='a', tip_frame='b')
    # The branch that is not on the chain is locked away.
    assert ArmModel.from_urdf(urdf, base_frame='root', tip_frame='b').joint_names == ('jb',)


def test_sub_chain_is_expressed_in_its_base_frame(arm):
    forearm = ArmModel.from_urdf(base_frame='link4', tip_frame='tool0')
    assert forearm.joint_names == ('joint5', 'joint6', 'joint7')
    q = np.array([0.3, -0.4, 0.5])
    # From link4 (the elbow's child, 0.45 m above the shoulder) the tip is 0.24+0.24+0.07 m up
    # while joint 6 is bent: compare with the full arm's relative transform.
    full_q = np.concatenate([np.zeros(4), q])
    link4 = ArmModel.from_urdf(tip_frame='link4').pose(np.zeros(4))
    expected = np.linalg.inv(link4) @ arm.pose(full_q)
    np.testing.assert_allclose(forearm.pose(q), expected, atol=1e-12)
    jac = forearm.jacobian(q)
    rotation = np.linalg.inv(link4)[:3, :3]
    np.testing.assert_allclose(jac[:3], rotation @ arm.jacobian(full_q)[:3, 4:], atol=1e-12)


def test_with_limits_overrides_and_validates(arm):
    narrow = arm.with_limits(lower=arm.lower / 2)
    np.testing.assert_allclose(narrow.lower, arm.lower / 2)
    np.testing.assert_allclose(arm.lower, -np.radians(TABLE1_DEG), rtol=1e-9)
    with pytest.raises(ValueError, match='lower limit must be below upper'):
        arm.with_limits(lower=arm.upper)
    with pytest.raises(ValueError, match='velocity limits must be positive'):
        arm.with_limits(velocity_limits=np.zeros(7))


def test_pose_errors_by_forward_kinematics(arm):
    q = np.array([0.1, 0.4, 0.0, 1.0, 0.0, 0.3, 0.2])
    pose = arm.pose(q)
    assert pose_errors(arm, q, pose[:3, 3]) == (0.0, 0.0)
    turned = pose[:3, :3] @ pin.exp3(np.array([0.0, 0.1, 0.0]))
    position_error, orientation_error = pose_errors(arm, q, pose[:3, 3] + [0, 0, 0.01],
                                                    turned)
    assert position_error == pytest.approx(0.01) and orientation_error == pytest.approx(0.1)


def test_acceleration_limits_default_to_none_and_deceleration_follows_acceleration():
    arm = ArmModel.from_urdf()
    assert np.all(np.isinf(arm.acceleration_limits)) and not arm.acceleration_limited
    limited = arm.with_limits(acceleration_limits=np.full(7, 4.0))
    assert limited.acceleration_limited
    assert np.array_equal(limited.deceleration_limits, np.full(7, 4.0))
    own = limited.with_limits(deceleration_limits=np.full(7, 8.0))
    assert np.array_equal(own.acceleration_limits, np.full(7, 4.0))
    assert np.array_equal(own.deceleration_limits, np.full(7, 8.0))
    for bad in (np.zeros(7), np.full(7, np.nan), np.ones(6)):
        with pytest.raises(ConfigError, match='acceleration_limits'):
            arm.with_limits(acceleration_limits=bad)


def test_the_reach_bounds_every_tip_distance_and_the_target_bound_is_ten_of_it():
    arm = ArmModel.from_urdf()
    rng = np.random.default_rng(3)
    q = arm.lower + rng.random((2000, arm.n)) * (arm.upper - arm.lower)
    farthest = max(np.linalg.norm(arm.position(each)) for each in q)
    # The links of the DH table add up to the reach (every a_i is 0): the arm stretched out.
    assert farthest <= arm.reach == pytest.approx(sum(DH_D), abs=1e-12)
    assert arm.target_bound == pytest.approx(10 * arm.reach)


@pytest.mark.parametrize('limits, message', [
    ({'lower': np.full(7, -2e6)}, 'each infinite'),
    ({'velocity_limits': np.full(7, 1e7)}, 'each infinite'),
    ({'acceleration_limits': np.full(7, 1e-7)}, '>= 1e-06'),
])
def test_limits_are_infinite_or_of_a_size_a_period_can_compute_with(limits, message):
    with pytest.raises(ConfigError, match=message):
        ArmModel.from_urdf().with_limits(**limits)

# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""Which URDF chains load: continuous joints unbounded, mimic and multi-DoF joints refused."""

import math

from hypothesis import given, settings, strategies as st
import numpy as np
from pa10_active_set_ik import ActiveSetIK, ArmModel, ConfigError, ModelError, PeriodBudget, \
    SolverSettings
from pa10_active_set_ik.ik.motion_limits import braking_reach
import pinocchio as pin
import pytest

# roll and twist are continuous (twist about an unaligned axis, without a <limit>), pitch is
# revolute; the fingers are off the chain to tool0, finger_joint2 mimics finger_joint.
SPINNER = """<?xml version="1.0" encoding="utf-8"?>
<robot name="spinner">
  <link name="base_link"/><link name="a"/><link name="b"/><link name="c"/><link name="tool0"/>
  <link name="finger"/><link name="finger2"/>
  <joint name="roll" type="continuous"><parent link="base_link"/><child link="a"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 0 1"/><limit velocity="2" effort="1"/></joint>
  <joint name="pitch" type="revolute"><parent link="a"/><child link="b"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" velocity="1" effort="1"/></joint>
  <joint name="twist" type="continuous"><parent link="b"/><child link="c"/>
    <origin xyz="0.25 0 0" rpy="0.3 0 0"/><axis xyz="0 0.6 0.8"/></joint>
  <joint name="tool0" type="fixed"><parent link="c"/><child link="tool0"/>
    <origin xyz="0.1 0.05 0"/></joint>
  <joint name="finger_joint" type="prismatic"><parent link="tool0"/><child link="finger"/>
    <axis xyz="0 1 0"/><limit lower="0" upper="0.04" velocity="0.2" effort="1"/></joint>
  <joint name="finger_joint2" type="prismatic"><parent link="tool0"/><child link="finger2"/>
    <axis xyz="0 -1 0"/><limit lower="0" upper="0.04" velocity="0.2" effort="1"/>
    <mimic joint="finger_joint"/></joint>
</robot>"""
ARM = ArmModel.from_urdf_string(SPINNER)
# A configuration per joint: continuous joints anywhere (several turns), pitch in its limits.
configurations = st.tuples(st.floats(-12, 12), st.floats(-2, 2), st.floats(-12, 12)).map(
    np.array)


def rotation(axis, angle):
    """Rotation about a unit axis (Rodrigues), written out: independent of Pinocchio."""
    x, y, z = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    k = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


def transform(rotation_matrix=np.eye(3), translation=(0, 0, 0)):
    t = np.eye(4)
    t[:3, :3], t[:3, 3] = rotation_matrix, translation
    return t


def spinner_pose(q):
    """Return the spinner's tool0 pose: the product of its URDF's transforms."""
    roll, pitch, twist = q
    rpy = rotation([1, 0, 0], 0.3)
    return (transform(translation=(0, 0, 0.2)) @ transform(rotation([0, 0, 1], roll))
            @ transform(translation=(0, 0, 0.3)) @ transform(rotation([0, 1, 0], pitch))
            @ transform(rpy, (0.25, 0, 0)) @ transform(rotation([0, 0.6, 0.8], twist))
            @ transform(translation=(0.1, 0.05, 0)))


def test_continuous_joints_are_one_coordinate_joints_without_position_limits():
    assert ARM.joint_names == ('roll', 'pitch', 'twist')       # the fingers are locked
    np.testing.assert_array_equal(ARM.lower, [-np.inf, -2, -np.inf])
    np.testing.assert_array_equal(ARM.upper, [np.inf, 2, np.inf])
    np.testing.assert_array_equal(ARM.velocity_limits, [2, 1, np.inf])    # twist: no <limit>
    np.testing.assert_array_equal(ARM.finite_lower, [-np.pi, -2, -np.pi])
    np.testing.assert_array_equal(ARM.finite_upper, [np.pi, 2, np.pi])
    assert ARM.within_limits([100.0, 0.0, -100.0])


@settings(max_examples=100, deadline=None)
@given(configurations)
def test_forward_kinematics_and_jacobian_at_any_angle(q):
    np.testing.assert_allclose(ARM.pose(q), spinner_pose(q), atol=1e-12)
    h = 1e-6
    for i in range(3):
        step = np.eye(3)[i] * h
        plus, minus = spinner_pose(q + step), spinner_pose(q - step)
        np.testing.assert_allclose(ARM.jacobian(q)[:3, i], (plus[:3, 3] - minus[:3, 3]) / (2 * h),
                                   atol=1e-8)


def test_an_angle_past_pi_goes_on_counting_radians():
    """Streaming a target round the roll axis: the roll angle runs on past pi, unwrapped."""
    limited = ARM.with_limits(acceleration_limits=np.full(3, 20.0))
    rolls = np.linspace(2.8, 4.0, 120)
    targets = np.array([ARM.position([roll, 0.8, 0.4]) for roll in rolls])
    dt = 0.01
    for arm in (ARM, limited):
        ik = ActiveSetIK(arm, SolverSettings(period_stop='continuous'))
        start = np.array([2.8, 0.8, 0.4])
        track = ik.track(targets, dt, start, budget=PeriodBudget(0.005))
        assert track.q[-1, 0] == pytest.approx(4.0, abs=1e-3)     # not 4.0 - 2 pi
        steps = np.diff(np.vstack((start, track.q)), axis=0)      # no jump of 2 pi either
        assert np.all(np.abs(steps) <= arm.velocity_limits * dt * (1 + 1e-9))
    solved = ActiveSetIK(ARM).solve(ARM.position([3.3, 0.8, 0.4]), [3.1, 0.8, 0.4])
    assert solved.converged and solved.q[0] > math.pi


def test_restarts_and_the_default_rest_stay_finite_on_unbounded_joints():
    unreachable = ActiveSetIK(ARM).solve([3.0, 0.0, 0.0], [0.0, 0.5, 0.0])
    assert unreachable.restarts > 0 and np.all(np.isfinite(unreachable.q))
    posture = ActiveSetIK(ARM, SolverSettings(posture_weight=0.5))
    result = posture.solve(ARM.position([0.5, 0.8, 0.4]), [0.4, 0.7, 0.3])
    assert result.converged and np.all(np.isfinite(result.q))
    assert braking_reach(math.inf, 1e-4) == math.inf


def test_limits_of_a_continuous_joint_can_be_set_and_nan_is_refused():
    bounded = ARM.with_limits(lower=[-1.0, -2.0, -3.0], upper=[1.0, 2.0, 3.0])
    np.testing.assert_array_equal(bounded.finite_lower, [-1.0, -2.0, -3.0])
    assert not bounded.within_limits([1.5, 0.0, 0.0])
    with pytest.raises(ConfigError, match='lower must be 3 numbers'):
        ARM.with_limits(lower=[np.nan, -2.0, -3.0])
    with pytest.raises(ConfigError, match='lower limit must be below upper'):
        ARM.with_limits(lower=[np.inf, -2.0, -3.0])


def test_a_mimic_joint_on_the_chain_is_refused_by_name():
    with pytest.raises(ModelError, match="joint 'finger_joint2' mimics 'finger_joint'"):
        ArmModel.from_urdf_string(SPINNER, tip_frame='finger2')
    assert ArmModel.from_urdf_string(SPINNER, tip_frame='finger').joint_names[-1] == \
        'finger_joint'


@pytest.mark.parametrize('kind, shortname, coordinates', [
    ('planar', 'JointModelPlanar', 4), ('floating', 'JointModelFreeFlyer', 7)])
def test_multi_dof_joints_are_refused_by_name_and_type(kind, shortname, coordinates):
    urdf = f"""<robot name="r"><link name="base_link"/><link name="tool0"/>
      <joint name="slide" type="{kind}"><parent link="base_link"/><child link="tool0"/>
        <axis xyz="0 0 1"/></joint></robot>"""
    with pytest.raises(ModelError, match=f"joint 'slide' is a {kind} joint \\({shortname}, "
                                         f'{coordinates} position coordinates\\)'):
        ArmModel.from_urdf_string(urdf)


def test_a_link_and_a_joint_of_the_same_name_mean_the_link():
    # tool0 is the fixed joint's name and its child link's: the link's BODY frame is meant.
    model = pin.buildModelFromXML(SPINNER)
    assert {model.frames[i].type for i in range(len(model.frames))
            if model.frames[i].name == 'tool0'} == {pin.FrameType.BODY, pin.FrameType.FIXED_JOINT}
    q = np.array([0.3, 0.5, -0.7])
    np.testing.assert_allclose(ARM.pose(q), spinner_pose(q), atol=1e-12)


def test_an_ambiguous_frame_name_is_explained():
    model = pin.buildModelFromXML(SPINNER)
    pitch = model.getJointId('pitch')
    model.addFrame(pin.Frame('pitch', pitch, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    with pytest.raises(ModelError, match="frame name 'pitch' is ambiguous: 2 frames have it "
                                         r'\(JOINT frame .* OP_FRAME frame .*\) and none is a '
                                         "link's BODY frame"):
        ArmModel(model, 'base_link', 'pitch')
    with pytest.raises(ModelError, match="unknown frame 'hand'"):
        ArmModel(model, 'base_link', 'hand')


def test_every_loading_error_is_a_model_error_naming_the_urdf(tmp_path):
    broken = tmp_path / 'broken.urdf'
    broken.write_text('<robot name="b"><link name="a"/><link name="b"/></robot>')  # 2 roots
    with pytest.raises(ModelError, match=f'cannot parse URDF {broken}: '):
        ArmModel.from_urdf(broken)
    spinner = tmp_path / 'spinner.urdf'
    spinner.write_text(SPINNER)
    with pytest.raises(ModelError, match=f"URDF {spinner}: unknown frame 'hand'"):
        ArmModel.from_urdf(spinner, tip_frame='hand')
    with pytest.raises(ModelError, match="the URDF text: joint 'finger_joint2' mimics"):
        ArmModel.from_urdf_string(SPINNER, tip_frame='finger2')


def test_restarts_and_the_posture_keep_an_unbounded_joint_on_its_turn():
    """Seeds a few turns out: restarts within a turn of them, the posture never unwinds."""
    turns = 4 * 2 * math.pi
    seed = np.array([turns + 0.4, 0.7, -turns + 0.3])
    unreachable = ActiveSetIK(ARM).solve([3.0, 0.0, 0.0], seed)
    assert unreachable.restarts > 0
    assert abs(unreachable.q[0] - seed[0]) <= math.pi + 1.0
    assert abs(unreachable.q[2] - seed[2]) <= math.pi + 1.0
    posture = ActiveSetIK(ARM, SolverSettings(posture_weight=0.5))
    result = posture.solve(ARM.position(seed + [0.1, 0.1, 0.1]), seed)
    assert result.converged and np.all(np.abs(result.q - seed) < math.pi)


ONE_JOINT = """<robot name="one"><link name="base_link"/><link name="arm"/><link name="tool0"/>
  <joint name="swing" type="revolute"><parent link="base_link"/><child link="arm"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2" velocity="1" effort="1"/></joint>
  <joint name="tool0" type="fixed"><parent link="arm"/><child link="tool0"/>
    <origin xyz="0.5 0 0"/></joint></robot>"""


@pytest.mark.parametrize('method', ['coupled', 'paper'])
def test_a_chain_of_one_joint_is_solved(method):
    """Pinocchio hands a one-joint chain's 6 x 1 Jacobian over as a vector; the model does not."""
    arm = ArmModel.from_urdf_string(ONE_JOINT)
    state = arm.frame_state(np.array([0.3]))
    assert state.jacobian.shape == (6, 1)
    # The tip on a circle of 0.5 m: d/dq of (0.5 cos q, 0.5 sin q, 0), and 1 about z.
    np.testing.assert_allclose(state.jacobian[:, 0], [-0.5 * math.sin(0.3),
                                                      0.5 * math.cos(0.3), 0, 0, 0, 1],
                               atol=1e-12)
    result = ActiveSetIK(arm, SolverSettings(method=method)).solve(
        [0.5 * math.cos(0.7), 0.5 * math.sin(0.7), 0.0], np.array([0.0]))
    assert result.converged and abs(result.q[0] - 0.7) < 1e-3

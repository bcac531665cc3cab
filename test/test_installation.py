# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The colcon install space holds what `ros2 run` and `ros2 launch` look up."""

import os
from pathlib import Path

from ament_index_python.packages import get_package_prefix, get_package_share_directory


def test_ros2_run_finds_ik_node():
    prefix = Path(get_package_prefix('pa10_active_set_ik'))
    executable = prefix / 'lib' / 'pa10_active_set_ik' / 'ik_node'
    assert executable.is_file()
    assert os.access(executable, os.X_OK)


def test_share_holds_config_urdf_launch_and_manifest():
    share = Path(get_package_share_directory('pa10_active_set_ik'))
    for name in ('package.xml', 'config/pa10.yaml', 'urdf/pa10.urdf', 'launch/ik.launch.py'):
        assert (share / name).is_file(), name


def test_installed_model_loads_the_installed_urdf():
    from pa10_active_set_ik.kinematics import packaged_urdf
    share = Path(get_package_share_directory('pa10_active_set_ik'))
    assert packaged_urdf() == share / 'urdf' / 'pa10.urdf'


def test_interface_types_import():
    from pa10_active_set_ik_interfaces.msg import IKStatus
    from pa10_active_set_ik_interfaces.srv import SolveIK
    request = SolveIK.Request()
    assert request.target.pose.orientation.w == 1.0
    assert SolveIK.Response().success is False
    assert IKStatus.MODE_PATH == 3


def test_status_case_constants_match_the_solver():
    from pa10_active_set_ik.active_set import Case
    from pa10_active_set_ik_interfaces.msg import IKStatus
    assert {case.name: int(case) for case in Case} == {
        name[len('CASE_'):]: getattr(IKStatus, name) for name in dir(IKStatus)
        if name.startswith('CASE_')}

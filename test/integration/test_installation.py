# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The colcon install space holds what `ros2 run` and `ros2 launch` look up."""

import os
from pathlib import Path
import subprocess
import sys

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


def test_installed_package_loads_the_installed_urdf_and_parameters():
    # A fresh interpreter on the install space alone: this test process imports the source tree.
    code = ('from pa10_active_set_ik.ros.files import packaged_parameters_file; '
            'from pa10_active_set_ik.ik.model import packaged_urdf; '
            'print(packaged_urdf()); print(packaged_parameters_file())')
    lines = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                           check=True, cwd='/').stdout.split()
    share = Path(get_package_share_directory('pa10_active_set_ik'))
    assert lines == [str(share / 'urdf' / 'pa10.urdf'), str(share / 'config' / 'pa10.yaml')]


def test_the_demo_is_a_package_of_its_own_and_the_node_does_not_need_matplotlib():
    prefix = Path(get_package_prefix('pa10_active_set_ik_demo'))
    assert os.access(prefix / 'lib' / 'pa10_active_set_ik_demo' / 'paper_demo', os.X_OK)
    manifest = (Path(get_package_share_directory('pa10_active_set_ik')) / 'package.xml')
    assert 'matplotlib' not in manifest.read_text()
    code = ('import sys, pa10_active_set_ik.ros.main; '
            "print(any(m.startswith('matplotlib') for m in sys.modules))")
    assert subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          check=True, cwd='/').stdout.strip() == 'False'


def test_interface_types_import():
    from pa10_active_set_ik_interfaces.msg import IKStatus
    from pa10_active_set_ik_interfaces.srv import SolveIK
    request = SolveIK.Request()
    assert request.target.pose.orientation.w == 1.0
    assert SolveIK.Response().success is False
    assert IKStatus.MODE_PATH == 3


def test_status_case_constants_match_the_solver():
    from pa10_active_set_ik import Case
    from pa10_active_set_ik_interfaces.msg import IKStatus
    assert {case.name: int(case) for case in Case} == {
        name[len('CASE_'):]: getattr(IKStatus, name) for name in dir(IKStatus)
        if name.startswith('CASE_')}

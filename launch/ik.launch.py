# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Start ik_node with the packaged PA-10 parameters and URDF.

ros2 launch pa10_active_set_ik ik.launch.py [namespace:=arm1] [params_file:=...]
"""

from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    share = Path(get_package_share_directory('pa10_active_set_ik'))
    return LaunchDescription([
        DeclareLaunchArgument('namespace', default_value='',
                              description='Namespace of the node and all its topics'),
        DeclareLaunchArgument('params_file', default_value=str(share / 'config' / 'pa10.yaml'),
                              description='YAML parameters of ik_node'),
        DeclareLaunchArgument('robot_description_file',
                              default_value=str(share / 'urdf' / 'pa10.urdf'),
                              description='URDF of the arm'),
        Node(
            package='pa10_active_set_ik',
            executable='ik_node',
            name='pa10_ik',
            namespace=LaunchConfiguration('namespace'),
            output='screen',
            parameters=[LaunchConfiguration('params_file'),
                        {'robot_description_file': LaunchConfiguration('robot_description_file')}],
        ),
    ])

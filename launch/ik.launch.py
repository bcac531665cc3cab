# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Start ik_node with the packaged PA-10 parameters and URDF, on a robot or on mock_arm.

ros2 launch pa10_active_set_ik ik.launch.py [namespace:=arm1] [params_file:=...]
    [use_mock_hardware:=true] [feedback:=true] [command_interface:=position]

use_mock_hardware:=true starts mock_arm beside it and closes the loop (feedback on);
feedback:=true alone is for a real robot, whose joint_states the node reads and whose
controller takes joint_command (remap both to the robot's topics).
"""

from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, OrSubstitution
from launch_ros.actions import Node


def generate_launch_description():
    share = Path(get_package_share_directory('pa10_active_set_ik'))
    mock = LaunchConfiguration('use_mock_hardware')
    interface = LaunchConfiguration('command_interface')
    namespace = LaunchConfiguration('namespace')
    return LaunchDescription([
        DeclareLaunchArgument('namespace', default_value='',
                              description='Namespace of the nodes and all their topics'),
        DeclareLaunchArgument('params_file', default_value=str(share / 'config' / 'pa10.yaml'),
                              description='YAML parameters of ik_node'),
        DeclareLaunchArgument('robot_description_file',
                              default_value=str(share / 'urdf' / 'pa10.urdf'),
                              description='URDF of the arm'),
        DeclareLaunchArgument('use_mock_hardware', default_value='false',
                              description='Start mock_arm and close the loop through it'),
        DeclareLaunchArgument('feedback', default_value='false',
                              description='Read joint_states, command joint_command'),
        DeclareLaunchArgument('command_interface', default_value='joint_state',
                              description='joint_state, position, velocity or trajectory'),
        Node(
            package='pa10_active_set_ik', executable='ik_node', name='pa10_ik',
            namespace=namespace, output='screen',
            parameters=[LaunchConfiguration('params_file'),
                        {'robot_description_file': LaunchConfiguration('robot_description_file'),
                         'feedback': OrSubstitution(mock, LaunchConfiguration('feedback')),
                         'command_interface': interface}],
        ),
        Node(
            package='pa10_active_set_ik', executable='mock_arm', name='mock_arm',
            namespace=namespace, output='screen', condition=IfCondition(mock),
            # The node's joint_names and initial_positions are the mock arm's.
            parameters=[{'node_parameters_file': LaunchConfiguration('params_file'),
                         'command_interface': interface}],
        ),
    ])

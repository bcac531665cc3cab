# Parameters of ik_node for the Mitsubishi PA-10 (7C): the paper's Table 1 and settings.
# Start with: ros2 run pa10_active_set_ik ik_node --ros-args --params-file <this file>
# Units: m, rad, rad/s, s, Hz (REP 103).
/**:
  ros__parameters:
    # Robot. An empty robot_description_file loads the packaged urdf/pa10.urdf.
    robot_description_file: ''
    base_frame: base_link
    tip_frame: tool0
    joint_names: [joint1, joint2, joint3, joint4, joint5, joint6, joint7]

    # Limits in the joint_limits.yaml shape of ros2_control and MoveIt; they override the URDF's.
    # Table 1: position +-177, +-91, +-174, +-137, +-255, +-165, +-360 deg; velocity 1, 1, 2, 2,
    # 2pi, 2pi, 2pi rad/s. Asymmetric limits are allowed.
    joint_limits:
      joint1: {has_position_limits: true, min_position: -3.0892327760, max_position: 3.0892327760,
               has_velocity_limits: true, max_velocity: 1.0000000000}
      joint2: {has_position_limits: true, min_position: -1.5882496193, max_position: 1.5882496193,
               has_velocity_limits: true, max_velocity: 1.0000000000}
      joint3: {has_position_limits: true, min_position: -3.0368728985, max_position: 3.0368728985,
               has_velocity_limits: true, max_velocity: 2.0000000000}
      joint4: {has_position_limits: true, min_position: -2.3911010752, max_position: 2.3911010752,
               has_velocity_limits: true, max_velocity: 2.0000000000}
      joint5: {has_position_limits: true, min_position: -4.4505895926, max_position: 4.4505895926,
               has_velocity_limits: true, max_velocity: 6.2831853072}
      joint6: {has_position_limits: true, min_position: -2.8797932658, max_position: 2.8797932658,
               has_velocity_limits: true, max_velocity: 6.2831853072}
      joint7: {has_position_limits: true, min_position: -6.2831853072, max_position: 6.2831853072,
               has_velocity_limits: true, max_velocity: 6.2831853072}

# Parameters of ik_node for the Mitsubishi PA-10 (7C): the paper's Table 1 and settings.
# Start with: ros2 run pa10_active_set_ik ik_node --ros-args --params-file <this file>
# Units: m, rad, rad/s, s, Hz (REP 103).
/**:
  ros__parameters:
    # Robot: robot_description (URDF XML) if set, else robot_description_file; both empty
    # loads the packaged urdf/pa10.urdf.
    robot_description: ''
    robot_description_file: ''
    base_frame: base_link
    tip_frame: tool0
    joint_names: [joint1, joint2, joint3, joint4, joint5, joint6, joint7]

    # Limits in the joint_limits.yaml shape of ros2_control and MoveIt; they override the URDF's.
    # Table 1: position +-177, +-91, +-174, +-137, +-255, +-165, +-360 deg; velocity 1, 1, 2, 2,
    # 2pi, 2pi, 2pi rad/s. Asymmetric limits are allowed.
    # Acceleration (rad/s^2; beyond the paper): no PA-10 data sheet we know gives them, so
    # they are an assumption: every joint reaches its Table 1 velocity limit in 0.25 s
    # (max_acceleration = max_velocity / 0.25 s: 4, 4, 8, 8, 8pi, 8pi, 8pi). Without
    # has_deceleration_limits/max_deceleration, slowing down uses max_acceleration too.
    joint_limits:
      joint1: {has_position_limits: true, min_position: -3.0892327760, max_position: 3.0892327760,
               has_velocity_limits: true, max_velocity: 1.0000000000,
               has_acceleration_limits: true, max_acceleration: 4.0000000000}
      joint2: {has_position_limits: true, min_position: -1.5882496193, max_position: 1.5882496193,
               has_velocity_limits: true, max_velocity: 1.0000000000,
               has_acceleration_limits: true, max_acceleration: 4.0000000000}
      joint3: {has_position_limits: true, min_position: -3.0368728985, max_position: 3.0368728985,
               has_velocity_limits: true, max_velocity: 2.0000000000,
               has_acceleration_limits: true, max_acceleration: 8.0000000000}
      joint4: {has_position_limits: true, min_position: -2.3911010752, max_position: 2.3911010752,
               has_velocity_limits: true, max_velocity: 2.0000000000,
               has_acceleration_limits: true, max_acceleration: 8.0000000000}
      joint5: {has_position_limits: true, min_position: -4.4505895926, max_position: 4.4505895926,
               has_velocity_limits: true, max_velocity: 6.2831853072,
               has_acceleration_limits: true, max_acceleration: 25.1327412287}
      joint6: {has_position_limits: true, min_position: -2.8797932658, max_position: 2.8797932658,
               has_velocity_limits: true, max_velocity: 6.2831853072,
               has_acceleration_limits: true, max_acceleration: 25.1327412287}
      joint7: {has_position_limits: true, min_position: -6.2831853072, max_position: 6.2831853072,
               has_velocity_limits: true, max_velocity: 6.2831853072,
               has_acceleration_limits: true, max_acceleration: 25.1327412287}

    # Solver (the paper's Section 5: q_i = 1, eta = 0.5, squared error 1e-6 = (1e-3 m)^2).
    # coupled measured best for solve_ik, streaming and paths (benchmarks/README.md); paper is
    # the paper's per-joint method (q_gain and learning_rate apply to it), which make demo runs.
    method: coupled                 # coupled or paper
    q_gain: [1.0]                   # one value for every joint, or one per joint
    learning_rate: 0.5
    position_tolerance: 0.001       # m
    orientation_tolerance: 0.001    # rad, used when orientation_weight > 0
    max_iterations: 1000            # per control period and per solve_ik call
    orientation_weight: 0.0         # m^2/rad^2; 0 = position only, the paper's cost
    enforce_limits: true            # false = the paper's unconstrained runs
    period_stop: continuous         # tolerance = the paper's rule (stand still within it)

    # Posture (beyond the paper): the joints a target leaves free move towards rest_positions
    # (rad, one per joint; not given = initial_positions) in the target's null space.
    posture_weight: 0.0             # 0 = off (the paper); 0.05-0.3 make repeated paths repeat

    # Loop.
    control_rate: 100.0             # Hz, up to 1000
    initial_positions: [0.0, 0.5, 0.0, 1.2, 0.0, 0.5, 0.0]   # rad
    cycle_budget_fraction: 0.5      # share of each control period the solver may use
    path_default_period: 0.01       # s between target_path poses whose stamps are all equal
    service_time_budget: 0.05       # s per solve_ik call whose timeout is zero
    thread_priority: 50             # SCHED_FIFO priority of the control loop; 0 = normal
    solver_workers: 1               # processes solving solve_ik calls (paths have one more)

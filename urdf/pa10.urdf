<?xml version="1.0"?>
<!-- Mitsubishi PA-10 (7C), 7 revolute joints, axes z y z y z y z in the zero pose (arm straight up).
     Shoulder (joint2) 0.317 m above the base, upper arm 0.45 m (joint2 to joint4), forearm 0.48 m
     (joint4 to joint6), wrist to tool flange 0.07 m: tool0 is at (0, 0, 1.317) m in the zero pose.
     Position limits (rad) and velocity limits (rad/s) are Table 1 of the paper. Masses and inertias
     are plausible uniform-cylinder values, not the manufacturer's data. -->
<robot name="pa10">
  <material name="grey"><color rgba="0.5 0.5 0.5 1"/></material>
  <material name="orange"><color rgba="0.95 0.55 0.1 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.0585" rpy="0 0 0"/>
      <mass value="9.78"/>
      <inertia ixx="0.030961" ixy="0" ixz="0" iyy="0.030961" iyz="0" izz="0.039609"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0585" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.117"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0585" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.117"/></geometry>
    </collision>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.117" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0892327760" upper="3.0892327760" velocity="1.0000000000" effort="232"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.1000" rpy="0 0 0"/>
      <mass value="8.41"/>
      <inertia ixx="0.041489" ixy="0" ixz="0" iyy="0.041489" iyz="0" izz="0.026912"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1000" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.2"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.1000" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.2"/></geometry>
    </collision>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5882496193" upper="1.5882496193" velocity="1.0000000000" effort="232"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0 0 0.1000" rpy="0 0 0"/>
      <mass value="3.51"/>
      <inertia ixx="0.016000" ixy="0" ixz="0" iyy="0.016000" iyz="0" izz="0.008600"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1000" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.2"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.1000" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.2"/></geometry>
    </collision>
  </link>

  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0368728985" upper="3.0368728985" velocity="2.0000000000" effort="100"/>
  </joint>

  <link name="link3">
    <inertial>
      <origin xyz="0 0 0.1250" rpy="0 0 0"/>
      <mass value="4.31"/>
      <inertia ixx="0.027000" ixy="0" ixz="0" iyy="0.027000" iyz="0" izz="0.009105"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1250" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.25"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.1250" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.25"/></geometry>
    </collision>
  </link>

  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0 0 0.25" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.3911010752" upper="2.3911010752" velocity="2.0000000000" effort="100"/>
  </joint>

  <link name="link4">
    <inertial>
      <origin xyz="0 0 0.1200" rpy="0 0 0"/>
      <mass value="3.45"/>
      <inertia ixx="0.019665" ixy="0" ixz="0" iyy="0.019665" iyz="0" izz="0.006210"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1200" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.24"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.1200" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.24"/></geometry>
    </collision>
  </link>

  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0 0.24" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.4505895926" upper="4.4505895926" velocity="6.2831853072" effort="15"/>
  </joint>

  <link name="link5">
    <inertial>
      <origin xyz="0 0 0.1200" rpy="0 0 0"/>
      <mass value="1.46"/>
      <inertia ixx="0.008112" ixy="0" ixz="0" iyy="0.008112" iyz="0" izz="0.002208"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1200" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.24"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.1200" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.24"/></geometry>
    </collision>
  </link>

  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 0.24" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.8797932658" upper="2.8797932658" velocity="6.2831853072" effort="15"/>
  </joint>

  <link name="link6">
    <inertial>
      <origin xyz="0 0 0.0175" rpy="0 0 0"/>
      <mass value="0.24"/>
      <inertia ixx="0.000175" ixy="0" ixz="0" iyy="0.000175" iyz="0" izz="0.000300"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0175" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.035"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0175" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.035"/></geometry>
    </collision>
  </link>

  <joint name="joint7" type="revolute">
    <parent link="link6"/>
    <child link="link7"/>
    <origin xyz="0 0 0.035" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853072" upper="6.2831853072" velocity="6.2831853072" effort="15"/>
  </joint>

  <link name="link7">
    <inertial>
      <origin xyz="0 0 0.0175" rpy="0 0 0"/>
      <mass value="0.24"/>
      <inertia ixx="0.000121" ixy="0" ixz="0" iyy="0.000121" iyz="0" izz="0.000192"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0175" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.035"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0175" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.035"/></geometry>
    </collision>
  </link>

  <joint name="tool0_joint" type="fixed">
    <parent link="link7"/>
    <child link="tool0"/>
    <origin xyz="0 0 0.035" rpy="0 0 0"/>
  </joint>
  <link name="tool0"/>
</robot>

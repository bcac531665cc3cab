<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pa10_active_set_ik_demo</name>
  <version>0.1.0</version>
  <description>
    The paper's Section 5 tasks (a straight line and a circle, unconstrained and constrained)
    run through pa10_active_set_ik's ik_node, with result tables, CSV series and figures.
  </description>
  <maintainer email="maintainers@pa10-active-set-ik.invalid">pa10_active_set_ik maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>pa10_active_set_ik</exec_depend>
  <exec_depend>pa10_active_set_ik_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

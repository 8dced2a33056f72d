<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>adaptive_smc</name>
  <version>0.1.0</version>
  <description>
    Neural-network adaptive sliding-mode control (ASMC) of a quadrotor flying near a wall:
    the controller (paper formulation, corrected, plus a cascaded variant), a headless 6-DOF
    simulator with ground/wall aerodynamics, the paper's experiment, ROS 2 nodes
    (plant, controller, recorder) and a MAVLink bridge for PX4 / ArduPilot.
  </description>
  <maintainer email="maintainers@adaptive-smc.invalid">adaptive_smc maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- ROS client library and message packages (all in common_interfaces / rcl_interfaces). -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <!-- Python libraries, by rosdep key (see docs/install.md for the key check). -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-pymavlink-pip</exec_depend>
  <exec_depend>python3-serial</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

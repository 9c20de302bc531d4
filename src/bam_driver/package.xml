<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>bam_driver</name>
  <version>0.1.0</version>
  <description>Hardware driver of the Brake Actuated Manipulator: DriverCore (watchdog, validation, velocity, tare, passivity guard), the CAN backend, the driver node; backends by name (bam_sim registers the simulated one).</description>
  <maintainer email="bam@example.org">bam maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>bam_msgs_py</exec_depend>
  <exec_depend>bam_control</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>python3-can</exec_depend>
  <exec_depend>canopen-pip</exec_depend>
  <!-- No rosdep key for python-can-remote (sim_firmware's loopback transport): pip, README "Lab PC (apt ROS 2 Jazzy)" -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

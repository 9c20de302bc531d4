<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>bam_experiments</name>
  <version>0.1.0</version>
  <description>Experiments on the simulated Brake Actuated Manipulator: the batch closed loop, the paper's protocols, metrics, bag analysis and reports, the `bam` command line.</description>
  <maintainer email="bam@example.org">bam maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>bam_msgs_py</exec_depend>
  <exec_depend>bam_control</exec_depend>
  <exec_depend>bam_driver</exec_depend>
  <exec_depend>bam_sim</exec_depend>
  <exec_depend>bam_session</exec_depend>
  <exec_depend>bam_virtual_env</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- No rosdep key for rosbags (bags): pip, README "Lab PC (apt ROS 2 Jazzy)" -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

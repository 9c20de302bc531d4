<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>bam_bringup</name>
  <version>0.1.0</version>
  <description>Bring-up of the bam stack: launch files (the node graph as separate processes or composed in one container), the container, the trajectory task node, the demo (`bam demo`) and the configuration reference.</description>
  <maintainer email="bam@example.org">bam maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ros2launch</exec_depend>
  <exec_depend>bam_msgs_py</exec_depend>
  <exec_depend>bam_control</exec_depend>
  <exec_depend>bam_driver</exec_depend>
  <exec_depend>bam_virtual_env</exec_depend>
  <exec_depend>bam_sim</exec_depend>
  <exec_depend>bam_session</exec_depend>
  <exec_depend>bam_experiments</exec_depend>
  <exec_depend>bam_description</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

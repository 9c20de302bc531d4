<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>bam_description</name>
  <version>0.1.0</version>
  <description>The BAM's robot description (no ROS): a URDF generated from the simulator's config/sim.yaml (joints yaw, pitch, linear; frames bam_base and bam_ft_sensor), the urdf script that prints it, and the RViz config rviz/bam.rviz.</description>
  <maintainer email="bam@example.org">bam maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>bam_msgs_py</exec_depend>
  <exec_depend>bam_sim</exec_depend>
  <exec_depend>ament_index_python</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

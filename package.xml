<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hop_ros</name>
  <version>0.1.0</version>
  <description>
    A vertically hopping point mass driven by an inverse Hill-type muscle (Haeufle, Grimmer and
    Seyfarth 2010): the nine muscle laws, the genetic algorithm, the apex return map, and ROS 2
    nodes (simulator, actuator, activation pattern, analysis, recorder, player).
  </description>
  <maintainer email="hop_ros@example.org">hop_ros developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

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
  <license file="LICENSE">Apache-2.0</license>

  <!-- Every ROS package hop_ros imports or names as a message type
       (tests/ros/test_packaging.py checks this list against the code). -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <!-- Python packages (rosdep keys). mcap-ros2-support is a pip key and brings mcap; the
       pinned versions, and foxglove-sdk (no rosdep key), are in requirements.txt. -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>mcap-ros2-support</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

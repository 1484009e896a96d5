<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>swarm_nf_ros</name>
  <version>0.1.0</version>
  <description>Neuro-fuzzy actor-critic swarm learning (Kuremoto et al.): a world node and
    independent agent nodes, each with its own fuzzy actor-critic learner.</description>
  <maintainer email="swarm-nf-ros@users.noreply.github.com">swarm_nf_ros developers</maintainer>
  <license>Apache-2.0</license>

  <!-- setup.py compiles two Cython modules against numpy's headers. -->
  <buildtool_depend>python3-setuptools</buildtool_depend>
  <build_depend version_gte="3.0">cython3</build_depend>
  <depend version_gte="2.0">python3-numpy</depend>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend version_gte="3.8">python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- pip keys (rosdep installs them with pip); mcap-ros2-support brings mcap. -->
  <exec_depend>mcap-ros2-support</exec_depend>
  <exec_depend version_gte="1.0">python3-gymnasium-pip</exec_depend>
  <!-- the live bridge (swarm-nf run with foxglove); foxglove-websocket needs 13 to 17. -->
  <exec_depend version_gte="13">python3-websockets</exec_depend>
  <!-- No rosdep key: zstandard, lz4 (Python), pettingzoo, foxglove-websocket. docs/ros.md
       ("colcon") gives the pip line. -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

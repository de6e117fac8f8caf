<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>crane_bringup</name>
  <version>0.1.0</version>
  <description>Launch files, configuration and the crane command (run the lab, scenarios, record, plot, report).</description>
  <maintainer email="crane-lab@example.org">Crane lab maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>crane_msgs</exec_depend>
  <exec_depend>crane_common</exec_depend>
  <exec_depend>crane_description</exec_depend>
  <exec_depend>crane_sim</exec_depend>
  <exec_depend>crane_estimation</exec_depend>
  <exec_depend>crane_control</exec_depend>
  <exec_depend>crane_winch</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- crane_bringup.testing is the workspace's pytest plugin (fixture ros_graph) -->
  <exec_depend>python3-pytest</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <!-- crane_bringup.testing.fuzzing reads message definitions -->
  <exec_depend>rosidl_parser</exec_depend>
  <!-- the launch files (ros2 launch); crane up does not need them -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

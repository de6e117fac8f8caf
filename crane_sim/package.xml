<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>crane_sim</name>
  <version>0.1.0</version>
  <description>The plant node: simulates crane, actuators, winch and load and emulates the lab I/O (raw ADC counts, stop sensors, winch feedback).</description>
  <maintainer email="crane-lab@example.org">Crane lab maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>crane_msgs</exec_depend>
  <exec_depend>crane_common</exec_depend>
  <exec_depend>crane_description</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <!-- Not declared, on purpose: the multi-node tests use the workspace's shared harness
       crane_bringup.testing (and some cross-check with a neighbour package's code), but
       crane_bringup depends on this package, and a test_depend back would be a cycle that
       colcon refuses.  The tests run in the whole workspace (scripts/test). -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>crane_common</name>
  <version>0.1.0</version>
  <description>Node plumbing every crane lab node package shares: validated parameters, QoS profiles, the run loop, diagnostics, CDR views, stamp ordering, Fast DDS settings (no physics).</description>
  <maintainer email="crane-lab@example.org">Crane lab maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <!-- Not declared, on purpose: the multi-node tests use the workspace's shared harness
       crane_bringup.testing, but crane_bringup depends on this package, and a test_depend
       back would be a cycle that colcon refuses.  The tests run in the whole workspace
       (scripts/test). -->
  <!-- test_cdr_views: the decoded message types, random messages -->
  <test_depend>crane_msgs</test_depend>
  <test_depend>sensor_msgs</test_depend>
  <test_depend>rosgraph_msgs</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

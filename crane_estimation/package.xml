<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>crane_estimation</name>
  <version>0.1.0</version>
  <description>Sensor driver (ADC counts to SI) and estimator (low-pass and Kalman filters with gyro-bias estimation) of the crane lab.</description>
  <maintainer email="crane-lab@example.org">Crane lab maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>crane_msgs</exec_depend>
  <exec_depend>crane_common</exec_depend>
  <exec_depend>crane_description</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- filterpy (the Kalman filter, eqs. 5.6-5.15) is pip-installed (requirements.txt); no
       rosdep key. -->

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-yaml</test_depend>
  <!-- the chain tests feed the estimator from the simulator's sensor emulation -->
  <test_depend>crane_sim</test_depend>
  <!-- Not declared, on purpose: the multi-node tests use the workspace's shared harness
       crane_bringup.testing (and some cross-check with a neighbour package's code), but
       crane_bringup depends on this package, and a test_depend back would be a cycle that
       colcon refuses.  The tests run in the whole workspace (scripts/test). -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

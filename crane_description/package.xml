<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>crane_description</name>
  <version>0.1.0</version>
  <description>Physical model of the knuckleboom crane lab: parameters (YAML, with sources), kinematics, crane dynamics D, C, G, tau_L, Q, winch reel and motor model, URDF.</description>
  <maintainer email="crane-lab@example.org">Crane lab maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>ament_index_python</exec_depend>

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <!-- regenerating _generated_dynamics.py (test_codegen) -->
  <test_depend>python3-sympy</test_depend>
  <!-- the reference matrix exponential of test_winch_model -->
  <test_depend>python3-scipy</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

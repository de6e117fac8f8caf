"""Every package.xml declares what its code imports (rosdep / a ROS install rely on it).

The imports of each ament_python package's installed code (its Python package and
scripts, not its tests) are collected with ``ast`` and mapped to ROS package or rosdep
keys; each one must be an ``exec_depend`` or ``depend`` of the package.  Test code is
checked for third-party modules only: the lower packages' multi-node tests use the
workspace harness ``crane_bringup.testing``, and declaring that would be a dependency
cycle (the note in those package.xml files).
"""

import ast
import os
import re
import xml.etree.ElementTree as ElementTree

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
PYTHON_PACKAGES = ('crane_common', 'crane_description', 'crane_sim', 'crane_estimation',
                   'crane_control', 'crane_winch', 'crane_bringup')
ROSDEP_KEYS = {'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml',
               'matplotlib': 'python3-matplotlib', 'sympy': 'python3-sympy',
               'pytest': 'python3-pytest'}
"""Third-party module -> rosdep key (filterpy and mcap have none: requirements.txt)."""
ROS_PACKAGES = {'rclpy', 'std_msgs', 'sensor_msgs', 'geometry_msgs', 'diagnostic_msgs',
                'rosgraph_msgs', 'builtin_interfaces', 'rcl_interfaces', 'action_msgs',
                'std_srvs', 'launch', 'launch_ros', 'ament_index_python', 'rosidl_parser',
                'rosidl_runtime_py', 'crane_msgs'} | set(PYTHON_PACKAGES)
DEVELOPER_ONLY = {('crane_description', 'python3-sympy')}
"""(package, key) used only by a developer tool inside the package (codegen, run by a
test), declared as test_depend."""


def declared(package):
    """Return {dependency name: set of tags} of ``package``'s package.xml."""
    tree = ElementTree.parse(os.path.join(ROOT, package, 'package.xml'))
    deps = {}
    for element in tree.getroot():
        if element.tag.endswith('depend'):
            deps.setdefault(element.text.strip(), set()).add(element.tag)
    return deps


def imports(package, tests):
    """Return the ROS package / rosdep keys imported by ``package``'s code or tests."""
    found = set()
    for root, _, files in os.walk(os.path.join(ROOT, package)):
        relative = os.path.relpath(root, os.path.join(ROOT, package))
        in_tests = relative.split(os.sep)[0] == 'test'
        if in_tests != tests or relative.split(os.sep)[0] in ('build', 'install', 'log'):
            continue
        for name in files:
            if not name.endswith('.py'):
                continue
            with open(os.path.join(root, name)) as stream:
                tree = ast.parse(stream.read())
            for node in ast.walk(tree):
                if isinstance(node, ast.Import):
                    modules = [alias.name for alias in node.names]
                elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                    modules = [node.module]
                else:
                    continue
                for module in modules:
                    top = module.split('.')[0]
                    if top in ROSDEP_KEYS:
                        found.add(ROSDEP_KEYS[top])
                    elif top in ROS_PACKAGES and not tests:
                        found.add(top)
    found.discard(package)
    return found


@pytest.mark.parametrize('package', PYTHON_PACKAGES)
def test_code_imports_are_declared(package):
    deps = declared(package)
    missing = sorted(key for key in imports(package, tests=False)
                     if not deps.get(key, set()) & {'exec_depend', 'depend'}
                     and (package, key) not in DEVELOPER_ONLY)
    assert not missing, '%s/package.xml lacks <exec_depend> for %s' % (package, missing)


@pytest.mark.parametrize('package', PYTHON_PACKAGES)
def test_test_imports_of_third_party_modules_are_declared(package):
    deps = declared(package)
    missing = sorted(key for key in imports(package, tests=True) if not deps.get(key))
    assert not missing, '%s/package.xml lacks <test_depend> for %s' % (package, missing)


def test_interface_package_declares_its_generators_and_action_msgs():
    deps = declared('crane_msgs')
    assert 'buildtool_depend' in deps['rosidl_default_generators']
    assert 'exec_depend' in deps['rosidl_default_runtime']
    assert 'depend' in deps['action_msgs']          # SoftLand.action
    with open(os.path.join(ROOT, 'crane_msgs', 'package.xml')) as stream:
        assert re.search(r'<member_of_group>rosidl_interface_packages</member_of_group>',
                         stream.read())

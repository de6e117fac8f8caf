"""Workspace-wide pytest configuration.

* Loads the shared multi-node test harness (``crane_bringup.testing``), which
  provides the ``ros_graph`` fixture.
* Imports every workspace package from install/ before collection.  Each ROS
  package directory has the name of its Python package (``crane_sim/crane_sim``),
  and pytest's ``importlib`` import mode would otherwise register the package
  *directory* ``crane_sim/`` as a namespace package ``crane_sim`` when it imports
  ``crane_sim/test/test_*.py``, hiding the real one.
"""

import importlib
import pathlib

for _package_dir in sorted(pathlib.Path(__file__).parent.glob('crane_*/package.xml')):
    importlib.import_module(_package_dir.parent.name)

pytest_plugins = ['crane_bringup.testing']

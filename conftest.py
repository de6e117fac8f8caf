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

import pytest

for _package_dir in sorted(pathlib.Path(__file__).parent.glob('crane_*/package.xml')):
    importlib.import_module(_package_dir.parent.name)

pytest_plugins = ['crane_bringup.testing']


def pytest_collection_modifyitems(config, items):
    """Keep the tests that share a module- or class-scoped fixture on one xdist worker.

    ``scripts/test`` runs with ``--dist loadgroup``: tests spread one by one over the
    workers, except those of one ``xdist_group``.  A test using a fixture of module or
    class scope (e.g. a lab_day run that several tests check) is put in its module's
    group, so that fixture runs once, not once per worker.  Without xdist the mark is
    inert.
    """
    for item in items:
        info = getattr(item, '_fixtureinfo', None)
        if info is None:
            continue
        scopes = {fixture_defs[-1].scope for fixture_defs in info.name2fixturedefs.values()
                  if fixture_defs}
        if scopes & {'module', 'class', 'package'}:
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split('::')[0]))

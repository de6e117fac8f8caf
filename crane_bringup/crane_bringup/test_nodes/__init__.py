"""Test nodes: node executables that only tests start (test support, not the lab graph).

Apart from :mod:`crane_bringup.testing` so that a test node's process imports none of the
harness (pytest and its plugins): the node carries only its own code, and its garbage
collections scan only its own heap.

* :mod:`crane_bringup.test_nodes.fault_relay`: the ``fault_relay`` node of the fault lab
  (:mod:`crane_bringup.testing.fault_lab`).
"""

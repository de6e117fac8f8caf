"""Launch the whole simulated crane lab (every node of config/nodes.yaml, with the plant).

ros2 launch crane_bringup sim.launch.py [preset:=lab|thesis] [lockstep:=true] [composed:=true]
    [load_mass:=KG] [namespace:=/crane]
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lab_launch_common import generate  # noqa: E402


def generate_launch_description():
    """Return the simulated lab."""
    return generate(simulation=True)

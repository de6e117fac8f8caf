"""Launch the crane lab on the real hardware: every node except the plant.

A hardware driver must serve the io/* topics (README: "Running on the lab hardware").
ros2 launch crane_bringup hardware.launch.py [preset:=lab|thesis] [composed:=true]
    [load_mass:=KG] [namespace:=/crane]
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lab_launch_common import generate  # noqa: E402


def generate_launch_description():
    """Return the lab without the plant."""
    return generate(simulation=False)

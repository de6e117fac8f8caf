"""``python -m crane_bringup.recording``: the same as ``crane record``."""

import sys

from crane_bringup.recording.cli import main

sys.exit(main())

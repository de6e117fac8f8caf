"""flake8 over this package (ament_flake8 configuration: max line length 99).

ament_flake8 runs in a subprocess: flake8 forks a process pool, and forking the test
process - which holds rclpy/DDS threads from earlier tests - crashed the workers
(segfault) and hung the suite.
"""

import pathlib
import subprocess
import sys

import pytest

PACKAGE_DIR = pathlib.Path(__file__).resolve().parents[1]


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    result = subprocess.run([sys.executable, '-m', 'ament_flake8.main', str(PACKAGE_DIR)],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, 'code style errors / warnings:\n' + result.stdout \
        + result.stderr

"""pep257 docstring conventions over this package (ament convention, D213 off)."""

import pathlib

from ament_pep257.main import main
import pytest

PACKAGE_DIR = pathlib.Path(__file__).resolve().parents[1]


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    # ament convention, but the summary may start on the first line (D213 off).
    rc = main(argv=['--add-ignore', 'D213', '--', str(PACKAGE_DIR)])
    assert rc == 0, 'Found code style errors / warnings'

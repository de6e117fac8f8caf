"""Custom parameter validators shared by the nodes' schemas (``crane_common::validators::*``).

Each is ``check(value, *args) -> reason or None`` (see :mod:`crane_common.parameter_schema`);
its ``describe(*args)`` is the text ``ros2 param describe`` and the README show.
"""

import os


def existing_file_or_empty(value):
    """Return why ``value`` is neither '' nor an existing file, or None."""
    if value and not os.path.isfile(value):
        return 'file %r does not exist' % (value,)
    return None


existing_file_or_empty.describe = lambda: "'' or an existing file"


def elements_gt(value, bound):
    """Return why not every element of ``value`` is > ``bound``, or None."""
    bad = [v for v in value if not v > bound]
    if bad:
        return 'every element must be > %g, got %r' % (bound, value)
    return None


elements_gt.describe = lambda bound: 'each > %g' % bound

"""Custom validators of the plant's parameter schema (``crane_sim::validators::*``)."""

from crane_sim.plant_io import parse_expected_readers


def expected_readers(value):
    """Return why ``lockstep_expected_readers`` entries are no ``topic:count`` list, or None."""
    try:
        parse_expected_readers(value)
    except ValueError as error:
        return str(error)
    return None


expected_readers.describe = lambda: "topic:count entries, [''] = none"

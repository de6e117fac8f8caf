"""Rules between parameters of the winch controller (the schema holds the rest)."""

from crane_winch.settings import check_settings


def winch_controller(params):
    """Refuse settings that are inconsistent together (:func:`settings.check_settings`)."""
    return check_settings(dict(params.items()))

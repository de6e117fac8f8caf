"""Rules between parameters of the winch controller (the schema holds the rest)."""

from crane_winch.settings import check_settings


def winch_controller(params):
    """Refuse settings that are inconsistent together (:func:`settings.check_settings`)."""
    return check_settings(params.as_dict() if hasattr(params, 'as_dict') else dict(params))

"""Rules between parameters of the crane_estimation nodes (the schemas hold the rest).

Each rule takes the proposed parameters (a mapping: the current values merged with the
request) and returns the reason to refuse them, or None.
"""


def sensor_driver(params):
    """Refuse a wiring that puts two sensor slots on one ADC channel."""
    from crane_estimation.sensor_driver import SLOTS
    used = {}
    for slot in SLOTS:
        channel = params['channels.' + slot]
        if not channel:
            continue
        if channel in used:
            return 'ADC channel %r is mapped to both %s and %s' % (channel, used[channel], slot)
        used[channel] = slot
    return None

"""The winch controller's modes and the command it sends (crane_msgs constants).

``MODE_*`` are the crane_msgs/WinchStatus modes of the controller (brake, manual,
soft landing); ``COMMAND_*`` the crane_msgs/WinchCommand modes of the motor controller
(brake, voltage, speed).  Signs: a positive voltage reels in (thesis eq. 3.42); a
positive speed pays out (``wire_speed = -dL/dt``).
"""

#: WinchStatus modes
MODE_BRAKE, MODE_MANUAL, MODE_SOFT_LANDING = 0, 1, 2
MODE_NAMES = {MODE_BRAKE: 'brake', MODE_MANUAL: 'manual', MODE_SOFT_LANDING: 'soft_landing'}
#: WinchCommand modes
COMMAND_BRAKE, COMMAND_VOLTAGE, COMMAND_SPEED = 0, 1, 2


class WinchCommandOut:
    """One io/winch_command: ``mode`` (COMMAND_*), ``voltage`` [V], ``speed`` [m/s, + pays out]."""

    __slots__ = ('mode', 'voltage', 'speed')

    def __init__(self, mode=COMMAND_BRAKE, voltage=0.0, speed=0.0):
        """Store the fields."""
        self.mode = mode
        self.voltage = voltage
        self.speed = speed

    def __repr__(self):
        """Return a readable form."""
        return 'WinchCommandOut(mode=%d, voltage=%.4g, speed=%.4g)' % (
            self.mode, self.voltage, self.speed)


BRAKE = WinchCommandOut(COMMAND_BRAKE, 0.0, 0.0)

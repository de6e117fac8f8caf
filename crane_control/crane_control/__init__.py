"""Backstepping position control and joystick teleop of the crane lab (thesis §4.1)."""

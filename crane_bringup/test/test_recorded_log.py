"""The scenario log read back from a recording (crane_bringup.recorded_log)."""

import math

from crane_bringup.recorded_log import _imu_rate
from crane_estimation.sensor_driver import IMU_PITCH_SIGN
from sensor_msgs.msg import Imu


def test_the_recorded_gyro_is_the_pitch_rate_as_in_process():
    """The in-process log holds the driver's pitch rate; the Imu carries it on -y."""
    pitch_rate = 0.1                       # rad/s, raising the arm
    msg = Imu()
    msg.angular_velocity.y = IMU_PITCH_SIGN * pitch_rate   # as sensor_driver_node writes it
    assert _imu_rate(msg) == pitch_rate
    msg.angular_velocity_covariance[0] = -1.0              # not available (REP-145)
    assert math.isnan(_imu_rate(msg))
    assert math.isnan(_imu_rate(None))

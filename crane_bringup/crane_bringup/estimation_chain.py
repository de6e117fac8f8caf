"""One ADC frame through the sensor_driver and estimator cores, as the two nodes compute it.

The in-process lab (:mod:`crane_bringup.inprocess`) and :mod:`crane_bringup.plot_filters`
wire :class:`crane_estimation.sensor_driver.SensorDriverCore` to
:class:`crane_estimation.estimator.EstimatorCore` here; over ROS the same values travel
as sensor_msgs/Imu (the sign convention of ``crane_estimation.sensor_driver`` is a
lossless x(-1) round trip), so both give the same numbers.

Units: SI, radians, seconds.
"""

from crane_estimation.sensor_driver import SensorDriverCore


def run_chain(decoder, estimator, t_s, channels, counts):
    """In-process: one ADC frame through SensorDriverCore and EstimatorCore.

    :param decoder: a SensorDriverCore.
    :param estimator: an EstimatorCore.
    :param t_s: sample time [s] (the frame's stamp).
    :param channels: ADC channel names; ``counts``: their SINT16 counts.
    :returns: (readings, EstimatorOutput).
    """
    readings, _ = decoder.process(channels, counts)
    lower = SensorDriverCore.arm_sample(readings, 'lower_arm')
    upper = SensorDriverCore.arm_sample(readings, 'upper_arm')
    base = readings.get('base_gyro')
    output = estimator.step(t_s, lower[0], lower[1], upper[0], upper[1],
                            base.value if base is not None else None)
    return readings, output

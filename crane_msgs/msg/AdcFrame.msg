# One sample of the lab PLC's analogue inputs (thesis §5.2.1).
# Published by the plant (or a hardware driver) on io/adc at the PLC cycle rate.
# The counts are signed 16-bit, full scale ±10 V: volts = 20/65535 * count (eq. 5.1).

# Sample time (the PLC cycle that read the channels); frame_id is unused.
std_msgs/Header header

# Channel names, one per entry of counts, e.g. "gyro_lower_arm", "accel_upper_arm".
# The sensor_driver maps names to sensors with its `channels.*` parameters.
string[] channels

# Raw SINT16 counts [-], one per channel; -32768 / 32767 are the ADC rails.
int16[] counts

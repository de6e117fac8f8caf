# The lab PLC's digital inputs: the stop sensors at each actuator end (thesis §5.1).
# Published on io/digital by the plant (or a hardware driver).

# Sample time; frame_id is unused.
std_msgs/Header header

# Input names, one per entry of state. Stop sensors are named
# "<joint>/lower_stop" and "<joint>/upper_stop", e.g. "lower_arm_joint/upper_stop":
# the sensor that switches as the joint approaches its lower / upper limit.
string[] channels

# true = the input is active (the stop sensor sees the actuator near its end).
bool[] state

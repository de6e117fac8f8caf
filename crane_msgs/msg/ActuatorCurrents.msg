# Current setpoints for the motor current controllers of the crane's actuators,
# on io/actuator_currents (position_controller -> plant / hardware driver).
# Force on the joint actuator = current * K_t / eta (thesis Table 4.2, App. A.2).

# Time the setpoints were computed; frame_id is unused.
std_msgs/Header header

# Joint names ("base_joint", "lower_arm_joint", "upper_arm_joint"), one per current.
string[] joints

# Motor current setpoints [A], limited to the motor controllers' range (±7 A).
# Positive current extends the linear actuator (lower/upper arm) or turns the
# base positively; see crane_description for the force direction on each joint.
float64[] current

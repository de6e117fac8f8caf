# Reference for the position controller, on position_controller/reference.
# Either a position alone (the controller shapes a ramp limited by its maximum joint
# speed/acceleration parameters) or position + velocity + acceleration samples of a
# stream, followed as given. Joints not named keep their current reference.
# A velocity alone (position and acceleration empty) is an open-loop rate command,
# only for a joint without feedback (not in joint_states: the base without its gyro);
# a position reference for such a joint is rejected (crane_control README).

# Control instant this sample is for: the controller applies it at the first
# joint_states sample stamped at or after it (a stamp more than 0.2 s ahead of the
# last sample, e.g. from another clock, is applied at once); frame_id is unused.
std_msgs/Header header

# Joint names ("base_joint", "lower_arm_joint", "upper_arm_joint").
string[] name

# Reference joint angle [rad] (thesis convention, theta3 relative to the lower arm).
float64[] position

# Reference joint rate [rad/s]; empty = position-only reference (shaped by the controller).
float64[] velocity

# Reference joint acceleration [rad/s^2]; empty = zero (or shaped) when velocity is given.
float64[] acceleration

# Status of the position controller (thesis §4.1), on position_controller/status.
# Arrays are per joint in the order of `joints`.

# Stamp of the joint_states sample this cycle answered (the command on
# io/actuator_currents carries the same stamp); frame_id is unused.
std_msgs/Header header

# Joint names ("base_joint", "lower_arm_joint", "upper_arm_joint").
string[] joints

# Joint reference actually used (after shaping and limit clamping) [rad], [rad/s].
float64[] reference
float64[] reference_velocity

# Backstepping errors: z1 = x1 - x1d [rad], z2 = x2 - alpha1 [rad/s] (eqs. 4.3, 4.6).
float64[] z1
float64[] z2

# Actuator force commanded (before the current limit) [N m for the base, N for the arms].
float64[] force

# Current setpoint sent on io/actuator_currents [A] (after the limit).
float64[] current

# true = the current setpoint of this joint is at its limit.
bool[] saturated

# Integral state xi (scalar, ERRATA 18) and the gravity estimate K_i * xi [m/s^2].
float64 xi
float64 gravity_estimate

# true = the controller outputs zero current (estop, stale or invalid joint_states).
bool holding

# Why the controller holds ("" when it does not), e.g. "estop", "joint_states stale".
string hold_reason

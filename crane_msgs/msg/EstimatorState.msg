# Internal state of the estimator (thesis §5.2.3-5.2.4), on estimator/state.
# One entry per estimated arm in every array, in the order of `joints`.

# Stamp of the imu sample this state was computed from (joint_states carries the
# same stamp); frame_id is unused.
std_msgs/Header header

# Joint names of the estimated arms, e.g. ["lower_arm_joint", "upper_arm_joint"].
string[] joints

# Absolute arm angle estimate [rad] (Kalman state theta; upper arm = theta2 + theta3).
float64[] angle

# Low-pass filtered, bias-corrected absolute arm rate [rad/s].
float64[] rate

# Gyro bias estimate b [rad/s] (gyro = rate + b, ERRATA 48).
float64[] gyro_bias

# Diagonal of the Kalman covariance P: angle variance [rad^2] and bias variance [(rad/s)^2].
float64[] angle_variance
float64[] bias_variance

# Innovation y - H x of the last update [rad]; 0 when the last step was predict-only.
float64[] innovation

# Accelerometer tilt angle asin(clip(a)) [rad] (eq. 5.2): the raw measurement.
float64[] accel_angle

# true = the arm's sensors delivered a valid sample within sensor_timeout.
bool[] sensor_ok

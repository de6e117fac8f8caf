# Command to the winch motor controller, on io/winch_command (winch_controller -> plant / driver).

uint8 MODE_BRAKE = 0    # brake engaged, motor off; voltage and speed ignored
uint8 MODE_VOLTAGE = 1  # brake released, motor voltage = voltage
uint8 MODE_SPEED = 2    # brake released, the motor controller's own speed loop tracks speed

# Time the command was computed; frame_id is unused.
std_msgs/Header header

# One of the MODE_* constants.
uint8 mode

# Motor voltage [V] for MODE_VOLTAGE, positive reels in; limited to ±24 V.
float64 voltage

# Wire speed setpoint [m/s] for MODE_SPEED, positive = paying out.
float64 speed

# Status of the winch controller, on winch/status.

uint8 MODE_BRAKE = 0          # brake engaged, motor off
uint8 MODE_MANUAL = 1         # following winch/speed_reference
uint8 MODE_SOFT_LANDING = 2   # executing a winch/soft_land goal

# Stamp of the io/winch sample this status answers (io/winch_command carries the
# same stamp); frame_id is unused.
std_msgs/Header header

# One of the MODE_* constants, and its name ("brake", "manual", "soft_landing").
uint8 mode
string mode_name

# Measured wire on reel [m] and wire speed [m/s, positive = paying out].
float64 wire_on_reel
float64 wire_speed

# Path and speed reference of the active mode [m], [m/s, positive = paying out];
# in manual mode the path reference is the measured wire on reel.
float64 path_reference
float64 speed_reference

# Errors measured - reference [m], [m/s].
float64 path_error
float64 speed_error

# Commanded motor voltage [V] (0 in brake mode).
float64 voltage

# true = brake commanded.
bool brake

# true = an estop is active.
bool estop

# Human-readable reason for the last mode change or a limit that is active.
string message

# Feedback of the winch motor controller and reel (thesis §3.2, §5.1.2), on io/winch.

# Sample time; frame_id is unused.
std_msgs/Header header

# Wire on the reel L [m] (thesis symbol L): 0 = empty reel, wire_length = full reel.
float64 wire_on_reel

# Wire speed [m/s], positive = paying out (load going down), i.e. -dL/dt.
float64 wire_speed

# Motor (armature) current [A], positive = torque that reels in.
float64 motor_current

# Motor voltage applied by the motor controller [V], positive reels in.
float64 motor_voltage

# Tension in the wire at the reel [N]; NaN when the hardware cannot measure it.
float64 wire_tension

# true = the wire is slack (the load rests on the ground and no longer pulls).
bool slack_wire

# true = the holding brake is engaged (reel locked).
bool brake_engaged

# Defaults of the `teleop` node (crane_control): joystick (sensor_msgs/Joy from the standard
# joy node, which must autorepeat, default 20 Hz) -> joint references, winch speed, estop,
# soft landing. Conventions of teleop_twist_joy: -1 disables a mapping. Indices fit a common
# gamepad (left stick: base / lower arm, right stick: winch / upper arm). See
# crane_control/README.md.
/**/teleop:
  ros__parameters:
    preset: lab                    # parameter preset for the joint limits [-]: lab | thesis (limits are equal in both, Table 4.3); read-only
    crane_parameters: ""           # crane-parameter YAML overriding the preset [path]; "" = the preset; read-only
    enable_button: 4               # deadman button index [-] (-1 = always enabled); teleop_twist_joy convention, LB on a gamepad
    estop_button: 0                # button toggling the latched estop [-] (-1 = none); design choice
    soft_land_button: 1            # button sending a SoftLand goal on winch/soft_land [-] (-1 = none); design choice
    cancel_button: 2               # button cancelling the active SoftLand goal [-] (-1 = none); design choice
    axis_joint:
      base: 0                      # Joy axis of the base (theta1) rate [-] (-1 = disabled); left stick horizontal
      lower: 1                     # Joy axis of the lower arm (theta2) rate [-]; left stick vertical
      upper: 4                     # Joy axis of the upper arm (theta3) rate [-]; right stick vertical
    axis_winch: 3                  # Joy axis of the winch wire speed [-] (-1 = disabled); right stick horizontal
    scale_joint:
      base: 0.13962634015954636    # base rate at full stick [rad/s]: 8 deg/s, the Fig. 4.2 ramp speed; negative inverts
      lower: 0.13962634015954636   # lower arm rate at full stick [rad/s]: 8 deg/s (Fig. 4.2)
      upper: 0.13962634015954636   # upper arm rate at full stick [rad/s]: 8 deg/s (Fig. 4.2)
    scale_winch: 0.1               # wire speed at full stick [m/s], positive = paying out: ERRATA 36 lab u_max
    deadzone: 0.0                  # stick values below this read 0 [-]; the joy node has its own deadzone
    frequency: 50.0                # rate of the reference stream while enabled [Hz]; design choice
    joy_timeout: 0.5               # no Joy for this long (node clock) -> hold + winch 0 [s]: 10 joy autorepeat periods; design choice
    max_joint_acceleration: 0.5    # slew limit of the integrated stick rates [rad/s^2]; = position_controller max_joint_acceleration
    limit_margin: 0.03490658503988659  # integrated references stay this far inside the Table 4.3 limits [rad]: 2 deg (position_controller clamps too)
    soft_land:
      distance: 1.0                # wire to pay out [m] (ends earlier at touchdown): covers the ~0.9 m from the A.2 pose to the ground; design choice
      max_speed: 0.0               # profile u_max [m/s]; 0 = the winch controller's parameter
      profile_a1: 0.0              # profile a1 [m] (Table 4.4); 0 = the winch controller's parameter
      profile_a2: 0.0              # profile a2 [m]; 0 = the winch controller's parameter
      profile_a3: 0.0              # profile a3 [m]; 0 = the winch controller's parameter

# Parameters of the `teleop` node (crane_control), in the format of generate_parameter_library:
# the one place each parameter is written (crane_common.parameter_schema).  The
# defaults are the lab preset, which the thesis preset keeps.  The README table is generated from this file
# (scripts/parameter_tables).
teleop:
  preset:
    type: string
    default_value: "lab"
    description: "crane model preset [-]: lab | thesis (ERRATA.md), the physical parameters of crane_description/config/crane.yaml"
    read_only: true
    validation:
      one_of<>: [["lab", "thesis"]]
  crane_parameters:
    type: string
    default_value: ""
    description: "crane-parameter YAML overriding the preset [path]; \"\" = the preset"
    read_only: true
    validation:
      "crane_common::validators::existing_file_or_empty": []
  enable_button:
    type: int
    default_value: 4
    description: "deadman button index [-] (-1 = always enabled); teleop_twist_joy convention, LB on a gamepad"
    validation:
      bounds<>: [-1, 127]
  estop_button:
    type: int
    default_value: 0
    description: "button toggling the latched estop [-] (-1 = none); design choice"
    validation:
      bounds<>: [-1, 127]
  soft_land_button:
    type: int
    default_value: 1
    description: "button sending a SoftLand goal on winch/soft_land [-] (-1 = none); design choice"
    validation:
      bounds<>: [-1, 127]
  cancel_button:
    type: int
    default_value: 2
    description: "button cancelling the active SoftLand goal [-] (-1 = none); design choice"
    validation:
      bounds<>: [-1, 127]
  axis_joint:
    base:
      type: int
      default_value: 0
      description: "Joy axis of the base (theta1) rate [-] (-1 = disabled); left stick horizontal"
      validation:
        bounds<>: [-1, 127]
    lower:
      type: int
      default_value: 1
      description: "Joy axis of the lower arm (theta2) rate [-]; left stick vertical"
      validation:
        bounds<>: [-1, 127]
    upper:
      type: int
      default_value: 4
      description: "Joy axis of the upper arm (theta3) rate [-]; right stick vertical"
      validation:
        bounds<>: [-1, 127]
  axis_winch:
    type: int
    default_value: 3
    description: "Joy axis of the winch wire speed [-] (-1 = disabled); right stick horizontal"
    validation:
      bounds<>: [-1, 127]
  scale_joint:
    base:
      type: double
      default_value: 0.13962634015954636
      description: "base rate at full stick [rad/s]: 8 deg/s, the Fig. 4.2 ramp speed; negative inverts"
      validation:
        bounds<>: [-1.0, 1.0]
    lower:
      type: double
      default_value: 0.13962634015954636
      description: "lower arm rate at full stick [rad/s]: 8 deg/s (Fig. 4.2)"
      validation:
        bounds<>: [-1.0, 1.0]
    upper:
      type: double
      default_value: 0.13962634015954636
      description: "upper arm rate at full stick [rad/s]: 8 deg/s (Fig. 4.2)"
      validation:
        bounds<>: [-1.0, 1.0]
  scale_winch:
    type: double
    default_value: 0.1
    description: "wire speed at full stick [m/s], positive = paying out: ERRATA 36 lab u_max"
    validation:
      bounds<>: [-1.0, 1.0]
  deadzone:
    type: double
    default_value: 0.0
    description: "stick values below this read 0 [-]; the joy node has its own deadzone"
    validation:
      bounds<>: [0.0, 0.99]
  frequency:
    type: double
    default_value: 50.0
    description: "rate of the reference stream while enabled [Hz]; design choice"
    validation:
      bounds<>: [1.0, 1000.0]
  joy_timeout:
    type: double
    default_value: 0.5
    description: "no Joy for this long (node clock) -> hold + winch 0 [s]: 10 joy autorepeat periods; design choice"
    validation:
      bounds<>: [0.001, 60.0]
  max_joint_acceleration:
    type: double
    default_value: 0.5
    description: "slew limit of the integrated stick rates [rad/s^2]; = position_controller max_joint_acceleration"
    validation:
      bounds<>: [0.001, 100.0]
  limit_margin:
    type: double
    default_value: 0.03490658503988659
    description: "integrated references stay this far inside the Table 4.3 limits [rad]: 2 deg (position_controller clamps too)"
    validation:
      bounds<>: [0.0, 0.5]
  soft_land:
    distance:
      type: double
      default_value: 1.0
      description: "wire to pay out [m] (ends earlier at touchdown): covers the ~0.9 m from the A.2 pose to the ground; design choice"
      validation:
        bounds<>: [0.001, 100.0]
    max_speed:
      type: double
      default_value: 0.0
      description: "profile u_max [m/s]; 0 = the winch controller's parameter"
      validation:
        bounds<>: [0.0, 10.0]
    profile_a1:
      type: double
      default_value: 0.0
      description: "profile a1 [m] (Table 4.4); 0 = the winch controller's parameter"
      validation:
        bounds<>: [0.0, 100.0]
    profile_a2:
      type: double
      default_value: 0.0
      description: "profile a2 [m]; 0 = the winch controller's parameter"
      validation:
        bounds<>: [0.0, 100.0]
    profile_a3:
      type: double
      default_value: 0.0
      description: "profile a3 [m]; 0 = the winch controller's parameter"
      validation:
        bounds<>: [0.0, 100.0]


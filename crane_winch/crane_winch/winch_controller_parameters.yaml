# Parameters of the `winch_controller` node (crane_winch), in the format of generate_parameter_library:
# the one place each parameter is written (crane_common.parameter_schema).  The
# defaults are the lab preset; winch_controller_thesis.yaml (next to this file) holds the
# thesis overrides.  The README table is generated from this file
# (scripts/parameter_tables).
winch_controller:
  preset:
    type: string
    default_value: "lab"
    description: "crane model preset [-]: lab | thesis (ERRATA.md), the physical parameters of crane_description/config/crane.yaml; the thesis settings of this node are winch_controller_thesis.yaml"
    read_only: true
    validation:
      one_of<>: [["lab", "thesis"]]
  crane_parameters:
    type: string
    default_value: ""
    description: "crane-parameter YAML overriding the preset [path]; \"\" = the preset (DESIGN.md)"
    read_only: true
    validation:
      "crane_common::validators::existing_file_or_empty": []
  load_mass:
    type: double
    default_value: 0.0
    description: "load mass the controller assumes [kg]: 0 = empty hook like the plant's default; thesis 16 kg (Table 3.1); launch load_mass:=KG / crane up --load KG sets all three"
    validation:
      bounds<>: [0.0, 200.0]
  manual:
    command_mode:
      type: string
      default_value: "voltage"
      description: "manual output [-]: voltage (SpeedLoop -> MODE_VOLTAGE) | speed (motor controller speed mode, MODE_SPEED)"
      validation:
        one_of<>: [["voltage", "speed"]]
    max_speed:
      type: double
      default_value: 0.15
      description: "largest |winch/speed_reference| followed, larger is clipped [m/s]; +-24 V caps the lab winch at ~0.164 m/s (ERRATA 28)"
      validation:
        bounds<>: [0.001, 10.0]
    reference_timeout:
      type: double
      default_value: 0.5
      description: "speed reference older than this -> stop + brake [s]; 0 = never; like diff_drive cmd_vel_timeout"
      validation:
        bounds<>: [0.0, 3600.0]
    kp:
      type: double
      default_value: 20.0
      description: "speed loop proportional gain [V/(m/s)]; tuned on the lab model (crane_winch speed_loop.py), thesis silent"
      validation:
        bounds<>: [0.0, 10000.0]
    ki:
      type: double
      default_value: 200.0
      description: "speed loop integral gain [V/m]; tuned on the lab model, thesis silent"
      validation:
        bounds<>: [0.0, 1000000.0]
    current_filter:
      type: double
      default_value: 0.01
      description: "speed loop current feed-forward filter time constant [s]; design choice"
      validation:
        bounds<>: [1.0e-05, 10.0]
  brake:
    engage_speed:
      type: double
      default_value: 0.005
      description: "when stopping, the brake engages once |wire speed| < this [m/s]; design choice"
      validation:
        bounds<>: [1.0e-05, 1.0]
    max_delay:
      type: double
      default_value: 0.3
      description: "longest deceleration before the brake engages anyway [s]; design choice (brief: brake within 0.5 s)"
      validation:
        bounds<>: [0.0, 10.0]
  stop_deceleration:
    type: double
    default_value: 0.5
    description: "deceleration of a canceled landing [m/s^2]; design choice (0.1 m/s stops in 0.2 s)"
    validation:
      bounds<>: [0.001, 100.0]
  feedback_timeout:
    type: double
    default_value: 0.1
    description: "io/winch older than this (node clock) -> brake, abort a landing [s]; design choice (10 PLC cycles)"
    validation:
      bounds<>: [0.001, 60.0]
  restart_tolerance:
    type: double
    default_value: 1.0
    description: "an io/winch stamp further back than this before the last one is a restart of the source: logged once, a landing aborted, brake, the new samples used; less far back: out of order, rejected and counted [s]; 100 PLC cycles, design choice (crane_common/stamps.py)"
    validation:
      bounds<>: [0.0, 3600.0]
  watchdog_frequency:
    type: double
    default_value: 20.0
    description: "stale-feedback watchdog rate [Hz] (CONTRIBUTING.md: slow timer); design choice"
    validation:
      bounds<>: [0.1, 1000.0]
  control_period:
    type: double
    default_value: 0.01
    description: "nominal io/winch period [s]: the lab PLC's 10 ms cycle (Sec. 6.1); used when stamps give none"
    validation:
      bounds<>: [1.0e-05, 1.0]
  feedback_period:
    type: double
    default_value: 0.05
    description: "soft_land action feedback period [s] (20 Hz, brief: >= 10 Hz)"
    validation:
      bounds<>: [0.001, 0.1]
  limits:
    safety_wraps:
      type: double
      default_value: 3.0
      description: "wraps that always stay on the drum: bottom limit [wraps]; brief / crane.yaml winch.safety_wraps"
      validation:
        bounds<>: [0.0, 1000.0]
    top_hanging_length:
      type: double
      default_value: 0.2
      description: "top limit: wire always hanging below the tip, wire_length - L_max [m]; design choice"
      validation:
        bounds<>: [0.0, 1000.0]
    slowdown_gain:
      type: double
      default_value: 2.0
      description: "manual speed limit near a wire limit per metre to the limit [1/s]; design choice (5 cm at 0.1 m/s)"
      validation:
        bounds<>: [0.01, 1000.0]
  voltage_limit:
    type: double
    default_value: 24.0
    description: "motor voltage limit of both laws [V]: Sec. 4.2.5 \"a limit of +-24V\" (max 24)"
    validation:
      bounds<>: [0.1, 24.0]
  soft_landing_law:
    type: string
    default_value: "derived"
    description: "backstepping law [-]: derived (correct, ERRATA 41 lab) | thesis (App. A.3 code)"
    validation:
      one_of<>: [["derived", "thesis"]]
  soft_landing:
    current_loop:
      type: string
      default_value: "zoh"
      description: "step 3 of the law [-]: zoh (sampled exact current step, works at 10 ms) | continuous (eq. 4.36 verbatim)"
      validation:
        one_of<>: [["zoh", "continuous"]]
  gains:
    p1:
      type: double
      default_value: 0.01
      description: "Lyapunov weight p1 [-]: Table 4.5 / A.4"
      validation:
        bounds<>: [1.0e-12, 1000000000000.0]
    p2:
      type: double
      default_value: 0.1
      description: "Lyapunov weight p2 [-]: Table 4.5 / A.4"
      validation:
        bounds<>: [1.0e-12, 1000000000000.0]
    p3:
      type: double
      default_value: 0.0001
      description: "Lyapunov weight p3 [-]: Table 4.5 / A.4"
      validation:
        bounds<>: [1.0e-12, 1000000000000.0]
    a1:
      type: double
      default_value: -50.0
      description: "backstepping gain a1 = -q1/(2 p1) [1/s]: Table 4.5, lyap (ERRATA 20)"
      validation:
        bounds<>: [-1000000000.0, -1.0e-12]
    a2:
      type: double
      default_value: -5.0
      description: "backstepping gain a2 = -q2/(2 p2) [1/s]: Table 4.5"
      validation:
        bounds<>: [-1000000000.0, -1.0e-12]
    a3:
      type: double
      default_value: -5000.0
      description: "backstepping gain a3 = -q3/(2 p3) [1/s]: Table 4.5"
      validation:
        bounds<>: [-1000000000.0, -1.0e-12]
  profile:
    max_speed:
      type: double
      default_value: 0.1
      description: "u_max of the speed profile [m/s]: Table 4.4 (ERRATA 36: 0.5 infeasible within +-24 V)"
      validation:
        bounds<>: [0.0001, 10.0]
    a1:
      type: double
      default_value: 0.01
      description: "arctan shape a1 [m]: Table 4.4 (ERRATA 37: not the gain a1)"
      validation:
        bounds<>: [-100.0, 100.0]
    a2:
      type: double
      default_value: 0.01
      description: "arctan shape a2 [m]: Table 4.4"
      validation:
        bounds<>: [1.0e-06, 100.0]
    a3:
      type: double
      default_value: 0.2
      description: "arctan shape a3 [m]: Table 4.4 (A.4 never sets it, ERRATA 37)"
      validation:
        bounds<>: [-100.0, 100.0]
    f:
      type: double
      default_value: 0.8
      description: "branch-switch fraction f [-]: eq. 4.22 / A.5 (4/5); thesis ends only"
      validation:
        bounds<>: [1.0e-06, 0.999999]
    touchdown_speed:
      type: double
      default_value: 0.01
      description: "end speed of the profile [m/s]: lab ends (ERRATA 39, 44), design choice (brief: <= 0.02)"
      validation:
        bounds<>: [1.0e-05, 10.0]
    ends:
      type: string
      default_value: "lab"
      description: "profile ends [-]: lab (from the current speed to touchdown_speed) | thesis (A.5), ERRATA 39/44"
      validation:
        one_of<>: [["lab", "thesis"]]
    thesis_derivatives:
      type: bool
      default_value: false
      description: "use A.5's profile derivative formulas [bool]: ERRATA 38 (lab: exact)"
  touchdown:
    detector:
      type: bool
      default_value: true
      description: "tension-based touchdown detector of the soft-landing core [bool]; design choice"
    use_slack_flag:
      type: bool
      default_value: true
      description: "io/winch slack_wire rising during a landing = touchdown [bool]"
    fraction:
      type: double
      default_value: 0.5
      description: "touchdown when the tension estimate < fraction m g [-]; design choice"
      validation:
        bounds<>: [1.0e-06, 0.999999]
    arm_fraction:
      type: double
      default_value: 0.7
      description: "the detector arms once the estimate > fraction m g [-]; design choice"
      validation:
        bounds<>: [1.0e-06, 1.0]
    confirm_time:
      type: double
      default_value: 0.02
      description: "time below the threshold before touchdown is declared [s]; design choice"
      validation:
        bounds<>: [0.0, 10.0]
    filter_time:
      type: double
      default_value: 0.005
      description: "tension estimate low-pass time constant [s]; design choice"
      validation:
        bounds<>: [1.0e-05, 10.0]
    min_tension:
      type: double
      default_value: 10.0
      description: "detector off for an assumed weight below this [N]; design choice"
      validation:
        bounds<>: [0.0, 100000.0]
    overrun:
      type: double
      default_value: 0.05
      description: "wire paid out past s2 waiting for touchdown (lab ends) [m]; design choice"
      validation:
        bounds<>: [0.0, 10.0]
    landing_slack:
      type: double
      default_value: 0.03
      description: "slack paid out after a detected touchdown [m]; design choice: 5 mm let the arm tip, moving by mm with estimator noise, lift the load off again"
      validation:
        bounds<>: [0.0, 1.0]
    brake_speed:
      type: double
      default_value: 0.002
      description: "landed: brake once |wire speed| < this [m/s]; design choice"
      validation:
        bounds<>: [1.0e-05, 1.0]
  path_end_timeout:
    type: double
    default_value: 10.0
    description: "brake this long after the path end s2 without stop from the core [s]; design choice (> overrun/touchdown_speed = 5 s)"
    validation:
      bounds<>: [0.0, 3600.0]


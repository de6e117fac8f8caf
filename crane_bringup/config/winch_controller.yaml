# Defaults of the `winch_controller` node (crane_winch): manual speed mode and the
# winch/soft_land action (thesis Sec. 4.2, ERRATA D 36-44). These are the `lab` preset
# values and equal the code defaults (crane_winch.winch_control.default_settings('lab'));
# the thesis preset overrides are in presets/thesis.yaml. Physical constants are NOT here:
# they live in crane_description/config/crane.yaml (selected by preset / crane_parameters).
# Dotted ROS parameter names (gains.p1) are the nested keys below. See crane_winch/README.md.
/**/winch_controller:
  ros__parameters:
    preset: lab                   # physical parameter preset and default set [-]: lab | thesis (ERRATA.md); read-only
    crane_parameters: ""          # crane-parameter YAML overriding the preset [path]; "" = the preset (DESIGN.md); read-only
    load_mass: 0.0                # load mass the controller assumes [kg]: 0 = empty hook like the plant's default; thesis 16 kg (Table 3.1); launch load_mass:=KG / crane up --load KG sets all three
    soft_landing_law: derived     # backstepping law [-]: derived (correct, ERRATA 41 lab) | thesis (App. A.3 code)
    voltage_limit: 24.0           # motor voltage limit of both laws [V]: Sec. 4.2.5 "a limit of +-24V" (max 24)
    feedback_timeout: 0.1         # io/winch older than this (node clock) -> brake, abort a landing [s]; design choice (10 PLC cycles)
    restart_tolerance: 1.0        # an io/winch stamp further back than this before the last one is a restart of the source: logged once, a landing aborted, brake, the new samples used; less far back: out of order, rejected and counted [s]; 100 PLC cycles, design choice (crane_common/stamps.py)
    watchdog_frequency: 20.0      # stale-feedback watchdog rate [Hz] (CONTRIBUTING.md: slow timer); design choice
    control_period: 0.01          # nominal io/winch period [s]: the lab PLC's 10 ms cycle (Sec. 6.1); used when stamps give none
    feedback_period: 0.05         # soft_land action feedback period [s] (20 Hz, brief: >= 10 Hz)
    stop_deceleration: 0.5        # deceleration of a canceled landing [m/s^2]; design choice (0.1 m/s stops in 0.2 s)
    path_end_timeout: 10.0        # brake this long after the path end s2 without stop from the core [s]; design choice (> overrun/touchdown_speed = 5 s)
    manual:
      command_mode: voltage       # manual output [-]: voltage (SpeedLoop -> MODE_VOLTAGE) | speed (motor controller speed mode, MODE_SPEED)
      max_speed: 0.15             # largest |winch/speed_reference| followed, larger is clipped [m/s]; +-24 V caps the lab winch at ~0.164 m/s (ERRATA 28)
      reference_timeout: 0.5      # speed reference older than this -> stop + brake [s]; 0 = never; like diff_drive cmd_vel_timeout
      kp: 20.0                    # speed loop proportional gain [V/(m/s)]; tuned on the lab model (crane_winch speed_loop.py), thesis silent
      ki: 200.0                   # speed loop integral gain [V/m]; tuned on the lab model, thesis silent
      current_filter: 0.01        # speed loop current feed-forward filter time constant [s]; design choice
    brake:
      engage_speed: 0.005         # when stopping, the brake engages once |wire speed| < this [m/s]; design choice
      max_delay: 0.3              # longest deceleration before the brake engages anyway [s]; design choice (brief: brake within 0.5 s)
    limits:
      safety_wraps: 3.0           # wraps that always stay on the drum: bottom limit [wraps]; brief / crane.yaml winch.safety_wraps
      top_hanging_length: 0.2     # top limit: wire always hanging below the tip, wire_length - L_max [m]; design choice
      slowdown_gain: 2.0          # manual speed limit near a wire limit per metre to the limit [1/s]; design choice (5 cm at 0.1 m/s)
    gains:
      p1: 0.01                    # Lyapunov weight p1 [-]: Table 4.5 / A.4
      p2: 0.1                     # Lyapunov weight p2 [-]: Table 4.5 / A.4
      p3: 0.0001                  # Lyapunov weight p3 [-]: Table 4.5 / A.4
      a1: -50.0                   # backstepping gain a1 = -q1/(2 p1) [1/s]: Table 4.5, lyap (ERRATA 20)
      a2: -5.0                    # backstepping gain a2 = -q2/(2 p2) [1/s]: Table 4.5
      a3: -5000.0                 # backstepping gain a3 = -q3/(2 p3) [1/s]: Table 4.5
    soft_landing:
      current_loop: zoh           # step 3 of the law [-]: zoh (sampled exact current step, works at 10 ms) | continuous (eq. 4.36 verbatim)
    profile:
      max_speed: 0.1              # u_max of the speed profile [m/s]: Table 4.4 (ERRATA 36: 0.5 infeasible within +-24 V)
      a1: 0.01                    # arctan shape a1 [m]: Table 4.4 (ERRATA 37: not the gain a1)
      a2: 0.01                    # arctan shape a2 [m]: Table 4.4
      a3: 0.2                     # arctan shape a3 [m]: Table 4.4 (A.4 never sets it, ERRATA 37)
      f: 0.8                      # branch-switch fraction f [-]: eq. 4.22 / A.5 (4/5); thesis ends only
      touchdown_speed: 0.01       # end speed of the profile [m/s]: lab ends (ERRATA 39, 44), design choice (brief: <= 0.02)
      ends: lab                   # profile ends [-]: lab (from the current speed to touchdown_speed) | thesis (A.5), ERRATA 39/44
      thesis_derivatives: false   # use A.5's profile derivative formulas [bool]: ERRATA 38 (lab: exact)
    touchdown:
      detector: true              # tension-based touchdown detector of the soft-landing core [bool]; design choice
      use_slack_flag: true        # io/winch slack_wire rising during a landing = touchdown [bool]
      fraction: 0.5               # touchdown when the tension estimate < fraction m g [-]; design choice
      arm_fraction: 0.7           # the detector arms once the estimate > fraction m g [-]; design choice
      confirm_time: 0.02          # time below the threshold before touchdown is declared [s]; design choice
      filter_time: 0.005          # tension estimate low-pass time constant [s]; design choice
      min_tension: 10.0           # detector off for an assumed weight below this [N]; design choice
      overrun: 0.05               # wire paid out past s2 waiting for touchdown (lab ends) [m]; design choice
      landing_slack: 0.03         # slack paid out after a detected touchdown [m]; design choice: 5 mm let the arm tip, moving by mm with estimator noise, lift the load off again
      brake_speed: 0.002          # landed: brake once |wire speed| < this [m/s]; design choice

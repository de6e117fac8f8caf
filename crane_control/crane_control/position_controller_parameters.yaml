# Parameters of the `position_controller` node (crane_control), in the format of generate_parameter_library:
# the one place each parameter is written (crane_common.parameter_schema).  The
# defaults are the lab preset; position_controller_thesis.yaml (next to this file) holds the
# thesis overrides.  The README table is generated from this file
# (scripts/parameter_tables).
position_controller:
  preset:
    type: string
    default_value: "lab"
    description: "crane model preset [-]: lab | thesis (ERRATA.md), the physical parameters of crane_description/config/crane.yaml; the thesis settings of this node are position_controller_thesis.yaml"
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
  control_period:
    type: double
    default_value: 0.01
    description: "nominal joint_states period [s]: the PLC's 10 ms cycle (Sec. 6.1); gains unstable at it are rejected"
    validation:
      bounds<>: [0.0001, 1.0]
  load_mass:
    type: double
    default_value: 0.0
    description: "load mass the controller assumes [kg]: the plant's empty hook (thesis preset 16 kg, Table 3.1); launch load_mass:=KG / crane up --load KG sets all three"
    validation:
      bounds<>: [0.0, 200.0]
  load_follows_slack_wire:
    type: bool
    default_value: true
    description: "assume no load while io/winch reports slack_wire (load on the ground) [bool]; back to load_mass when taut for 0.5 s or io/winch stale; design choice (crane_control README)"
  load_transition:
    type: double
    default_value: 1.0
    description: "the assumed load moves between 0 and load_mass over this time when the load lands / hangs again [s]; 0 = at once; design choice"
    validation:
      bounds<>: [0.0, 10.0]
  reference_feedforward:
    type: bool
    default_value: true
    description: "use x_d', x_d'' in alpha1 [bool]: ERRATA 16 (lab on, thesis off)"
  # gains: the lab keeps Table 6.3's P1, P2 and K_i, with Q1 = diag(1, 1, 0.1), Q2 = diag(1,
  # 4, 10), so A1 = diag(-5, -50, -50), A2 = diag(-5, -20, -50).  Each joint's error obeys
  # e'' = (A1 + A2) e' - (A1 A2 + P1/P2) e (kd = -(A1 + A2), kp = A1 A2 + P1/P2):
  # * upper arm: kp = 2500.01 1/s^2 as Table 6.3 (the stiffness that breaks the self-locking
  #   upper actuator loose within about 1 deg: a scalar xi cannot remove both arms' stuck
  #   offsets), kd = 100 1/s (Table 6.3: 505, unstable with a 10 ms zero-order hold, kd T < 2;
  #   sampled spectral radius 4.13 there, 0.70 here).  A1 = -100, A2 = -25 (kd 125, radius
  #   0.78) has the same stiffness, but with the estimator in the loop its sampled damping
  #   is at most 0.35, and it is unstable with the Table 6.1 low-pass lag in the feedback
  #   (kd < tau kp; the estimator's rate_tau).
  # * lower arm: A2 = -20 instead of -5 (kp 1000.1 instead of 250.1 1/s^2, kd 70): with
  #   estimator feedback and friction the lower arm otherwise stays stuck 1.2 deg short
  #   after the lift ramp (the scalar xi balances the upper arm's opposite offset).
  # Closed-loop damping with the estimator (raw-gyro Kalman input, rate low-pass 0.02 s;
  # per-joint linear model at 10 ms): lower 0.38, upper 0.25.  test_lab_estimator_loop.py
  # runs the lab with the estimator.
  gains:
    p1:
      type: double_array
      default_value: [0.1, 0.01, 0.001]
      description: "diagonal of P1 [-]: Table 6.3"
      validation:
        fixed_size<>: [3]
        "crane_common::validators::elements_gt": [0.0]
    p2:
      type: double_array
      default_value: [0.1, 0.1, 0.1]
      description: "diagonal of P2 [-]: Table 6.3"
      validation:
        fixed_size<>: [3]
        "crane_common::validators::elements_gt": [0.0]
    q1:
      type: double_array
      default_value: [1.0, 1.0, 0.1]
      description: "diagonal of Q1 [-] -> A1 = -Q1/(2 P1) = diag(-5, -50, -50) 1/s (eq. 2.30, ERRATA 20); Table 6.3's upper arm (A1 = -500) is unstable at 100 Hz, README"
      validation:
        fixed_size<>: [3]
        "crane_common::validators::elements_gt": [0.0]
    q2:
      type: double_array
      default_value: [1.0, 4.0, 10.0]
      description: "diagonal of Q2 [-] -> A2 = diag(-5, -20, -50) 1/s; upper arm: Table 6.3's stiffness (2500 1/s^2) with damping 100 1/s; lower arm stiffer (1000) against self-locking (README)"
      validation:
        fixed_size<>: [3]
        "crane_common::validators::elements_gt": [0.0]
    k_i:
      type: double
      default_value: 50.0
      description: "integral gain K_i [(m/s^2) per unit xi]: Table 6.3; K_i xi estimates g (ERRATA 18)"
      validation:
        bounds<>: [0.0, 1000000.0]
  gain_transition:
    type: double
    default_value: 0.5
    description: "new gains are blended in over this time [s] (no command jump); design choice"
    validation:
      bounds<>: [0.0, 60.0]
  anti_windup:
    type: bool
    default_value: true
    description: "conditional integration while saturated + integral current clamp [bool]: Sec. 6.2 (wind-up observed in the lab)"
  integral_reset_on_crossing:
    type: bool
    default_value: false
    description: "reset K_i xi to g when an arm crosses its reference [bool]: the Sec. 6.2 remedy, off by default"
  max_joint_speed:
    type: double_array
    default_value: [0.13962634015954636, 0.13962634015954636, 0.13962634015954636]
    description: "speed limit of shaped (position-only) references [rad/s]: 8 deg/s, the Fig. 4.2 ramp"
    validation:
      fixed_size<>: [3]
      element_bounds<>: [1.0e-06, 10.0]
  max_joint_acceleration:
    type: double_array
    default_value: [0.5, 0.5, 0.5]
    description: "acceleration limit of shaped references and stream braking [rad/s^2]; thesis silent"
    validation:
      fixed_size<>: [3]
      element_bounds<>: [1.0e-06, 100.0]
  limit_margin:
    type: double_array
    default_value: [0.05235987755982989, 0.03490658503988659, 0.03490658503988659]
    description: "references stay this far inside the Table 4.3 limits [rad]: stop-sensor distance (2, 1, 1 deg, crane.yaml) + 1 deg"
    validation:
      fixed_size<>: [3]
      element_bounds<>: [0.0, 0.5]
  stream_timeout:
    type: double
    default_value: 0.5
    description: "a reference stream older than this brakes to rest [s]; design choice"
    validation:
      bounds<>: [0.001, 60.0]
  state_timeout:
    type: double
    default_value: 0.1
    description: "no valid joint_states for this long (node clock) -> zero current, holding [s]: 10 PLC cycles; design choice"
    validation:
      bounds<>: [0.001, 60.0]
  restart_tolerance:
    type: double
    default_value: 1.0
    description: "a joint_states / io/winch stamp further back than this before the last one is a restart of the source: logged once, zero current until the next valid sample, then re-hold at the measured position and the resume_ramp fade-in; less far back: out of order, rejected and counted [s]; 100 PLC cycles, design choice (crane_common/stamps.py)"
    validation:
      bounds<>: [0.0, 3600.0]
  resume_ramp:
    type: double
    default_value: 0.5
    description: "after a hold (stale joint_states, estop) the currents fade in over this time [s] (0 = at once): no jolt on recovery; design choice"
    validation:
      bounds<>: [0.0, 10.0]
  stall_timeout:
    type: double
    default_value: 5.0
    description: "stall guard [s]: an arm at the current limit, both arms still and an arm > stall_error off for this long -> zero current (self-locking holds) and g_hat = g until the reference moves; 0 = off; design choice (Sec. 6.2.2: full current, arm not moving)"
    validation:
      bounds<>: [0.0, 600.0]
  stall_travel:
    type: double
    default_value: 0.017453292519943295
    description: "stall guard: an arm that moved less than this is still [rad] (1 deg; the estimate's noise peaks at ~0.5 deg); design choice"
    validation:
      bounds<>: [0.0001, 0.5]
  stall_error:
    type: double
    default_value: 0.008726646259971648
    description: "stall guard: reference error a stall needs, and reference motion that ends it [rad] (0.5 deg); design choice"
    validation:
      bounds<>: [0.0001, 0.5]
  park_timeout:
    type: double
    default_value: 5.0
    description: "park rule [s]: the reference at rest, both arms still (stall_travel) and within park_band of it for this long -> zero current (self-locking holds) and g_hat = g until the reference moves park_band or an arm stall_travel; 0 = off; design choice (the integral otherwise winds up on the estimate's noise while stiction holds the arms)"
    validation:
      bounds<>: [0.0, 600.0]
  park_band:
    type: double
    default_value: 0.008726646259971648
    description: "park rule: reference error within which the arms park, and reference motion that ends it [rad] (0.5 deg); design choice"
    validation:
      bounds<>: [0.0001, 0.5]
  limit_current_at_stops:
    type: bool
    default_value: true
    description: "while an arm's stop sensor is active (io/digital), its current towards that stop is at most the static holding current (g_hat = g, assumed load; 0 if holding needs none that way): a wound-up integral cannot press an arm into its end stop; issue 5 \"never drive further into an active stop sensor\"; design choice"


# Parameters of the `estimator` node (crane_estimation), in the format of
# generate_parameter_library: the one place each parameter is written
# (crane_common.parameter_schema).  The thesis preset runs the same estimator (no
# estimator_thesis.yaml).  The README table is generated from this file
# (scripts/parameter_tables).
#
# The defaults are Table 6.1 (tau, K) and Table 6.2 (R, Q in rad^2, ERRATA 48), with four
# departures for closed-loop use (the controller feeds back theta and theta_dot):
# * kalman_gyro_input: raw and <arm>.rate_tau: 0.02 s (Table 6.1 / the reference: the
#   low-pass output feeds the Kalman filter and is the published rate, tau = 0.1 s).
#   tau = 0.1 s puts a 10 rad/s lag into both fed-back signals (the Kalman angle
#   integrates the low-pass output): per joint the loop becomes tau s^3 + s^2 + kd s + kp,
#   unstable for kd < tau kp, which holds for the lab's upper arm (kd 100, kp 2500 1/s^2);
#   even the lower arm rings (damping 0.12).  The raw rate drives the prediction (no angle
#   lag) and the rate is a short low-pass (8 Hz) of the raw gyro minus the bias; the
#   Table 6.1 low-pass (tau) is still computed (estimator/state, the Fig. 6.1 comparison).
# * initial_covariance: [R, (2 deg/s)^2] (reference: I): the angle is initialised from one
#   tilt sample, so its variance is R, not 1 rad^2; with P0 = I the next noisy tilts move
#   the angle by degrees per sample and the bias estimate swings by tens of deg/s in the
#   first 0.5 s, which a closed loop turns into 7 A kicks.
# * tilt_gate_rate: 0.5 rad/s (29 deg/s, above every scenario's reference rate) and
#   missing_gyro_rate_std: 5 rad/s (the +-300 deg/s rail): eq. 5.2 is quasi-static
#   (ERRATA 46); see crane_estimation.joint_estimator.
# * max_gyro_bias: 5 deg/s (thesis: unbounded): the bias estimate is projected onto
#   +-5 deg/s, ten times the bias of Fig. 6.1, so a violent start-up cannot freeze the
#   estimate of a moving arm.
# The thesis filter as the reference reads Tables 6.1/6.2: kalman_gyro_input lowpass,
# <arm>.rate_tau 0, initial_covariance [1, 1], tilt_gate_rate 0, missing_gyro_rate_std 0,
# max_gyro_bias 0.
estimator:
  preset:
    type: string
    default_value: "lab"
    description: "crane model preset [-]: lab | thesis (ERRATA.md), the physical parameters of crane_description/config/crane.yaml (gravity)"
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
  lowpass_gain:
    type: double
    default_value: 1.0
    description: "low-pass passband gain K of every gyro [-], eq. 5.5, Table 6.1"
    validation:
      bounds<>: [0.0, 100.0]
  lower_arm:
    tau:
      type: double
      default_value: 0.1
      description: "low-pass time constant of Gyro 1 [s], Table 6.1 (ERRATA 47: 1.59 Hz, not 10 Hz); with kalman_gyro_input raw it feeds only estimator/state"
      validation:
        gt<>: [0.0]
        lt_eq<>: [100.0]
    rate_tau:
      type: double
      default_value: 0.02
      description: "low-pass of (raw gyro - bias) published as the joint rate [s]; departure: Table 6.1's 0.1 s lag destabilises the loop (the comment at the top of this file); 0 = the Table 6.1 low-pass output"
      validation:
        bounds<>: [0.0, 100.0]
    measurement_variance:
      type: double
      default_value: 0.0015230870989335428
      description: "Kalman R [rad^2] = 5 deg^2, Table 6.2 (ERRATA 48)"
      validation:
        gt<>: [0.0]
        lt_eq<>: [100.0]
    process_noise:
      type: double_array
      default_value: [3.046174197867086e-08, 9.138522593601256e-08]
      description: "Kalman Q diag [rad^2/s, (rad/s)^2/s] = 1e-4, 3e-4 deg^2, Table 6.2, times dt (eq. 5.10)"
      validation:
        fixed_size<>: [2]
        element_bounds<>: [0.0, 100.0]
  upper_arm:
    tau:
      type: double
      default_value: 0.1
      description: "low-pass time constant of Gyro 2 [s], Table 6.1 (ERRATA 47)"
      validation:
        gt<>: [0.0]
        lt_eq<>: [100.0]
    rate_tau:
      type: double
      default_value: 0.02
      description: "low-pass of (raw gyro - bias) published as the joint rate [s]; departure, as the lower arm"
      validation:
        bounds<>: [0.0, 100.0]
    measurement_variance:
      type: double
      default_value: 0.0015230870989335428
      description: "Kalman R [rad^2] = 5 deg^2, Table 6.2 (ERRATA 48)"
      validation:
        gt<>: [0.0]
        lt_eq<>: [100.0]
    process_noise:
      type: double_array
      default_value: [3.046174197867086e-08, 9.138522593601256e-08]
      description: "Kalman Q diag [rad^2/s, (rad/s)^2/s], Table 6.2"
      validation:
        fixed_size<>: [2]
        element_bounds<>: [0.0, 100.0]
  base:
    tau:
      type: double
      default_value: 0.1
      description: "low-pass time constant of the (optional) base gyro [s]; as the arms (thesis silent)"
      validation:
        gt<>: [0.0]
        lt_eq<>: [100.0]
    gyro_bias:
      type: double
      default_value: 0.0
      description: "base gyro bias subtracted before integration [rad/s]; 0: calibrate the driver's offset instead"
      validation:
        bounds<>: [-10.0, 10.0]
    initial_angle:
      type: double
      default_value: 0.0
      description: "theta1 at start and after estimator/reset [rad]; no absolute base sensor exists"
      validation:
        bounds<>: [-3.141592653589793, 3.141592653589793]
  tilt_gate_rate:
    type: double
    default_value: 0.5
    description: "skip the tilt update while |raw gyro| is above this (eq. 5.2 is quasi-static, ERRATA 46) [rad/s]; 0 = never skip"
    validation:
      bounds<>: [0.0, 100.0]
  missing_gyro_rate_std:
    type: double
    default_value: 5.0
    description: "angle variance growth while a gyro sample is missing/saturated, as a rate std [rad/s] (the +-300 deg/s rail); 0 = none"
    validation:
      bounds<>: [0.0, 1000.0]
  max_gyro_bias:
    type: double
    default_value: 0.08726646259971647
    description: "bound of each arm's gyro-bias estimate [rad/s]: 5 deg/s, 10x Fig. 6.1's 0.5 deg/s (constrained Kalman filter); 0 = unbounded; design choice (crane_estimation README)"
    validation:
      bounds<>: [0.0, 10.0]
  max_angular_rate:
    type: double
    default_value: 10.0
    description: "an imu rate beyond +-this is rejected [rad/s]: above the gyros' -500..+300 deg/s on the +-10 V ADC (Table 5.1); design choice"
    validation:
      gt<>: [0.0]
      lt_eq<>: [1000.0]
  max_specific_force:
    type: double
    default_value: 250.0
    description: "an imu specific force beyond +-this is rejected [m/s^2]: above the accelerometers' -23..+17 g on the +-10 V ADC (Table 5.2); design choice"
    validation:
      gt<>: [0.0]
      lt_eq<>: [10000.0]
  initial_covariance:
    type: double_array
    default_value: [0.0015230870989335428, 0.0012184696791468343]
    description: "Kalman P0 diagonal [rad^2, (rad/s)^2] = [R, (2 deg/s)^2] at (re)initialisation; departure from the ERRATA 48 reference I (start-up kicks); thesis silent"
    validation:
      fixed_size<>: [2]
      element_bounds<>: [0.0, 1000000.0]
  kalman_gyro_input:
    type: string
    default_value: "raw"
    description: "gyro signal driving the Kalman prediction [-]: raw (departure: no angle lag) | lowpass (ERRATA 48 reference)"
    validation:
      one_of<>: [["raw", "lowpass"]]
  sensor_timeout:
    type: double
    default_value: 0.1
    description: "no valid sample of a sensor for longer -> its joint leaves joint_states [s]; 10 PLC cycles (thesis silent)"
    validation:
      gt<>: [0.0]
      lt_eq<>: [3600.0]
  warmup:
    type: double
    default_value: 0.5
    description: "after start and estimator/reset the arm joints are withheld from joint_states (empty messages) this long while the filters converge [s]; 0 = off; design choice (a restarted estimator's first estimates jolted the controller)"
    validation:
      bounds<>: [0.0, 60.0]
  restart_tolerance:
    type: double
    default_value: 1.0
    description: "an imu stamp further back than this before the last processed one is a restart of the source: filters, pairing and warm-up start over from it; less far back: late, rejected and counted [s]; 100 PLC cycles, design choice (crane_common/stamps.py)"
    validation:
      bounds<>: [0.0, 3600.0]
  sync_tolerance:
    type: double
    default_value: 0.05
    description: "wait this long (node clock) for the partner sample of a stamp, then treat it as missing [s]; 5 PLC cycles, design choice"
    validation:
      gt<>: [0.0]
      lt_eq<>: [10.0]
  min_sample_interval:
    type: double
    default_value: 0.005
    description: "a sample closer than this to its stream's newest one is rejected (too_frequent) [s]; half the 10 ms PLC cycle, design choice; 0 = off"
    validation:
      bounds<>: [0.0, 1.0]
  future_stamp_tolerance:
    type: double
    default_value: 0.1
    description: "an imu sample stamped further ahead of the node clock is rejected [s]: an accepted one from the future stops joint_states until time passes it; at most the controller's state_timeout, so no such sample blinds the loop for longer; design choice"
    validation:
      gt<>: [0.0]
      lt_eq<>: [3600.0]

# Defaults of the `estimator` node (crane_estimation): imu/* -> joint_states, estimator/state.
# See crane_estimation/README.md. Equal to the code defaults (crane_estimation.estimator_parameters.ESTIMATOR_DEFAULTS).
# All filter constants can be changed at runtime (`ros2 param set`); tau, K, R, Q act on the next
# sample without resetting the filter state.
/**/estimator:
  ros__parameters:
    preset: lab                   # physical parameter preset [-]: lab | thesis (ERRATA.md); gives g for the tilt; read-only
    crane_parameters: ""          # crane-parameter YAML overriding the preset [path]; "" = the preset; read-only
    lowpass_gain: 1.0             # low-pass passband gain K of every gyro [-], eq. 5.5, Table 6.1
    lower_arm:
      tau: 0.1                    # low-pass time constant of Gyro 1 [s], Table 6.1 (ERRATA 47: 1.59 Hz, not 10 Hz); with kalman_gyro_input raw it feeds only estimator/state
      rate_tau: 0.02              # low-pass of (raw gyro - bias) published as the joint rate [s]; departure: Table 6.1's 0.1 s lag destabilises the loop (estimator_parameters.ESTIMATOR_DEFAULTS); 0 = the Table 6.1 low-pass output
      measurement_variance: 0.0015230870989335428   # Kalman R [rad^2] = 5 deg^2, Table 6.2 (ERRATA 48)
      process_noise: [3.046174197867086e-08, 9.138522593601256e-08]  # Kalman Q diag [rad^2/s, (rad/s)^2/s] = 1e-4, 3e-4 deg^2, Table 6.2, times dt (eq. 5.10)
    upper_arm:
      tau: 0.1                    # low-pass time constant of Gyro 2 [s], Table 6.1 (ERRATA 47)
      rate_tau: 0.02              # low-pass of (raw gyro - bias) published as the joint rate [s]; departure, as the lower arm
      measurement_variance: 0.0015230870989335428   # Kalman R [rad^2] = 5 deg^2, Table 6.2 (ERRATA 48)
      process_noise: [3.046174197867086e-08, 9.138522593601256e-08]  # Kalman Q diag [rad^2/s, (rad/s)^2/s], Table 6.2
    base:
      tau: 0.1                    # low-pass time constant of the (optional) base gyro [s]; as the arms (thesis silent)
      gyro_bias: 0.0              # base gyro bias subtracted before integration [rad/s]; 0: calibrate the driver's offset instead
      initial_angle: 0.0          # theta1 at start and after estimator/reset [rad]; no absolute base sensor exists
    initial_covariance: [0.0015230870989335428, 0.0012184696791468343]  # Kalman P0 diagonal [rad^2, (rad/s)^2] = [R, (2 deg/s)^2] at (re)initialisation; departure from the ERRATA 48 reference I (start-up kicks); thesis silent
    kalman_gyro_input: raw        # gyro signal driving the Kalman prediction [-]: raw (departure: no angle lag) | lowpass (ERRATA 48 reference)
    tilt_gate_rate: 0.5           # skip the tilt update while |raw gyro| is above this (eq. 5.2 is quasi-static, ERRATA 46) [rad/s]; 0 = never skip
    missing_gyro_rate_std: 5.0    # angle variance growth while a gyro sample is missing/saturated, as a rate std [rad/s] (the +-300 deg/s rail); 0 = none
    max_gyro_bias: 0.08726646259971647  # bound of each arm's gyro-bias estimate [rad/s]: 5 deg/s, 10x Fig. 6.1's 0.5 deg/s (constrained Kalman filter); 0 = unbounded; design choice (crane_estimation README)
    max_angular_rate: 10.0        # an imu rate beyond +-this is rejected [rad/s]: above the gyros' -500..+300 deg/s on the +-10 V ADC (Table 5.1); design choice
    max_specific_force: 250.0     # an imu specific force beyond +-this is rejected [m/s^2]: above the accelerometers' -23..+17 g on the +-10 V ADC (Table 5.2); design choice
    sensor_timeout: 0.1           # no valid sample of a sensor for longer -> its joint leaves joint_states [s]; 10 PLC cycles (thesis silent)
    restart_tolerance: 1.0        # an imu stamp further back than this before the last processed one is a restart of the source: filters, pairing and warm-up start over from it; less far back: late, rejected and counted [s]; 100 PLC cycles, design choice (crane_common/stamps.py)
    warmup: 0.5                   # after start and estimator/reset the arm joints are withheld from joint_states (empty messages) this long while the filters converge [s]; 0 = off; design choice (a restarted estimator's first estimates jolted the controller)
    sync_tolerance: 0.05          # wait this long (node clock) for the partner sample of a stamp, then treat it as missing [s]; 5 PLC cycles, design choice
    min_sample_interval: 0.005    # a sample closer than this to its stream's newest one is rejected (too_frequent) [s]; half the 10 ms PLC cycle, design choice; 0 = off
    future_stamp_tolerance: 0.1   # an imu sample stamped further ahead of the node clock is rejected [s]: an accepted one from the future stops joint_states until time passes it; the controller's state_timeout, design choice (was 1 s: a fuzzed stamp 0.5 s ahead silenced joint_states for 0.5 s)

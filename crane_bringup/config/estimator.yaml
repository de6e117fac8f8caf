# Defaults of the `estimator` node (crane_estimation): imu/* -> joint_states, estimator/state.
# See crane_estimation/README.md. Equal to the code defaults (crane_estimation.pipeline.ESTIMATOR_DEFAULTS).
# All filter constants can be changed at runtime (`ros2 param set`); tau, K, R, Q act on the next
# sample without resetting the filter state.
/**/estimator:
  ros__parameters:
    preset: lab                   # physical parameter preset [-]: lab | thesis (ERRATA.md); gives g for the tilt; read-only
    crane_parameters: ""          # crane-parameter YAML overriding the preset [path]; "" = the preset; read-only
    lowpass_gain: 1.0             # low-pass passband gain K of every gyro [-], eq. 5.5, Table 6.1
    lower_arm:
      tau: 0.1                    # low-pass time constant of Gyro 1 [s], Table 6.1 (ERRATA 47: 1.59 Hz, not 10 Hz)
      measurement_variance: 0.0015230870989335428   # Kalman R [rad^2] = 5 deg^2, Table 6.2 (ERRATA 48)
      process_noise: [3.046174197867086e-08, 9.138522593601256e-08]  # Kalman Q diag [rad^2/s, (rad/s)^2/s] = 1e-4, 3e-4 deg^2, Table 6.2, times dt (eq. 5.10)
    upper_arm:
      tau: 0.1                    # low-pass time constant of Gyro 2 [s], Table 6.1 (ERRATA 47)
      measurement_variance: 0.0015230870989335428   # Kalman R [rad^2] = 5 deg^2, Table 6.2 (ERRATA 48)
      process_noise: [3.046174197867086e-08, 9.138522593601256e-08]  # Kalman Q diag [rad^2/s, (rad/s)^2/s], Table 6.2
    base:
      tau: 0.1                    # low-pass time constant of the (optional) base gyro [s]; as the arms (thesis silent)
      gyro_bias: 0.0              # base gyro bias subtracted before integration [rad/s]; 0: calibrate the driver's offset instead
      initial_angle: 0.0          # theta1 at start and after estimator/reset [rad]; no absolute base sensor exists
    initial_covariance: [1.0, 1.0]  # Kalman P0 diagonal [rad^2, (rad/s)^2], used at (re)initialisation; ERRATA 48 reference (thesis silent)
    kalman_gyro_input: lowpass    # gyro signal driving the Kalman prediction [-]: lowpass (ERRATA 48 reference) | raw
    kalman_backend: filterpy      # Kalman implementation [-]: filterpy | scalar (same equations, faster); changing it resets the filters
    sensor_timeout: 0.1           # no valid sample of a sensor for longer -> its joint leaves joint_states [s]; 10 PLC cycles (thesis silent)
    sync_tolerance: 0.05          # wait this long (node clock) for the partner sample of a stamp, then treat it as missing [s]; 5 PLC cycles, design choice

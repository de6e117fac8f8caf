# Defaults of the `sensor_driver` node (crane_estimation): io/adc SINT16 counts -> imu/* (SI).
# See crane_estimation/README.md. Equal to the code defaults (crane_estimation.sensor_driver.driver_defaults).
# The sensor constants (sensitivity, offsets, axis signs, noise stds) default from
# crane_description/config/crane.yaml `sensors` (Tables 5.1, 5.2; physical constants live only there);
# they are listed commented out below: uncomment one to override it for this node (a recalibrated
# or remounted sensor), or run `ros2 service call sensor_driver/calibrate std_srvs/srv/Trigger`
# and `ros2 param dump` to save measured zero-rate offsets.
/**/sensor_driver:
  ros__parameters:
    preset: lab                   # physical parameter preset [-]: lab | thesis (ERRATA.md); read-only
    crane_parameters: ""          # crane-parameter YAML overriding the preset [path]; "" = the preset; read-only
    # Wiring: ADC channel (AdcFrame.channels) of each sensor slot [-]; "" = not fitted. Lab wiring (Sec. 5.1.3):
    channels:
      base_gyro: ""               # the lab's base gyro was defective (Sec. 5.1.3); "gyro_base" enables imu/base
      lower_arm_gyro: gyro_lower_arm     # ADXRS624 on the lower arm (Gyro 1)
      upper_arm_gyro: gyro_upper_arm     # ADXRS624 on the upper arm (Gyro 2), reads the absolute pitch rate (ERRATA 46)
      lower_arm_accel: accel_lower_arm   # MXR9500G/M on the lower arm, axis along the arm
      upper_arm_accel: accel_upper_arm   # MXR9500G/M on the upper arm, reads the absolute inclination (ERRATA 46)
    strict_channels: true         # true: reject a frame with a channel no channels.* names; false: ignore it [bool]; design choice
    frame_id:                     # header.frame_id of the Imu messages [-]; arm body frames (x along the arm, y = joint axis)
      base: base_imu
      lower_arm: lower_arm_imu
      upper_arm: upper_arm_imu
    calibration:
      samples: 200                # standstill window of sensor_driver/calibrate [samples]: 2 s at 100 Hz; design choice
    restart_tolerance: 1.0        # an io/adc stamp further back than this before the last one is a restart of the source (logged once, calibration window reset, samples used); less far back: out of order, rejected and counted [s]; 100 PLC cycles, design choice (crane_common/stamps.py)
    # ---- from crane.yaml `sensors` (defaults shown; uncomment to override) ----
    # lower_arm_gyro:              # same keys for base_gyro and upper_arm_gyro
    #   sensitivity_v_per_deg_s: 0.025   # [V/(deg/s)], Table 5.1 (crane.yaml sensors.gyro)
    #   offset_v: 2.5                    # zero-rate output [V], Table 5.1; set by sensor_driver/calibrate
    #   axis_sign: 1.0                   # [-] +1: positive volts = raising arm (crane.yaml sensors.axis_signs)
    #   noise_std_rad_s: 0.006108652     # white noise for the Imu covariance [rad/s] (0.35 deg/s, crane.yaml sensors.noise)
    # lower_arm_accel:             # same keys for upper_arm_accel
    #   sensitivity_v_per_g: 0.5         # [V/g], Table 5.2 (crane.yaml sensors.accelerometer)
    #   zero_g_offset_v: 1.5             # output at 0 g [V], Table 5.2
    #   axis_sign: 1.0                   # [-] +1: output rises when the arm points up
    #   noise_std_m_s2: 0.1569064        # white noise for the Imu covariance [m/s^2] (0.016 g lower, 0.037 g upper)

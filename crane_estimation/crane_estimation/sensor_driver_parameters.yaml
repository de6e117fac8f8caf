# Parameters of the `sensor_driver` node (crane_estimation), in the format of
# generate_parameter_library: the one place each parameter is written
# (crane_common.parameter_schema).  The defaults are the lab wiring and the
# data-sheet calibration of Tables 5.1/5.2 (the driver's belief; the simulated
# sensors' truth is crane.yaml `sensors`, and test_parameter_docs checks they agree).
# The README table is generated from this file (scripts/parameter_tables).
sensor_driver:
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
  channels:
    base_gyro:
      type: string
      default_value: ""
      description: "ADC channel (AdcFrame.channels) wired to the base gyro, \"\" = not fitted [-]; the lab's base gyro was defective (Sec. 5.1.3); \"gyro_base\" enables imu/base"
    lower_arm_gyro:
      type: string
      default_value: "gyro_lower_arm"
      description: "ADC channel (AdcFrame.channels) wired to the lower arm gyro, \"\" = not fitted [-]; ADXRS624 on the lower arm (Gyro 1)"
    upper_arm_gyro:
      type: string
      default_value: "gyro_upper_arm"
      description: "ADC channel (AdcFrame.channels) wired to the upper arm gyro, \"\" = not fitted [-]; ADXRS624 on the upper arm (Gyro 2), reads the absolute pitch rate (ERRATA 46)"
    lower_arm_accel:
      type: string
      default_value: "accel_lower_arm"
      description: "ADC channel (AdcFrame.channels) wired to the lower arm accel, \"\" = not fitted [-]; MXR9500G/M on the lower arm, axis along the arm"
    upper_arm_accel:
      type: string
      default_value: "accel_upper_arm"
      description: "ADC channel (AdcFrame.channels) wired to the upper arm accel, \"\" = not fitted [-]; MXR9500G/M on the upper arm, reads the absolute inclination (ERRATA 46)"
  strict_channels:
    type: bool
    default_value: true
    description: "true: reject a frame with a channel no channels.* names; false: ignore it [bool]; design choice"
  calibration:
    samples:
      type: int
      default_value: 200
      description: "standstill window of sensor_driver/calibrate [samples]: 2 s at 100 Hz; design choice"
      validation:
        bounds<>: [10, 100000]
  restart_tolerance:
    type: double
    default_value: 1.0
    description: "an io/adc stamp further back than this before the last one is a restart of the source (logged once, calibration window reset, samples used); less far back: out of order, rejected and counted [s]; 100 PLC cycles, design choice (crane_common/stamps.py)"
    validation:
      bounds<>: [0.0, 3600.0]
  frame_id:
    base:
      type: string
      default_value: "base_imu"
      description: "header.frame_id of the imu/base messages [-]"
      validation:
        not_empty<>: []
    lower_arm:
      type: string
      default_value: "lower_arm_imu"
      description: "header.frame_id of the imu/lower_arm messages [-]"
      validation:
        not_empty<>: []
    upper_arm:
      type: string
      default_value: "upper_arm_imu"
      description: "header.frame_id of the imu/upper_arm messages [-]"
      validation:
        not_empty<>: []
  base_gyro:
    sensitivity_v_per_deg_s:
      type: double
      default_value: 0.025
      description: "base gyro sensitivity (Table 5.1) [V/(deg/s)]"
      validation:
        bounds<>: [1.0e-06, 100.0]
    offset_v:
      type: double
      default_value: 2.5
      description: "base gyro zero-rate output (Table 5.1; set by calibrate) [V]"
      validation:
        bounds<>: [-10.0, 10.0]
    axis_sign:
      type: double
      default_value: 1.0
      description: "base gyro mounting sign: +1 = positive volts for a raising arm (base: positive theta1_dot) [-]"
      validation:
        one_of<>: [[1.0, -1.0]]
    noise_std_rad_s:
      type: double
      default_value: 0.006108652381980153
      description: "base gyro white-noise std for the Imu covariance [rad/s]"
      validation:
        bounds<>: [0.0, 10.0]
  lower_arm_gyro:
    sensitivity_v_per_deg_s:
      type: double
      default_value: 0.025
      description: "lower arm gyro sensitivity (Table 5.1) [V/(deg/s)]"
      validation:
        bounds<>: [1.0e-06, 100.0]
    offset_v:
      type: double
      default_value: 2.5
      description: "lower arm gyro zero-rate output (Table 5.1; set by calibrate) [V]"
      validation:
        bounds<>: [-10.0, 10.0]
    axis_sign:
      type: double
      default_value: 1.0
      description: "lower arm gyro mounting sign: +1 = positive volts for a raising arm (base: positive theta1_dot) [-]"
      validation:
        one_of<>: [[1.0, -1.0]]
    noise_std_rad_s:
      type: double
      default_value: 0.006108652381980153
      description: "lower arm gyro white-noise std for the Imu covariance [rad/s]"
      validation:
        bounds<>: [0.0, 10.0]
  upper_arm_gyro:
    sensitivity_v_per_deg_s:
      type: double
      default_value: 0.025
      description: "upper arm gyro sensitivity (Table 5.1) [V/(deg/s)]"
      validation:
        bounds<>: [1.0e-06, 100.0]
    offset_v:
      type: double
      default_value: 2.5
      description: "upper arm gyro zero-rate output (Table 5.1; set by calibrate) [V]"
      validation:
        bounds<>: [-10.0, 10.0]
    axis_sign:
      type: double
      default_value: 1.0
      description: "upper arm gyro mounting sign: +1 = positive volts for a raising arm (base: positive theta1_dot) [-]"
      validation:
        one_of<>: [[1.0, -1.0]]
    noise_std_rad_s:
      type: double
      default_value: 0.006108652381980153
      description: "upper arm gyro white-noise std for the Imu covariance [rad/s]"
      validation:
        bounds<>: [0.0, 10.0]
  lower_arm_accel:
    sensitivity_v_per_g:
      type: double
      default_value: 0.5
      description: "lower arm accel sensitivity (Table 5.2) [V/g]"
      validation:
        bounds<>: [1.0e-06, 100.0]
    zero_g_offset_v:
      type: double
      default_value: 1.5
      description: "lower arm accel output at 0 g (Table 5.2) [V]"
      validation:
        bounds<>: [-10.0, 10.0]
    axis_sign:
      type: double
      default_value: 1.0
      description: "lower arm accel mounting sign: +1 = output rises when the arm points up [-]"
      validation:
        one_of<>: [[1.0, -1.0]]
    noise_std_m_s2:
      type: double
      default_value: 0.1569064
      description: "lower arm accel white-noise std for the Imu covariance [m/s^2]"
      validation:
        bounds<>: [0.0, 100.0]
  upper_arm_accel:
    sensitivity_v_per_g:
      type: double
      default_value: 0.5
      description: "upper arm accel sensitivity (Table 5.2) [V/g]"
      validation:
        bounds<>: [1.0e-06, 100.0]
    zero_g_offset_v:
      type: double
      default_value: 1.5
      description: "upper arm accel output at 0 g (Table 5.2) [V]"
      validation:
        bounds<>: [-10.0, 10.0]
    axis_sign:
      type: double
      default_value: 1.0
      description: "upper arm accel mounting sign: +1 = output rises when the arm points up [-]"
      validation:
        one_of<>: [[1.0, -1.0]]
    noise_std_m_s2:
      type: double
      default_value: 0.36284605
      description: "upper arm accel white-noise std for the Imu covariance [m/s^2]"
      validation:
        bounds<>: [0.0, 100.0]

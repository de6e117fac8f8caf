# Parameters of the `fault_relay` test node (crane_bringup.test_nodes), in the format of
# generate_parameter_library (crane_common.parameter_schema).
fault_relay:
  stuck_adc:
    type: string
    default_value: ""
    description: "ADC channels stuck at a count, comma-separated channel:counts (e.g. accel_lower_arm:32767); empty = none [counts]"
    validation:
      "crane_bringup::test_nodes::fault_relay::stuck_adc_setting": []
  stuck_digital:
    type: string
    default_value: ""
    description: "digital inputs stuck at a state, comma-separated input:true|false (e.g. lower_arm_joint/lower_stop:false); empty = none [bool]"
    validation:
      "crane_bringup::test_nodes::fault_relay::stuck_digital_setting": []

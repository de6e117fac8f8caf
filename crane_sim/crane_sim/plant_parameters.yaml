# Parameters of the `plant` node (crane_sim), in the format of generate_parameter_library:
# the one place each parameter is written (crane_common.parameter_schema).  The
# defaults are the lab preset; plant_thesis.yaml (next to this file) holds the
# thesis overrides.  The README table is generated from this file
# (scripts/parameter_tables).
plant:
  preset:
    type: string
    default_value: "lab"
    description: "crane model preset [-]: lab | thesis (ERRATA.md), the physical parameters of crane_description/config/crane.yaml; the thesis settings of this node are plant_thesis.yaml"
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
    description: "true load on the wire [kg], 0..200: the empty hook, as the controllers assume (thesis preset 16 kg, Table 3.1 m_l); launch load_mass:=KG / crane up --load KG sets all three"
    validation:
      bounds<>: [0.0, 200.0]
  initial_positions:
    type: double_array
    default_value: [0.0, 0.7853981633974483, -0.7853981633974483]
    description: "start pose theta1..3 [rad]: App. A.2 q0 = [0, 45, -45] deg"
    read_only: true
    validation:
      fixed_size<>: [3]
      element_bounds<>: [-3.141592653589793, 3.141592653589793]
  initial_wire_on_reel:
    type: double
    default_value: 99.5
    description: "wire on the reel at start L(0) [m]: 100 m reel (Table 6.4) minus 0.5 m below the tip (\u00a76.2.2)"
    read_only: true
    validation:
      bounds<>: [0.0, 1000.0]
  ground_height:
    type: double
    default_value: 0.0
    description: "z of the landing surface in the base frame [m] (z = 0 at the foot of the column, ERRATA 6); design choice"
    validation:
      bounds<>: [-10.0, 10.0]
  seed:
    type: int
    default_value: 0
    description: "seed of the sensor noise RNG [-]"
    read_only: true
    validation:
      bounds<>: [0, 2147483647]
  noise_scale:
    type: double
    default_value: 1.0
    description: "multiplier of the sensor noise stds of crane.yaml sensors.noise [-] (0 = noise free)"
    read_only: true
    validation:
      bounds<>: [0.0, 100.0]
  base_gyro:
    type: bool
    default_value: false
    description: "fit the base gyro the thesis planned (\u00a75.1.3; the lab's was defective): io/adc also carries gyro_base [bool]; crane up --base-gyro / base_gyro:=true"
    read_only: true
  lockstep:
    type: bool
    default_value: false
    description: "true: run as fast as possible in lockstep with /clock (others use_sim_time) [bool]"
    read_only: true
  paused:
    type: bool
    default_value: false
    description: "true: hold the simulation (no physics, no samples); lockstep runs start paused until every node is up [bool]"
  physics_dt:
    type: double
    default_value: 0.001
    description: "physics integration step [s] (RK4 crane, exact winch step); 1/frequency must be a multiple"
    validation:
      bounds<>: [1.0e-05, 0.01]
  frequency:
    type: double
    default_value: 100.0
    description: "io/* sample rate [Hz]: the lab PLC's 10 ms cycle (\u00a76.1)"
    validation:
      bounds<>: [1.0, 1000.0]
  command_timeout:
    type: double
    default_value: 0.5
    description: "command older than this (sim time) -> zero currents + brake [s]; design choice (50 PLC cycles)"
    validation:
      bounds<>: [0.001, 3600.0]
  lockstep_required_commands:
    type: string_array
    default_value: [""]
    description: "lockstep: command topics that must be matched before sample 0 and are always waited for ('' = none) [-]"
    read_only: true
    validation:
      subset_of<>: [["", "io/actuator_currents", "io/winch_command"]]
  lockstep_driver:
    type: bool
    default_value: false
    description: "lockstep: also wait for a scenario driver's 'lockstep/driver_time' to reach the next sample (crane scenario sets it) [bool]"
    read_only: true
  lockstep_expected_readers:
    type: string_array
    default_value: [""]
    description: "lockstep: topic:count entries, e.g. 'io/adc:2' (topics io/adc, io/digital, io/winch, sim/joint_states, /clock): sample 0 waits (up to lockstep_timeout) until the plant's writer of the topic has matched that many subscriptions.  A driver that sees the whole graph sets it before un-pausing (the plant's own graph view can lag the driver's); [''] = the readers the plant's view shows [-]"
    validation:
      "crane_sim::validators::expected_readers": []
  lockstep_clock_period:
    type: int
    default_value: 1
    description: "lockstep: /clock goes out with every N-th sample only (sample 0 always); the nodes then see sim time in steps of N periods, and each takes N times fewer /clock messages; their stamps, not their clocks, time the lab [samples]"
    read_only: true
    validation:
      bounds<>: [1, 1000]
  lockstep_timeout:
    type: double
    default_value: 1.0
    description: "lockstep: longest wall wait for the commands of one sample [s]; design choice"
    validation:
      bounds<>: [0.001, 3600.0]
  hold_until_commanded:
    type: bool
    default_value: false
    description: "real time: hold the start state (no physics) until the first valid io/actuator_currents [bool]; the thesis preset sets true (no self-locking)"
    read_only: true
  winch_speed_kp:
    type: double
    default_value: 40.0
    description: "winch speed mode (DEC 50/5 speed loop, \u00a75.1.2): P gain [V/(m/s)]; tuned here, thesis silent"
    validation:
      bounds<>: [0.0, 10000.0]
  winch_speed_ki:
    type: double
    default_value: 800.0
    description: "winch speed mode: I gain [V/m]; tuned here, thesis silent"
    validation:
      bounds<>: [0.0, 1000000.0]


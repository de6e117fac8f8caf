# Defaults of the `plant` node (crane_sim): the simulated lab hardware behind io/*.
# Physical constants are NOT here: they live in crane_description/config/crane.yaml
# (selected by `preset` / `crane_parameters`). See crane_sim/README.md.
/**/plant:
  ros__parameters:
    preset: lab                   # physical parameter preset [-]: lab | thesis (ERRATA.md decision table); read-only
    crane_parameters: ""          # crane-parameter YAML overriding the preset [path]; "" = the preset (DESIGN.md); read-only
    load_mass: 0.0                # true load on the wire [kg], 0..200: the empty hook, as the controllers assume (thesis preset 16 kg, Table 3.1 m_l); launch load_mass:=KG / crane up --load KG sets all three
    initial_positions: [0.0, 0.7853981633974483, -0.7853981633974483]  # start pose theta1..3 [rad]: App. A.2 q0 = [0, 45, -45] deg; read-only
    initial_wire_on_reel: 99.5    # wire on the reel at start L(0) [m]: 100 m reel (Table 6.4) minus 0.5 m below the tip (§6.2.2); read-only
    ground_height: 0.0            # z of the landing surface in the base frame [m] (z = 0 at the foot of the column, ERRATA 6); design choice
    seed: 0                       # seed of the sensor noise RNG [-]; read-only
    noise_scale: 1.0              # multiplier of the sensor noise stds of crane.yaml sensors.noise [-] (0 = noise free); read-only
    base_gyro: false              # fit the base gyro the thesis planned (§5.1.3; the lab's was defective): io/adc also carries gyro_base [bool]; read-only; crane up --base-gyro / base_gyro:=true
    lockstep: false               # true: run as fast as possible in lockstep with /clock (others use_sim_time) [bool]; read-only
    paused: false                 # true: hold the simulation (no physics, no samples); lockstep runs start paused until every node is up [bool]
    physics_dt: 0.001             # physics integration step [s] (RK4 crane, exact winch step); 1/frequency must be a multiple
    frequency: 100.0              # io/* sample rate [Hz]: the lab PLC's 10 ms cycle (§6.1)
    command_timeout: 0.5          # command older than this (sim time) -> zero currents + brake [s]; design choice (50 PLC cycles)
    lockstep_required_commands: ['']  # lockstep: command topics that must be matched before sample 0 and are always waited for ('' = none) [-]
    lockstep_driver: false        # lockstep: also wait for a scenario driver's 'lockstep/driver_time' to reach the next sample (crane scenario sets it) [bool]; read-only
    lockstep_timeout: 1.0         # lockstep: longest wall wait for the commands of one sample [s]; design choice
    hold_until_commanded: false  # real time: hold the start state (no physics) until the first valid io/actuator_currents [bool]; read-only; the thesis preset sets true (no self-locking)
    winch_speed_kp: 40.0          # winch speed mode (DEC 50/5 speed loop, §5.1.2): P gain [V/(m/s)]; tuned here, thesis silent
    winch_speed_ki: 800.0         # winch speed mode: I gain [V/m]; tuned here, thesis silent

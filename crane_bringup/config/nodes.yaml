# The crane lab's node graph: the single source of truth read by
# launch/sim.launch.py, launch/hardware.launch.py and `crane up`
# (crane_bringup.graph). A node's defaults (the lab preset) are its parameter schema,
# <package>/<package>/<node>_parameters.yaml; each node gets, in this order:
#   --params-file <package>/<name>_<preset>.yaml  (the preset's overrides, if the file exists)
#   -p preset:=<preset>                     (nodes with `model: true`)
#   -p use_sim_time:=true                   (all nodes, when the plant runs in lockstep)
#   -p load_mass:=KG                        (nodes with `load_mass: true`, when a load is
#                                            given: launch load_mass:=KG, crane up --load KG)
# `namespace` is the default of launch namespace:=NS / crane up --namespace NS.
# `plugin` (module:class) is the node's class: `crane up --composed` and
# `ros2 run crane_bringup container` host the nodes in one process with it, as a
# component container does (crane_bringup.container).
namespace: /crane
# What the position controller closes its loop on in simulation, per preset (crane up,
# the launch files' default, `--feedback` / `feedback:=` to override; the hardware always
# uses the estimator).  thesis: the plant's true state (sim/joint_states), as the thesis'
# ch. 4 simulations: Table 4.1's gains (A = -50) with the estimator in the loop are
# unstable (thesis sine with estimator feedback: 2 rad error, currents at 7 A).
feedback:
  lab: estimator
  thesis: true_state
nodes:
  - name: plant              # simulated lab hardware (left out on the real lab)
    package: crane_sim
    executable: plant
    plugin: crane_sim.plant_node:PlantNode
    model: true
    load_mass: true          # the true load on the wire
    simulation_only: true
  - name: winch_controller   # manual winch speed mode + winch/soft_land action (crane_winch)
    package: crane_winch
    executable: winch_controller
    plugin: crane_winch.winch_controller_node:WinchControllerNode
    model: true
    load_mass: true          # the load the winch controller assumes
  - name: sensor_driver      # io/adc counts -> imu/* (crane_estimation)
    package: crane_estimation
    executable: sensor_driver
    plugin: crane_estimation.sensor_driver_node:SensorDriverNode
    model: true
  - name: estimator          # imu/* -> joint_states, estimator/state (crane_estimation)
    package: crane_estimation
    executable: estimator
    plugin: crane_estimation.estimator_node:EstimatorNode
    model: true
  - name: position_controller  # backstepping joint control with integral action (crane_control)
    package: crane_control
    executable: position_controller
    plugin: crane_control.position_controller_node:PositionControllerNode
    model: true
    load_mass: true            # the load the position controller assumes
  - name: teleop               # joystick (sensor_msgs/Joy on joy) -> references, winch speed, estop
    package: crane_control
    executable: teleop
    plugin: crane_control.teleop_node:TeleopNode

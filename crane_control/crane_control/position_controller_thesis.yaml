# Thesis preset of the `position_controller` node: its settings that differ from the lab defaults of
# its schema (position_controller_parameters.yaml, next to this file). Bringup passes this file for
# preset:=thesis (crane_bringup.graph); with ros2 run:
#   ros2 run crane_control position_controller --ros-args -p preset:=thesis \
#     --params-file $(ros2 pkg prefix crane_control)/share/crane_control/config/position_controller_thesis.yaml
# position_controller (crane_control): Table 4.1 gains and no reference feed-forward.
/**/position_controller:
  ros__parameters:
    load_mass: 16.0                # assumed load [kg]: Table 3.1 m_l, as the plant's and the winch controller's
    reference_feedforward: false   # ERRATA 16: the thesis' law assumes a constant x_d (App. A.1)
    gains:
      p1: [0.01, 0.01, 0.01]       # diagonal of P1 [-]: Table 4.1 (P = 0.01 I)
      p2: [0.01, 0.01, 0.01]       # diagonal of P2 [-]: Table 4.1
      q1: [1.0, 1.0, 1.0]          # diagonal of Q1 [-]: Table 4.1 (Q = I) -> A1 = -50 I (lyap, ERRATA 20)
      q2: [1.0, 1.0, 1.0]          # diagonal of Q2 [-]: Table 4.1 -> A2 = -50 I
      k_i: 400.0                   # integral gain K_i [(m/s^2) per unit xi]: Table 4.1
    stall_timeout: 0.0             # no stall guard: the thesis' actuators are not self-locking (zero current would let the arms fall)
    park_timeout: 0.0              # no park rule, for the same reason

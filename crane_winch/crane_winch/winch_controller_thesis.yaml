# Thesis preset of the `winch_controller` node: its settings that differ from the lab defaults of
# its schema (winch_controller_parameters.yaml, next to this file). Bringup passes this file for
# preset:=thesis (crane_bringup.graph); with ros2 run:
#   ros2 run crane_winch winch_controller --ros-args -p preset:=thesis \
#     --params-file $(ros2 pkg prefix crane_winch)/share/crane_winch/config/winch_controller_thesis.yaml
# winch_controller (crane_winch): the appendix soft landing (ERRATA D decision table).
/**/winch_controller:
  ros__parameters:
    load_mass: 16.0               # assumed load [kg]: Table 3.1 m_l, the thesis' soft-landing run (Sec. 4.2.5)
    soft_landing_law: thesis      # App. A.3 law (ERRATA 41): no 1/(Kt eta_t), no load feed-forward
    profile:
      max_speed: 0.5              # u_max [m/s]: A.4 uMax (ERRATA 36)
      ends: thesis                # A.5 profile ends: v(0) = u_max/4, s saturates at s2 with v(s2) fed (ERRATA 39, 44)
      thesis_derivatives: true    # A.5 derivative formulas (ERRATA 38)
    touchdown:
      detector: false             # the thesis has no touchdown detection (ERRATA 44)

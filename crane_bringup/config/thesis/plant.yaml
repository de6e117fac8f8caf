# Thesis preset of the `plant` node: its settings that differ from the lab defaults of
# its schema (the package's plant_parameters.yaml). Bringup passes this file after the
# schema defaults when preset:=thesis (crane_bringup.graph); with ros2 run:
#   --ros-args --params-file $(ros2 pkg prefix crane_bringup)/share/crane_bringup/config/thesis/plant.yaml
# plant (crane_sim): the thesis' crane has no self-locking (Sec. 3.1: no friction); in real
# time it is held at its start pose until a controller drives it.
/**/plant:
  ros__parameters:
    hold_until_commanded: true    # else the arms fell onto their end stops in the ~1 s before the controllers were up
    load_mass: 16.0               # true load [kg]: Table 3.1 m_l; the controllers assume the same (crane_description DEFAULT_LOAD_MASS_KG)

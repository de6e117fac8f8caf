# Thesis preset of the `plant` node: its settings that differ from the lab defaults of
# its schema (plant_parameters.yaml, next to this file). Bringup passes this file for
# preset:=thesis (crane_bringup.graph); with ros2 run:
#   ros2 run crane_sim plant --ros-args -p preset:=thesis \
#     --params-file $(ros2 pkg prefix crane_sim)/share/crane_sim/config/plant_thesis.yaml
# plant (crane_sim): the thesis' crane has no self-locking (Sec. 3.1: no friction); in real
# time it is held at its start pose until a controller drives it.
/**/plant:
  ros__parameters:
    hold_until_commanded: true    # else the arms fall onto their end stops before the controllers are up
    load_mass: 16.0               # true load [kg]: Table 3.1 m_l; the controllers assume the same (crane_description DEFAULT_LOAD_MASS_KG)

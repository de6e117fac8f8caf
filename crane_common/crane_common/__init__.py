"""Node plumbing every crane lab node package shares (no physics).

Parameter schemas (:mod:`crane_common.parameter_schema`) and their declaration
(:mod:`crane_common.ros_params`), QoS profiles (:mod:`crane_common.qos`), the estop
subscription (:mod:`crane_common.estop`), the run loop (:mod:`crane_common.node_run`),
diagnostics (:mod:`crane_common.ros_diagnostics`), CDR views of received messages
(:mod:`crane_common.cdr_views`), stamp ordering (:mod:`crane_common.stamps`) and the
Fast DDS settings (:mod:`crane_common.dds_transport`).
"""

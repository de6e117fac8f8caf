"""Node plumbing every crane lab node package shares (no physics).

Parameters and QoS profiles and the run loop (:mod:`crane_common.ros_params`),
diagnostics (:mod:`crane_common.ros_diagnostics`), CDR views of received messages
(:mod:`crane_common.cdr_views`), stamp ordering (:mod:`crane_common.stamps`) and the
Fast DDS settings (:mod:`crane_common.dds_transport`).
"""

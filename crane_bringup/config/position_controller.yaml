# Defaults of the `position_controller` node (crane_control): backstepping joint control with
# integral action (thesis Sec. 4.1 / App. A.1, ERRATA 14-20). These are the `lab` preset's
# values (= the code defaults with preset lab); presets/thesis.yaml overrides the gains for
# `thesis` (Table 4.1). Physical constants (model, eta, K_t, +-7 A limit, joint limits) are NOT
# here: crane_description/config/crane.yaml. See crane_control/README.md.
/**/position_controller:
  ros__parameters:
    preset: lab                    # physical parameter preset [-]: lab | thesis (ERRATA.md); selects the model and the gain defaults; read-only
    crane_parameters: ""           # crane-parameter YAML overriding the preset [path]; "" = the preset (DESIGN.md); read-only
    control_period: 0.01           # nominal joint_states period [s]: the PLC's 10 ms cycle (Sec. 6.1); gains unstable at it are rejected
    load_mass: 0.0                 # load mass the controller assumes [kg]: the plant's empty hook (thesis preset 16 kg, Table 3.1); launch load_mass:=KG / crane up --load KG sets all three
    load_follows_slack_wire: true  # assume no load while io/winch reports slack_wire (load on the ground) [bool]; back to load_mass when taut for 0.5 s or io/winch stale; design choice (crane_control README)
    load_transition: 1.0           # the assumed load moves between 0 and load_mass over this time when the load lands / hangs again [s]; 0 = at once; design choice
    reference_feedforward: true    # use x_d', x_d'' in alpha1 [bool]: ERRATA 16 (lab on, thesis off)
    gains:
      p1: [0.1, 0.01, 0.001]       # diagonal of P1 [-]: Table 6.3
      p2: [0.1, 0.1, 0.1]          # diagonal of P2 [-]: Table 6.3
      q1: [1.0, 1.0, 0.1]          # diagonal of Q1 [-] -> A1 = -Q1/(2 P1) = diag(-5, -50, -50) 1/s (eq. 2.30, ERRATA 20); Table 6.3's upper arm (A1 = -500) is unstable at 100 Hz, README
      q2: [1.0, 4.0, 10.0]         # diagonal of Q2 [-] -> A2 = diag(-5, -20, -50) 1/s; upper arm: Table 6.3's stiffness (2500 1/s^2) with damping 100 1/s; lower arm stiffer (1000) against self-locking (README)
      k_i: 50.0                    # integral gain K_i [(m/s^2) per unit xi]: Table 6.3; K_i xi estimates g (ERRATA 18)
    gain_transition: 0.5           # new gains are blended in over this time [s] (no command jump); design choice
    anti_windup: true              # conditional integration while saturated + integral current clamp [bool]: Sec. 6.2 (wind-up observed in the lab)
    integral_reset_on_crossing: false  # reset K_i xi to g when an arm crosses its reference [bool]: the Sec. 6.2 remedy, off by default
    max_joint_speed: [0.13962634015954636, 0.13962634015954636, 0.13962634015954636]  # speed limit of shaped (position-only) references [rad/s]: 8 deg/s, the Fig. 4.2 ramp
    max_joint_acceleration: [0.5, 0.5, 0.5]  # acceleration limit of shaped references and stream braking [rad/s^2]; thesis silent
    limit_margin: [0.05235987755982989, 0.03490658503988659, 0.03490658503988659]  # references stay this far inside the Table 4.3 limits [rad]: stop-sensor distance (2, 1, 1 deg, crane.yaml) + 1 deg
    stream_timeout: 0.5            # a reference stream older than this brakes to rest [s]; design choice
    resume_ramp: 0.5               # after a hold (stale joint_states, estop) the currents fade in over this time [s] (0 = at once): no jolt on recovery; design choice
    state_timeout: 0.1             # no valid joint_states for this long (node clock) -> zero current, holding [s]: 10 PLC cycles; design choice
    restart_tolerance: 1.0         # a joint_states / io/winch stamp further back than this before the last one is a restart of the source: logged once, zero current until the next valid sample, then re-hold at the measured position and the resume_ramp fade-in; less far back: out of order, rejected and counted [s]; 100 PLC cycles, design choice (crane_common/stamps.py)
    stall_timeout: 5.0             # stall guard [s]: an arm at the current limit, both arms still and an arm > stall_error off for this long -> zero current (self-locking holds) and g_hat = g until the reference moves; 0 = off; design choice (Sec. 6.2.2: full current, arm not moving)
    stall_travel: 0.017453292519943295  # stall guard: an arm that moved less than this is still [rad] (1 deg; the estimate's noise peaks at ~0.5 deg); design choice
    stall_error: 0.008726646259971648  # stall guard: reference error a stall needs, and reference motion that ends it [rad] (0.5 deg); design choice
    park_timeout: 5.0              # park rule [s]: the reference at rest, both arms still (stall_travel) and within park_band of it for this long -> zero current (self-locking holds) and g_hat = g until the reference moves park_band or an arm stall_travel; 0 = off; design choice (the integral otherwise winds up on the estimate's noise while stiction holds the arms)
    park_band: 0.008726646259971648  # park rule: reference error within which the arms park, and reference motion that ends it [rad] (0.5 deg); design choice
    limit_current_at_stops: true   # while an arm's stop sensor is active (io/digital), its current towards that stop is at most the static holding current (g_hat = g, assumed load; 0 if holding needs none that way): a wound-up integral cannot press an arm into its end stop; issue 5 "never drive further into an active stop sensor"; design choice

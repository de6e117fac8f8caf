# Overrides of the `thesis` preset (ERRATA.md decision table), applied after each node's
# config/<node>.yaml by bringup (crane_bringup.graph). One `/**/<node>:` block per node;
# each node's owner edits only its own block.

# plant (crane_sim): the thesis' crane has no self-locking (Sec. 3.1: no friction); in real
# time it is held at its start pose until a controller drives it.
/**/plant:
  ros__parameters:
    hold_until_commanded: true    # else the arms fell onto their end stops in the ~1 s before the controllers were up
    load_mass: 16.0               # true load [kg]: Table 3.1 m_l; the controllers assume the same (crane_description DEFAULT_LOAD_MASS_KG)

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

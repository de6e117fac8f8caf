# Physical parameters of the marine knuckleboom crane lab. SI units throughout
# (m, kg, s, N, rad, V, A) unless a key's comment says otherwise.
# Every value names its source: thesis table / equation, Appendix A line, or an
# ERRATA item (../shared/spec/ERRATA.md in the project's development tree).
#
# Layout (read by crane_description.parameters.load_parameters):
#   common:   values shared by both presets
#   presets:  lab    -> physically consistent reading (default)
#             thesis -> reproduces the thesis' Appendix A code
# A preset section overrides keys of `common` by deep merge.

common:
  # ---- crane: geometry, masses, inertias, joint limits (Tables 3.1, 3.2, 4.3, App. A.1/A.2)
  crane:
    gravity_m_s2: 9.81                    # g [m/s^2], A.1 g_num; the model takes gravity along -z of the base (a vessel model may pass another vector)
    actuator_jacobians: exact             # exact | welded: Jacobians of the actuator bodies (eqs. 3.11d/e), ERRATA 7 (lab: exact)
    geometry:                             # [m], symbols of Table 3.2 / Fig. 3.2, values of the A.1 `dimensions` vector
      h: 0.495                            # height of joint 2 (frame 2) above the base origin, Table 3.2
      L1: 1.251                           # lower arm length (joint 2 to joint 3), Table 3.2, A.1 arm_length
      L2: 0.96                            # upper arm length (joint 3 to tip), Table 3.2, A.1 arm_length
      a: 0.1                              # lower actuator base pivot, [a, 0, 0] in frame 1, Table 3.2, eq. 3.24
      b: 0.461                            # lower actuator arm pivot along the lower arm, [b, 0, -u] in frame 2, Table 3.2
      u: 0.14                             # lower actuator arm pivot below the arm axis, Table 3.2
      w: 0.461                            # upper actuator pivot along the lower arm, [w, 0, -r] in frame 2, Table 3.2
      r: 0.14                             # upper actuator pivot below the lower arm axis, Table 3.2
      c: 0.19                             # upper actuator pivot along the upper arm, [c, 0, -s] in frame 3: A.1 0.19 (Table 3.2: 0.1), ERRATA 1
      s: 0.118                            # upper actuator pivot below the upper arm axis, Table 3.2
      k: 0.533                            # lower arm CoM along the arm from joint 2, Table 3.2, eq. 3.8
      n: 0.42                             # upper arm CoM along the arm from joint 3, Table 3.2, eq. 3.8
      p: 0.44                             # lower actuator CoM from its base pivot, along the actuator, Table 3.2, eq. 3.8
      o: 0.324                            # upper actuator CoM from its lower pivot, along the actuator, Table 3.2, eq. 3.8
      zcm1: -0.023                        # base CoM height [0, 0, zcm1] in frame 1, A.1 (not in Table 3.2), ERRATA 5
    masses_kg:                            # [kg], Table 3.1, A.1 m_num
      base: 67.0                          # m_1
      lower_arm: 23.3                     # m_2
      upper_arm: 5.5                      # m_3
      lower_actuator: 8.5                 # m_4
      upper_actuator: 6.8                 # m_5
    inertias_kg_m2:                       # principal [I_x, I_y, I_z] [kg m^2] about the CoM, body x along the body, y = joint axis; A.1 I*_num order, ERRATA 2
      base: [0.0, 0.0, 1.8]               # I_1,z = 1.8, Table 3.1
      lower_arm: [0.0, 9.2, 9.4]          # A.1 I2_num (Table 3.1 labels 9.4 as I_2,x), ERRATA 2
      upper_arm: [0.0, 1.6, 1.5]          # A.1 I3_num (Table 3.1 labels 1.5 as I_3,x), ERRATA 2
      lower_actuator: [0.0, 2.3, 2.3]     # I_4,y, I_4,z, Table 3.1, A.1 I4_num
      upper_actuator: [0.0, 1.1, 1.1]     # I_5,y, I_5,z, Table 3.1, A.1 I5_num
    # Joint limits [deg] for [base_joint, lower_arm_joint, upper_arm_joint]: Table 4.3, A.2 q_*_lim.
    # The thesis gives no base limit (A.2: +-inf); +-180 deg is our choice (finite URDF limits,
    # no more than half a turn of cable wind-up each way).
    joint_lower_limits_deg: [-180.0, 30.2, -90.5]
    joint_upper_limits_deg: [180.0, 86.0, -24.4]
    end_stops:                            # hard stops at the joint limits (thesis Sec. 3.1.9 suggests "a stiff spring and a strong damper"); values are our choice
      stiffness_n_m_per_rad: [2.0e+5, 6.0e+5, 1.0e+5]   # one-sided joint-space spring [N m/rad]: ~0.1 deg deflection under the crane's own static torque; an actuator pressing into the stop adds to it (0.2 deg at -3.5 A on the lower, ~0.4 deg at 7 A on the upper arm; crane_sim tests)
      damping_n_m_s_per_rad: [3.2e+3, 6.6e+3, 7.1e+2]   # one-sided damper [N m s/rad]: damping ratio ~0.7 with D11, D22, D33 at q0
      sensor_distance_deg: [2.0, 1.0, 1.0]           # stop sensors switch this far before each stop [deg] (io/digital); thesis silent

  # ---- actuators: linear actuators and base drive (Table 4.2, App. A.2, §6.2)
  actuators:
    # Order of every list: [base drive, lower actuator, upper actuator]; u = [tau_base N m, F_lower N, F_upper N].
    # Sign: positive current -> positive u (base: +theta1 torque; linear: extension force, which lifts the arm),
    # as in the thesis' simulations (Sec. 4.1.4, holding currents > 0).
    torque_constant_n_m_per_a: [0.0604, 0.0604, 0.0604]   # K_t [N m/A], Table 4.2 / A.2 Kt_* (table unit "mN A^-1" is mN m/A), ERRATA 21
    # eta: motor torque per unit actuator output, from A.2 (ERRATA 21): base (13/74)/(186*0.86) [-] (N m per N m;
    # Table 4.2 prints 0.011), lower 0.01/(2 pi)/(26*0.83) [m], upper 0.01/(2 pi)/(15.7*0.83) [m]
    eta: [1.098247534856687e-3, 7.375113210931203e-05, 1.2213563279249125e-04]
    current_limit_a: 7.0                  # |i| limit of the motor current controllers [A], Sec. 6.2.2 ("maximum motor current -7A")
    # The lab's current set-points have the opposite sign (Sec. 6.2: lifting needs about -5.5 A, Fig. 6.2d;
    # lowering +3 A), inferred by comparing with the simulated +2.1 A holding current: a hardware driver multiplies by this.
    hardware_current_sign: -1             # [-] lab I/O current = sign * model current; the plant uses the model convention
    friction:                             # lead-screw friction of the actuators (Sec. 6.2), see actuators.friction_force
      enabled: true                       # false -> zero friction (thesis preset: the thesis' model has none)
      # Friction limits scale with the axial load the screw carries (thread friction ~ normal load), per direction of
      # motion (extend = lift). Fitted to Sec. 6.2 (model sign, ERRATA-consistent holding forces at q0 = [0, 45, -45] deg):
      #  lower: no load holding 709 N (0.87 A); lifting breaks away at 5.5 A -> (5.5*819 - 709)/709 = 5.35,
      #         lowering at -3 A -> (3*819 + 709)/709 = 4.46 (819 N/A = K_t/eta); self-locking since > 1;
      #         kinetic: with 6 kg (1078 N) 7 A must not keep it moving (Sec. 6.2.2/7) -> 4.5 > (7*819 - 1078)/1078 = 4.32;
      #  upper: no load holding 113 N (0.23 A); lifting "peaking at -1A" -> (1*494.5 - 113)/113 = 3.36; the
      #         other upper values take the lower actuator's ratios (retract/extend 0.834, kinetic/static 0.84).
      #  base: no data -> 0.
      static_load_coefficient_extend: [0.0, 5.35, 3.36]     # [-] static limit / |axial load|, extending
      static_load_coefficient_retract: [0.0, 4.46, 2.80]    # [-] static limit / |axial load|, retracting
      kinetic_load_coefficient_extend: [0.0, 4.5, 2.82]     # [-] sliding friction / |axial load|, extending
      kinetic_load_coefficient_retract: [0.0, 3.75, 2.35]   # [-] sliding friction / |axial load|, retracting
      static_force: [0.0, 0.0, 0.0]       # load-independent static limit [N m | N, N]; thesis silent -> 0
      kinetic_force: [0.0, 0.0, 0.0]      # load-independent sliding friction [N m | N, N]; thesis silent -> 0
      viscous: [0.0, 0.0, 0.0]            # viscous friction [N m s/rad | N s/m]; thesis silent -> 0
      # Regularised Karnopp stick band: |speed| <= stick_speed counts as stuck; inside it a damper of
      # stick_damping drives the residual speed to zero. Keep stick_damping * dt / m_eff < 1 for a fixed step dt
      # (m_eff = D22/Q22^2 ~ 430 kg lower, D33/Q33^2 ~ 57 kg upper at q0; dt = 1 ms).
      stick_speed: [1.0e-3, 1.0e-3, 1.0e-3]       # [rad/s | m/s]; our choice (~4 % of the 28 mm/s ramp speed)
      stick_damping: [5.0e+3, 2.0e+5, 2.0e+4]        # [N m s/rad | N s/m]; our choice (decay time ~2-3 ms)

  # ---- winch: reel, wire, motor, transmission (Tables 3.3-3.6, App. A.3/A.4, ERRATA C)
  winch:
    # motor (Table 3.3 / A.3)
    torque_constant_n_m_per_a: 0.0534     # K_t [N m/A], Table 3.3, A.3 Kt_num
    armature_resistance_ohm: 0.307        # R_a [ohm], Table 3.3, A.3 Ra_num
    armature_inductance_h: 0.188e-3       # L_a [H], A.3 La_num (Table 3.3 prints 0.118 mH), ERRATA 26
    voltage_limit_v: 24.0                 # |V| limit [V], Sec. 4.2.5 ("a limit of +-24V")
    motor_rotor_inertia_kg_m2: 0.0        # J_m [kg m^2] at the motor shaft, reflected as N^2 J_m; thesis silent -> 0
    # transmission (Table 3.5, ERRATA 29)
    transmission_ratio: 86.0              # N = eta_t = 2*43 [-] on torque (A.3 etat_num), ERRATA 29
    pulley_wrap_angles_rad: [0.7853981633974483, 0.7853981633974483, 0.7853981633974483]  # phi_1..3 [rad], Table 3.5 (pi/4 each), A.3
    # reel (Table 3.4)
    reel_mass_kg: 1.0                     # m_reel [kg], Table 3.4
    flange_mass_kg: 1.0                   # m_flange [kg], Table 3.4
    empty_reel_diameter_m: 0.04           # D_r,0 [m], Table 3.4
    full_reel_diameter_m: 0.1             # D_r,full [m], Table 3.4 (enters the flange inertia only), ERRATA 34
    reel_width_m: 0.13                    # w_r [m], Table 3.4
    # wire (Table 3.6, A.4)
    wire_diameter_m: 0.0017               # D_w [m], Table 3.6
    wire_length_m: 100.0                  # L_t = L_0 [m], wire on a full reel, Table 3.6, A.4 L_0, ERRATA 37
    safety_wraps: 3                       # wraps [-] that must stay on the reel (lab safety reserve)
    gravity_m_s2: 9.81                    # g [m/s^2], A.3 g_num

  # ---- sensors: gyros, accelerometers, ADC, noise (Tables 5.1, 5.2, eq. 5.1, §6.1)
  sensors:
    # Channel names of the io/adc frame (crane_msgs/AdcFrame.channels) that the lab wires.
    # The base gyro was defective (Sec. 5.1.3), so gyro_base is not listed; add it to emulate/use one.
    channels: [gyro_lower_arm, gyro_upper_arm, accel_lower_arm, accel_upper_arm]
    # ADC of the Bachmann GIO212 (Sec. 5.2.1, eq. 5.1 as printed, ERRATA 45): V = range/65535 * SINT16.
    adc:
      voltage_range_v: 20.0               # V_range [V] (+-10 V inputs), Sec. 5.2.1 / eq. 5.1
      counts_span: 65535                  # divisor of eq. 5.1 [-] (int16 steps), eq. 5.1
    gyro:                                 # ADXRS624 ("ADXR2624"), Sec. 5.1.3
      sensitivity_v_per_deg_s: 0.025      # [V/(deg/s)] 25 mV/(deg/s), Table 5.1
      offset_v: 2.5                       # zero-rate output [V], Table 5.1 (a standstill calibration may refine it)
    accelerometer:                        # MXR9500G/M, one sensing axis along the arm (Fig. 5.3, eq. 5.2)
      sensitivity_v_per_g: 0.5            # [V/g] 500 mV/g, Table 5.2
      zero_g_offset_v: 1.5                # output at 0 g [V], Table 5.2
      g_unit_m_s2: 9.80665                # the data sheet's "g" [m/s^2] (standard gravity, ISO 80000-3)
    # +1: positive voltage change = positive joint rate (q > 0 raises the arm, ERRATA 6) / arm pointing up.
    axis_signs:                           # [-] mounting signs; thesis silent -> +1
      gyro_base: 1.0
      gyro_lower_arm: 1.0
      gyro_upper_arm: 1.0
      accel_lower_arm: 1.0
      accel_upper_arm: 1.0
    # What each sensor reads (ERRATA 46): the arm sensors read ABSOLUTE inclination/pitch rate
    # (upper arm: theta2 + theta3); the base gyro reads theta1_dot.
    # Mounting: accelerometers (and gyros) at the arm mass centres (Sec. 5.1.3). The CoM offsets
    # along the arm x-axis (k = 0.533 m lower, n = 0.420 m upper; A.1 `dimensions`, eq. 3.8) are
    # NOT repeated here: they belong to the crane section, and the plant hands the sensor emulation
    # the CoM acceleration it already computes, so one number lives in one place.
    mounting: arm_mass_centre             # sensor position on each arm [-]: at its CoM (Sec. 5.1.3)
    # Sensor-level noise used by the plant's emulation (crane_sim.sensor_emulation). Stds are per
    # sample at the 100 Hz PLC cycle (Sec. 6.1: ~10 ms). Sources: Fig. 6.1 description (Sec. 6.1).
    noise:
      gyro_noise_std_deg_s:               # white rate noise std [deg/s]; Fig. 6.1: raw rate -0.5..1.5 deg/s (+-3 sigma ~ +-1 deg/s)
        gyro_base: 0.35
        gyro_lower_arm: 0.35
        gyro_upper_arm: 0.35
      gyro_initial_bias_deg_s:            # gyro bias at start [deg/s]; Fig. 6.1: mean rate ~0.5 deg/s at standstill, both arms
        gyro_base: 0.5
        gyro_lower_arm: 0.5
        gyro_upper_arm: 0.5
      gyro_bias_random_walk_deg_s_sqrt_s: # bias random walk [deg/s/sqrt(s)]; thesis silent: assumed, below what
        gyro_base: 0.005                  #   Table 6.2 Q22 = 3e-4 deg^2/s allows (0.017 deg/s/sqrt(s))
        gyro_lower_arm: 0.005
        gyro_upper_arm: 0.005
      accel_noise_std_g:                  # white noise std [g]; Fig. 6.1 raw angle 43..51 deg (lower, ~1.3 deg std at 47 deg)
        accel_lower_arm: 0.016            #   and -15..-29 deg (upper, ~2.3 deg std at -22 deg), i.e. 1.7 / 5.3 deg^2,
        accel_upper_arm: 0.037            #   matching Sec. 6.1's measured 1.5 deg^2 and tuned R = 5 deg^2

presets:
  lab:
    crane: {}                             # = common (actuator_jacobians: exact, ERRATA 7)
    actuators: {}                         # = common (friction on, Sec. 6.2)
    winch:
      back_emf_model: physical            # omega_m = N (2/D) Ldot (ERRATA 27-28); 'code' = eq. 3.38 as A.3
      speed_constant_v_s_per_rad: 0.05334802561739509  # K_v = 60/(2 pi 179) [V s/rad], Table 3.3 179 rpm/V, ERRATA 27
      code_speed_ratio: 0.011627906976744186  # eta_w = 1/86 [-], used only by back_emf_model 'code' (A.3 etaw_num)
      packing_factor: 0.9069              # f_w [-], Table 3.4 / eq. 3.40 text (hexagonal pi/(2 sqrt 3)), ERRATA 30
      capstan_friction_coefficient: 0.0   # mu [-] in e^{mu sum(phi)}, A.4 mu = 0, ERRATA 31
      wire_linear_density_kg_per_m: 0.01781793543391621  # rho_w [kg/m] of 1.7 mm steel wire (7850 kg/m^3), ERRATA 33
      wire_inertia_model: hollow_cylinder # 1/2 m (D^2 + D_r0^2)/4 for the wound wire, ERRATA 33
      include_load_inertia: true          # add m_L D^2/4 (hanging load on a rigid wire) to the reel inertia; thesis silent
    sensors: {}                           # same as common: no ERRATA item differs between presets (45-48)
  thesis:
    crane:
      actuator_jacobians: welded          # the A.1 code's J4, J5, ERRATA 7
    actuators:
      friction:
        enabled: false                    # the thesis' model has no actuator friction (Sec. 6.2 "not included in the simulation model")
    winch:
      back_emf_model: code                # omega_m = eta_w (D/2) Ldot, eq. 3.38 / A.3, ERRATA 28
      speed_constant_v_s_per_rad: 0.0005850265649143004  # K_v = 2 pi/(179*60) [V s/rad], A.3 Kv_num, ERRATA 27
      code_speed_ratio: 0.011627906976744186  # eta_w = 1/(2*43) [-], A.3 etaw_num, ERRATA 28-29
      packing_factor: 0.9096              # f_w [-], A.3 fw_num, ERRATA 30
      capstan_friction_coefficient: 1.0   # mu [-]: A.3 uses exp(phi1+phi2+phi3), ERRATA 31
      wire_linear_density_kg_per_m: 100.0 # rho_w [kg/m as used], A.3 rhow_num (Table 3.6 "kg/m^3"), ERRATA 33
      wire_inertia_model: code            # 1/2 rho_w L (D^2 - D_r0^2)/4, eq. 3.41 / A.3, ERRATA 33
      include_load_inertia: false         # the thesis neglects the load's inertia (eq. 3.42)
    sensors: {}                           # same as common: no ERRATA item differs between presets (45-48)

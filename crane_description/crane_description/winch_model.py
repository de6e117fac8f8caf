"""Winch model of the crane lab: reel geometry, reel inertia and the DC-motor drive.

Implements thesis Sec. 3.2 (eqs. 3.28-3.42, Tables 3.3-3.6, App. A.3/A.4) with the
ERRATA C decisions (items 26-35), one implementation for both presets:

=====================  ==========================================  ===========================
quantity               ``lab`` (default)                           ``thesis`` (A.3 code)
=====================  ==========================================  ===========================
back-EMF               K_v = 60/(2 pi 179), omega_m = N (2/D) Ldot  K_v = 2 pi/(179 60),
                       (ERRATA 27-28)                              omega_m = (1/86)(D/2) Ldot
packing factor f_w     0.9069 (ERRATA 30)                          0.9096
capstan factor         e^{mu sum phi}, mu = 0 (ERRATA 31)          e^{sum phi} (mu = 1)
wound-wire inertia     1/2 rho L (D^2 + D0^2)/4, rho = 0.0178 kg/m  1/2 rho L (D^2 - D0^2)/4,
                       (1.7 mm steel, ERRATA 33)                   rho = 100
load inertia           m_L D^2/4 added (thesis silent, see below)  not included (eq. 3.42)
=====================  ==========================================  ===========================

Common to both: K_t = 53.4 mN m/A, R_a = 0.307 ohm, L_a = 0.188 mH (ERRATA 26), torque
ratio N = eta_t = 86 (ERRATA 29), load sign "gravity reduces L" (ERRATA 32).

State and sign conventions (thesis eq. 3.28): ``state = [L, Ldot, i]`` with L the wire
on the reel [m], Ldot = dL/dt [m/s] (negative = paying out = lowering the load), i the
armature current [A]; a positive voltage reels in.  Message-level wire speeds in this
project are positive when paying out: ``wire_speed_m_s = -Ldot``.

Equations (general form; with ``include_load_inertia`` false, mu and the code's
constants it is exactly eq. 3.42 / A.3)::

    D(L)   = sqrt(L D_w^2/(w_r f_w) + D_r0^2)                                (3.40)
    I(L)   = 1/2 m_reel D_r0^2/4 + m_flange D_full^2/4 + I_wire(L) + N^2 J_m   (3.41)
    lam    = exp(-mu (phi1 + phi2 + phi3))                                   (3.34)
    I_eff  = I(L) + kappa lam m_L D^2/4        (kappa = include_load_inertia)
    Lddot  = [I (D'/D) Ldot^2 + (D/2) K_t N i - (D^2/4) lam m_L g] / I_eff   (3.36, 3.42)
    di/dt  = (V - R_a i - k_e(L) Ldot) / L_a                                 (3.37, 3.39)

with the back-EMF gain k_e(L) = K_v N (2/D) (physical) or K_v eta_w (D/2) (code).

Load inertia (thesis silent): a load hanging on an inextensible wire moves with the wire
(z_load'' = Lddot), so the wire tension is T = m_L (g + Lddot) and the load adds
m_L D^2/4 to the inertia seen by the reel.  For the lab reel (I(100) = 3.96e-3 kg m^2)
a 16 kg load (0.016 kg m^2) dominates, so the lab preset includes it; the thesis preset
does not (eq. 3.42).  A plant that later models the swinging load itself switches it off.

Stiffness: the armature pole is -R_a/L_a = -1633 1/s (tau_e = 0.61 ms).  With the
physical back-EMF (lab) the current and the wire speed form a stiff, lightly damped pair:
eigenvalues about -816 +- 2210j 1/s with 16 kg, -816 +- 5230j 1/s without load
(tau_m = R_a I_eff/(K_t N k_e D/2) = 0.06-0.3 ms).  Explicit Euler or RK4 at a 1 ms
step diverge.  :meth:`WinchModel.step` integrates one step with the exact matrix
exponential of the (Ldot, i) subsystem (L, D, I frozen over the step, the small Ldot^2
term as a constant input); it is stable for any step and exact for constant L.
:meth:`WinchModel.step_current` is the exact current sub-step with the speed frozen (for
integrators that treat the mechanics themselves; not sufficient alone for the lab
preset at 1 ms because the stiffness is electromechanical).
"""

import cmath
import math

import numpy as np

BACK_EMF_MODELS = ('physical', 'code')
WIRE_INERTIA_MODELS = ('hollow_cylinder', 'code')


def _positive(section, key):
    value = float(section[key])
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError('winch.%s must be a finite positive number, got %r' % (key, value))
    return value


def _non_negative(section, key):
    value = float(section[key])
    if not math.isfinite(value) or value < 0.0:
        raise ValueError('winch.%s must be finite and >= 0, got %r' % (key, value))
    return value


class WinchModel:
    """Reel, wire and DC-motor model of the winch (thesis eq. 3.42, ERRATA 26-35).

    Units: m, m/s, A, V, kg, N, N m, kg m^2, s.  Attributes (read-only by convention):

    - ``wire_length_m``: total wire, L on a full reel (100 m, A.4 L_0, ERRATA 37)
    - ``voltage_limit_v``: |V| limit (24 V)
    - ``motor_torque_constant`` (K_t [N m/A]), ``speed_constant`` (K_v [V s/rad]),
      ``armature_resistance`` [ohm], ``armature_inductance`` [H],
      ``transmission_ratio`` (N = 86), ``torque_gain`` = K_t N [N m/A at the reel],
      ``capstan_factor`` = e^{mu sum phi} (>= 1), ``gravity`` [m/s^2]
    - ``minimum_wire_on_reel_m``: wire of ``safety_wraps`` wraps on the empty reel
    - ``preset``: preset name of the parameters
    """

    def __init__(self, params):
        """Build the model from ``load_parameters(preset)`` (its ``winch`` section)."""
        if not isinstance(params, dict) or 'winch' not in params:
            raise ValueError("params must be the dict of load_parameters() with a 'winch' section")
        w = params['winch']
        self.preset = params.get('preset', 'custom')
        self.motor_torque_constant = _positive(w, 'torque_constant_n_m_per_a')
        self.speed_constant = _positive(w, 'speed_constant_v_s_per_rad')
        self.armature_resistance = _positive(w, 'armature_resistance_ohm')
        self.armature_inductance = _positive(w, 'armature_inductance_h')
        self.voltage_limit_v = _positive(w, 'voltage_limit_v')
        self.motor_rotor_inertia = _non_negative(w, 'motor_rotor_inertia_kg_m2')
        self.transmission_ratio = _positive(w, 'transmission_ratio')
        self.code_speed_ratio = _positive(w, 'code_speed_ratio')
        self.back_emf_model = str(w['back_emf_model'])
        if self.back_emf_model not in BACK_EMF_MODELS:
            raise ValueError('winch.back_emf_model must be one of %s, got %r'
                             % (BACK_EMF_MODELS, self.back_emf_model))
        phis = [float(p) for p in w['pulley_wrap_angles_rad']]
        if not all(math.isfinite(p) and p >= 0.0 for p in phis):
            raise ValueError('winch.pulley_wrap_angles_rad must be finite and >= 0, got %r' % phis)
        self.pulley_wrap_angles = tuple(phis)
        self.capstan_friction_coefficient = _non_negative(w, 'capstan_friction_coefficient')
        self.capstan_factor = math.exp(self.capstan_friction_coefficient * sum(phis))
        self.reel_mass = _non_negative(w, 'reel_mass_kg')
        self.flange_mass = _non_negative(w, 'flange_mass_kg')
        self.empty_reel_diameter = _positive(w, 'empty_reel_diameter_m')
        self.full_reel_diameter = _positive(w, 'full_reel_diameter_m')
        self.reel_width = _positive(w, 'reel_width_m')
        self.packing_factor = _positive(w, 'packing_factor')
        self.wire_diameter = _positive(w, 'wire_diameter_m')
        self.wire_length_m = _positive(w, 'wire_length_m')
        self.wire_linear_density = _positive(w, 'wire_linear_density_kg_per_m')
        self.wire_inertia_model = str(w['wire_inertia_model'])
        if self.wire_inertia_model not in WIRE_INERTIA_MODELS:
            raise ValueError('winch.wire_inertia_model must be one of %s, got %r'
                             % (WIRE_INERTIA_MODELS, self.wire_inertia_model))
        self.include_load_inertia = bool(w['include_load_inertia'])
        self.safety_wraps = _non_negative(w, 'safety_wraps')
        self.gravity = _positive(w, 'gravity_m_s2')

        # precomputed constants of the hot path
        self.torque_gain = self.motor_torque_constant * self.transmission_ratio   # K_t N
        self._c = self.wire_diameter ** 2 / (self.reel_width * self.packing_factor)
        self._d0sq = self.empty_reel_diameter ** 2
        self._i_static = (0.5 * self.reel_mass * self._d0sq / 4.0
                          + self.flange_mass * self.full_reel_diameter ** 2 / 4.0
                          + self.transmission_ratio ** 2 * self.motor_rotor_inertia)
        self._lam = 1.0 / self.capstan_factor
        self._kappa = 1.0 if self.include_load_inertia else 0.0
        if self.back_emf_model == 'physical':
            self._emf_num = 2.0 * self.speed_constant * self.transmission_ratio   # k_e = num/D
            self._emf_is_over_d = True
        else:
            self._emf_num = 0.5 * self.speed_constant * self.code_speed_ratio    # k_e = num*D
            self._emf_is_over_d = False
        self._inv_la = 1.0 / self.armature_inductance
        self.minimum_wire_on_reel_m = self.safety_wraps * self.wrap_length(0.0)

    # ------------------------------------------------------------------ geometry
    def reel_diameter(self, wire_on_reel_m):
        """Return D(L) [m], eq. 3.40 (wire centre-line diameter of the outer layer)."""
        return math.sqrt(self._c * wire_on_reel_m + self._d0sq)

    def reel_diameter_derivative(self, wire_on_reel_m):
        """Return D^L(L) = dD/dL [1], from eq. 3.40: D_w^2/(2 w_r f_w D)."""
        return 0.5 * self._c / self.reel_diameter(wire_on_reel_m)

    def wrap_length(self, wire_on_reel_m):
        """Return the wire length of one wrap at the current outer diameter, pi D(L) [m]."""
        return math.pi * self.reel_diameter(wire_on_reel_m)

    def reel_inertia(self, wire_on_reel_m):
        """Return I(L) [kg m^2], eq. 3.41 with the preset's wire term (ERRATA 33).

        ``code``: 1/2 rho L (D^2 - D0^2)/4 (rho = 100 "kg/m", as A.3);
        ``hollow_cylinder``: 1/2 m (D^2 + D0^2)/4 with m = rho L (rho = steel wire's
        linear density).  Includes N^2 J_m (0 unless configured).
        """
        length = wire_on_reel_m
        rho = self.wire_linear_density
        if self.wire_inertia_model == 'code':
            wire = 0.125 * rho * self._c * length * length
        else:
            wire = 0.125 * rho * length * (self._c * length + 2.0 * self._d0sq)
        return self._i_static + wire

    def reel_inertia_derivative(self, wire_on_reel_m):
        """Return dI/dL [kg m^2 / m] of :meth:`reel_inertia`."""
        rho = self.wire_linear_density
        if self.wire_inertia_model == 'code':
            return 0.25 * rho * self._c * wire_on_reel_m
        return 0.25 * rho * (self._c * wire_on_reel_m + self._d0sq)

    def effective_inertia(self, wire_on_reel_m, load_mass_kg):
        """Return the inertia seen by the reel, I(L) + kappa lam m_L D^2/4 [kg m^2]."""
        dsq = self._c * wire_on_reel_m + self._d0sq
        return (self.reel_inertia(wire_on_reel_m)
                + self._kappa * self._lam * load_mass_kg * dsq / 4.0)

    def effective_inertia_derivative(self, wire_on_reel_m, load_mass_kg):
        """Return d I_eff / dL [kg m^2 / m]."""
        return (self.reel_inertia_derivative(wire_on_reel_m)
                + self._kappa * self._lam * load_mass_kg * self._c / 4.0)

    def back_emf_gain(self, wire_on_reel_m):
        """Return k_e(L) [V/(m/s)]: back-EMF = k_e Ldot (eq. 3.39 / ERRATA 28)."""
        d = self.reel_diameter(wire_on_reel_m)
        return self._emf_num / d if self._emf_is_over_d else self._emf_num * d

    def load_acceleration(self, wire_on_reel_m, load_mass_kg):
        """Return the load term (D^2/4) lam m_L g / I_eff [m/s^2] of eq. 3.42 (enters with -)."""
        dsq = self._c * wire_on_reel_m + self._d0sq
        return 0.25 * dsq * self._lam * load_mass_kg * self.gravity / self.effective_inertia(
            wire_on_reel_m, load_mass_kg)

    def holding_current(self, wire_on_reel_m, load_mass_kg):
        """Return the current [A] that holds the load at rest: (D/2) lam m g/(K_t N)."""
        return (0.5 * self.reel_diameter(wire_on_reel_m) * self._lam * load_mass_kg
                * self.gravity / self.torque_gain)

    def steady_speed(self, wire_on_reel_m, voltage_v, load_mass_kg):
        """Return the steady wire speed Ldot [m/s] at voltage V (i = holding current).

        Only defined for the physical back-EMF (the code's motor has no speed limit,
        ERRATA 28); raises ValueError for ``back_emf_model: code``.
        """
        if not self._emf_is_over_d:
            raise ValueError(
                "steady_speed: the 'code' back-EMF model has no speed limit (ERRATA 28)")
        i_hold = self.holding_current(wire_on_reel_m, load_mass_kg)
        return ((voltage_v - self.armature_resistance * i_hold)
                / self.back_emf_gain(wire_on_reel_m))

    # ------------------------------------------------------------------ dynamics
    def derivatives_scalar(self, wire_on_reel_m, wire_rate_m_s, current_a, voltage_v,
                           load_mass_kg):
        """Return (dL/dt, d2L/dt2, di/dt) as floats, eq. 3.42 (no numpy, hot path).

        :param wire_on_reel_m: L [m]; :param wire_rate_m_s: Ldot [m/s] (< 0 pays out);
        :param current_a: i [A]; :param voltage_v: V [V] (> 0 reels in; not clipped);
        :param load_mass_kg: m_L [kg], 0 = slack wire / no load.
        """
        length = wire_on_reel_m
        dsq = self._c * length + self._d0sq
        d = math.sqrt(dsq)
        rho = self.wire_linear_density
        if self.wire_inertia_model == 'code':
            inertia = self._i_static + 0.125 * rho * self._c * length * length
        else:
            inertia = self._i_static + 0.125 * rho * length * (self._c * length + 2.0 * self._d0sq)
        lam_m_dsq = self._lam * load_mass_kg * dsq
        i_eff = inertia + self._kappa * 0.25 * lam_m_dsq
        # D'/D = c/(2 D^2)
        lddot = (inertia * 0.5 * self._c / dsq * wire_rate_m_s * wire_rate_m_s
                 + 0.5 * d * self.torque_gain * current_a
                 - 0.25 * lam_m_dsq * self.gravity) / i_eff
        k_e = self._emf_num / d if self._emf_is_over_d else self._emf_num * d
        di = (voltage_v - self.armature_resistance * current_a
              - k_e * wire_rate_m_s) * self._inv_la
        return wire_rate_m_s, lddot, di

    def derivatives(self, state, voltage_v, load_mass_kg):
        """Return d/dt [L, Ldot, i] as a numpy array (eq. 3.42); see :meth:`derivatives_scalar`."""
        length, rate, current = self._check_state(state)
        voltage_v = self._check_finite(voltage_v, 'voltage_v')
        load_mass_kg = self._check_mass(load_mass_kg)
        return np.array(self.derivatives_scalar(length, rate, current, voltage_v, load_mass_kg))

    def wire_acceleration(self, state, load_mass_kg):
        """Return Ldot-dot [m/s^2] for the state (does not depend on the voltage)."""
        length, rate, current = self._check_state(state)
        mass = self._check_mass(load_mass_kg)
        return self.derivatives_scalar(length, rate, current, 0.0, mass)[1]

    def wire_tension(self, state, load_mass_kg, side='load'):
        """Return the wire tension [N].

        ``side='load'``: at the load, m_L (g + kappa Lddot) (with the load inertia
        switched off this is the static weight m_L g, as the thesis assumes);
        ``side='reel'``: at the reel, reduced by the capstan factor, e^{-mu sum phi} x that.
        """
        if side not in ('load', 'reel'):
            raise ValueError("side must be 'load' or 'reel', got %r" % (side,))
        mass = self._check_mass(load_mass_kg)
        accel = self.wire_acceleration(state, mass)
        tension = mass * (self.gravity + self._kappa * accel)
        return tension if side == 'load' else tension * self._lam

    def electrical_power_terms(self, state, voltage_v, load_mass_kg):
        """Return a dict of power flows [W] for an energy balance check of eq. 3.42.

        Keys: ``input`` V i, ``resistive`` R i^2, ``inductive`` d/dt(1/2 L_a i^2),
        ``reel_kinetic`` d/dt(1/2 I omega^2), ``load_kinetic`` d/dt(1/2 kappa lam m Ldot^2),
        ``potential`` d/dt(lam m g L) (L up = load up), ``emf_mismatch`` (K_t-K_v)-type
        conversion difference i (k_e Ldot - K_t N omega), ``variable_inertia`` the
        -1/2 I'(L) Ldot omega^2 term that the I omega-dot form of eq. 3.32 does not
        conserve (ERRATA 33).  Balance: input = resistive + inductive + reel_kinetic +
        load_kinetic + potential + emf_mismatch + variable_inertia (exact identity).
        """
        length, rate, current = self._check_state(state)
        dl, lddot, di = self.derivatives_scalar(length, rate, current, voltage_v, load_mass_kg)
        d = self.reel_diameter(length)
        dprime = self.reel_diameter_derivative(length)
        inertia = self.reel_inertia(length)
        omega = 2.0 * rate / d
        omega_dot = 2.0 * lddot / d - 2.0 * rate * rate * dprime / (d * d)
        lam_m = self._lam * load_mass_kg
        terms = {
            'input': voltage_v * current,
            'resistive': self.armature_resistance * current * current,
            'inductive': self.armature_inductance * current * di,
            'reel_kinetic': (inertia * omega * omega_dot
                             + 0.5 * self.reel_inertia_derivative(length) * rate * omega * omega),
            'load_kinetic': self._kappa * lam_m * rate * lddot,
            'potential': lam_m * self.gravity * rate,
            'emf_mismatch': current * (self.back_emf_gain(length) * rate
                                       - self.torque_gain * omega),
            'variable_inertia': -0.5 * self.reel_inertia_derivative(length) * rate * omega * omega,
        }
        return terms

    # ------------------------------------------------------------------ integration
    def step_current(self, current_a, wire_on_reel_m, wire_rate_m_s, voltage_v, dt):
        """Return i after dt [s] with L and Ldot frozen: exact solution of eq. 3.37.

        i(dt) = i_inf + (i - i_inf) exp(-R_a dt/L_a), i_inf = (V - k_e Ldot)/R_a.
        Stable for any dt (the armature pole is -1633 1/s).
        """
        i_inf = ((voltage_v - self.back_emf_gain(wire_on_reel_m) * wire_rate_m_s)
                 / self.armature_resistance)
        decay = math.exp(-self.armature_resistance * dt * self._inv_la)
        return i_inf + (current_a - i_inf) * decay

    def step(self, wire_on_reel_m, wire_rate_m_s, current_a, voltage_v, load_mass_kg, dt):
        """Integrate eq. 3.42 over dt [s] with a voltage held constant; return (L, Ldot, i).

        The (Ldot, i) subsystem is linear for frozen L apart from the small
        (I/I_eff)(D'/D) Ldot^2 term, which is held at its start value.  It is solved with
        its exact 2x2 matrix exponential (Cayley-Hamilton, complex eigenvalues allowed), so
        the step is stable for any dt; L advances by the exact integral of that solution.
        The wire on the reel is kept in [0, wire_length_m] (the integrator limits of
        Fig. 3.7b); at a limit the wire rate is set to 0 if it points outwards.  Scalar
        floats, no numpy.
        """
        length = wire_on_reel_m
        dsq = self._c * length + self._d0sq
        d = math.sqrt(dsq)
        rho = self.wire_linear_density
        if self.wire_inertia_model == 'code':
            inertia = self._i_static + 0.125 * rho * self._c * length * length
        else:
            inertia = self._i_static + 0.125 * rho * length * (self._c * length + 2.0 * self._d0sq)
        lam_m_dsq = self._lam * load_mass_kg * dsq
        i_eff = inertia + self._kappa * 0.25 * lam_m_dsq
        k_e = self._emf_num / d if self._emf_is_over_d else self._emf_num * d
        # x = [Ldot, i]; x' = A x + f
        a12 = 0.5 * d * self.torque_gain / i_eff
        a21 = -k_e * self._inv_la
        a22 = -self.armature_resistance * self._inv_la
        f1 = (inertia * 0.5 * self._c / dsq * wire_rate_m_s * wire_rate_m_s
              - 0.25 * lam_m_dsq * self.gravity) / i_eff
        f2 = voltage_v * self._inv_la
        e0, e1, g0, g1, k0, k1 = _expm_coefficients_2x2(a22, -a12 * a21, dt)
        x1, x2 = wire_rate_m_s, current_a
        # e^{Ah} x = e0 x + e1 A x ;  int_0^h e^{At} dt f = g0 f + g1 A f ;
        # int_0^h (h - t) e^{At} dt f = k0 f + k1 A f        (A = [[0, a12], [a21, a22]])
        ax1, ax2 = a12 * x2, a21 * x1 + a22 * x2
        af1, af2 = a12 * f2, a21 * f1 + a22 * f2
        rate_next = e0 * x1 + e1 * ax1 + g0 * f1 + g1 * af1
        current_next = e0 * x2 + e1 * ax2 + g0 * f2 + g1 * af2
        # L(h) = L + int_0^h Ldot dt, exact for the frozen-L linear solution
        length_next = length + g0 * x1 + g1 * ax1 + k0 * f1 + k1 * af1
        if length_next <= 0.0:
            length_next = 0.0
            rate_next = max(rate_next, 0.0)
        elif length_next >= self.wire_length_m:
            length_next = self.wire_length_m
            rate_next = min(rate_next, 0.0)
        return length_next, rate_next, current_next

    # ------------------------------------------------------------------ checks
    @staticmethod
    def _check_finite(value, name):
        value = float(value)
        if not math.isfinite(value):
            raise ValueError('%s must be finite, got %r' % (name, value))
        return value

    def _check_mass(self, load_mass_kg):
        mass = self._check_finite(load_mass_kg, 'load_mass_kg')
        if mass < 0.0:
            raise ValueError('load_mass_kg must be >= 0 (0 = slack wire), got %r' % mass)
        return mass

    def _check_state(self, state):
        arr = np.asarray(state, dtype=float)
        if arr.shape != (3,):
            raise ValueError('state must be [L, Ldot, i] of shape (3,), got shape %s'
                             % (arr.shape,))
        if not np.all(np.isfinite(arr)):
            raise ValueError('state must be finite, got %r' % (arr,))
        if arr[0] < 0.0:
            raise ValueError('wire on reel L must be >= 0 m, got %r' % arr[0])
        return float(arr[0]), float(arr[1]), float(arr[2])


def _expm_coefficients_2x2(trace, det, h):
    """Return (e0, e1, g0, g1, k0, k1) for a 2x2 matrix A.

    e^{Ah} = e0 I + e1 A, int_0^h e^{At} dt = g0 I + g1 A and
    int_0^h (h - t) e^{At} dt = k0 I + k1 A.

    For a 2x2 matrix A with the given trace and determinant (Cayley-Hamilton).  Uses the
    eigenvalues lambda_1,2 (complex allowed) and divided differences of e^{lambda h},
    phi1 = (e^{lambda h} - 1)/lambda and phi2 = (e^{lambda h} - 1 - lambda h)/lambda^2;
    nearly repeated eigenvalues are separated by a tiny amount (error O(eps^2)).
    """
    half = 0.5 * trace
    q = half * half - det
    scale = abs(half) + abs(det) ** 0.5 + 1.0 / h
    if q >= 0.0:
        delta = math.sqrt(q)
        if delta < 1e-7 * scale:
            delta = 1e-7 * scale
        lam1, lam2 = half + delta, half - delta
        ex1, ex2 = math.exp(lam1 * h), math.exp(lam2 * h)
        ph1, ps1 = _phi_real(lam1, h)
        ph2, ps2 = _phi_real(lam2, h)
        spread = lam1 - lam2
        e1 = (ex1 - ex2) / spread
        g1 = (ph1 - ph2) / spread
        k1 = (ps1 - ps2) / spread
        return ex1 - lam1 * e1, e1, ph1 - lam1 * g1, g1, ps1 - lam1 * k1, k1
    omega = math.sqrt(-q)
    if omega < 1e-7 * scale:
        omega = 1e-7 * scale
    lam1 = complex(half, omega)
    ex1 = cmath.exp(lam1 * h)
    z = lam1 * h
    if abs(z) < 1e-4:
        ph1 = h * (1.0 + z / 2.0 + z * z / 6.0 + z ** 3 / 24.0)
        ps1 = h * h * (0.5 + z / 6.0 + z * z / 24.0 + z ** 3 / 120.0)
    else:
        ph1 = (ex1 - 1.0) / lam1
        ps1 = (ex1 - 1.0 - z) / (lam1 * lam1)
    # divided differences over the conjugate pair: (f(l1) - f(l1*))/(2j omega) = Im f(l1)/omega
    e1 = ex1.imag / omega
    g1 = ph1.imag / omega
    k1 = ps1.imag / omega
    return (ex1.real - half * e1, e1, ph1.real - half * g1, g1, ps1.real - half * k1, k1)


def _phi_real(lam, h):
    """Return (phi1, phi2) = ((e^z - 1)/lam, (e^z - 1 - z)/lam^2), z = lam h, robust near 0."""
    z = lam * h
    if abs(z) < 1e-4:
        return (h * (1.0 + z / 2.0 + z * z / 6.0 + z ** 3 / 24.0),
                h * h * (0.5 + z / 6.0 + z * z / 24.0 + z ** 3 / 120.0))
    em1 = math.expm1(z)
    return em1 / lam, (em1 - z) / (lam * lam)

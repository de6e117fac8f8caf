"""Soft-landing winch controller: three-step backstepping on the path parameter s.

Thesis Sec. 4.2 (eqs. 4.18-4.37, Tables 4.4/4.5, App. A.3-A.5), ERRATA D (36-44).
Sign convention: the thesis' L = wire on the reel [m], Ldot = dL/dt (< 0 pays out), a
positive voltage reels in.  The path is L_d(s) = L_0 + a s (a = -1, eq. 4.21) and
ds/dt = v(s) (eq. 4.24) from :class:`crane_winch.speed_profile.SpeedProfile`.

Backstepping (model of the controller: a :class:`WinchModel` and an assumed load m)::

    Lddot = r_e Ldot^2 + b i - d,  di/dt = (V - R_a i - k_e Ldot)/L_a     (eq. 4.19)
    r_e = I D'/(D I_eff),  b = D K_t N/(2 I_eff),  d = D^2 lam m g/(4 I_eff)
    z1 = L - L_d(s),  alpha1 = a v + a1 z1                                (4.23a, 4.27, ERRATA 40)
    z2 = Ldot - alpha1,  alpha1_dot = a1 (Ldot - a v) + a v' v             (4.28)
    z3 = i - alpha2                                                        (4.23c)
    law='derived' (ERRATA 41 "correct", lab):
        alpha2 = (a2 z2 - (p1/p2) z1 - r_e Ldot^2 + d + alpha1_dot) / b
    law='thesis' (A.3 code, ERRATA 41):
        alpha2 = (2 I_eff/D) ((a2 - p1/p2) z2 - D'/(D K_t N) Ldot^2 + alpha1_dot)
    alpha2_dot = d alpha2/dL Ldot + d alpha2/dLdot Lddot_model + d alpha2/ds v   (4.32b)
    V = R_a i + k_e Ldot + L_a (alpha2_dot + a3 z3 - (p2/p3) b z2)         (4.36 + ERRATA 42)

With the derived law, V3 = sum p_k z_k^2/2 has dV3/dt = p1 a1 z1^2 + p2 a2 z2^2 + p3 a3 z3^2
< 0 (ERRATA 43: the printed "-a_i z_i^2" has the wrong sign).  The partial derivatives of
alpha2 are analytic.  Gains: a_i = lyap(p_i, q_i) = -q_i/(2 p_i) (ERRATA 20), Table 4.5.

Sampled implementation (thesis silent: it ran continuous-time Simulink).  The law
above is continuous-time; with a3 = -5000 1/s it needs a sample period dt << 1/5000 s.
``current_loop='zoh'`` replaces step 3 by its exact sampled-data equivalent: the
voltage is chosen so that the armature current (eq. 3.37 solved exactly over dt with
the speed frozen) reaches alpha2 + dt (alpha2_dot - (p2/p3) b z2) + exp(a3 dt) z3 at the
next sample.  For dt -> 0 this is the continuous law; at dt = 1 ms it stays stable.
``current_loop='continuous'`` evaluates eq. 4.36 literally (use a small dt).

End of the path (ERRATA 39/44):

- ``ends='thesis'``: s saturates at s_2 and v(s_2) is still fed to the law.
- ``ends='lab'``: the profile ends at the touchdown speed; s then keeps going at that
  speed for at most ``overrun_m`` past s_2, until the touchdown detector fires; then
  the controller holds the wire where it is (phase ``'landed'``) with the load model
  set to 0 kg (slack wire) and raises ``brake_requested`` once the wire is still.  If
  the overrun is used up without touchdown it also holds (``touchdown_detected`` False).

Touchdown detector (designed from the model): the reel equation I omega_dot =
K_t N i - (D/2) lam T gives the wire tension estimate
T_hat = 2/(D lam) (K_t N i - I (2/D)(Lddot_hat - (D'/D) Ldot^2)) from the measured
current and a filtered derivative Lddot_hat of the measured wire rate, low-pass
filtered.  While the load hangs T_hat ~ m g; when it lands T drops to 0 within a few
ms.  The detector arms once T_hat > ``touchdown_arm_fraction`` m g has been seen and
fires after T_hat < ``touchdown_fraction`` m g for ``touchdown_confirm_s``.  It is off
for an assumed load below ``touchdown_min_tension_n`` / g (no tension signature: the
path end is then the target).
"""

import math

from crane_winch.speed_profile import SpeedProfile

LAWS = ('derived', 'thesis')
CURRENT_LOOPS = ('zoh', 'continuous')
PHASES = ('idle', 'lowering', 'final', 'touchdown', 'landed')

#: Table 4.5 / A.4 Lyapunov weights and gains
THESIS_P = (0.01, 0.1, 0.0001)
THESIS_Q = (1.0, 1.0, 1.0)


def gains_from_lyapunov(p, q=(1.0, 1.0, 1.0)):
    """Return (a1, a2, a3) solving a_i p_i + p_i a_i = -q_i (A.4 ``lyap``, ERRATA 20).

    Matlab ``lyap(p, q)`` solves p a + a p + q = 0, so a = -q / (2 p) for scalars; this is
    that closed form (scipy's ``solve_continuous_lyapunov([[p]], [[-q]])`` gives the same,
    test_soft_landing compares; called with +q it gives +50, an unstable gain).  Table 4.5:
    (-50, -5, -5000).
    """
    gains = []
    for p_i, q_i in zip(p, q):
        if not (math.isfinite(p_i) and p_i > 0.0 and math.isfinite(q_i) and q_i > 0.0):
            raise ValueError('Lyapunov weights must be finite and > 0, got p=%r q=%r' % (p_i, q_i))
        gains.append(-q_i / (2.0 * p_i))
    return tuple(gains)


def preset_defaults(preset):
    """Return the controller settings of a preset (ERRATA decision table, D 36-44).

    ``'thesis'``: appendix law, A.4 profile (u_max 0.5 m/s, s in [0, 3]), A.5 derivatives,
    s saturating at s_2 with v(s_2) fed, no touchdown detection.
    ``'lab'``: derived law, u_max 0.1 m/s, Table 4.4 shape (s_2 = distance of the goal),
    exact derivatives, profile from the current speed to a 10 mm/s touchdown speed.
    """
    if preset == 'thesis':
        return dict(law='thesis', u_max=0.5, distance_m=3.0, ends='thesis',
                    thesis_derivatives=True, touchdown_detection=False, current_loop='zoh')
    if preset == 'lab':
        return dict(law='derived', u_max=0.1, distance_m=12.0, ends='lab',
                    thesis_derivatives=False, touchdown_detection=True, current_loop='zoh')
    raise ValueError("preset must be 'lab' or 'thesis', got %r" % (preset,))


def _check(value, name, cond, reason):
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError('%s must be a number, got %r' % (name, value))
    if not math.isfinite(value) or not cond(value):
        raise ValueError('%s %s, got %r' % (name, reason, value))
    return value


class SoftLandingController:
    """Soft-landing backstepping controller (eqs. 4.23-4.36) with path and touchdown logic.

    Units: m, m/s, A, V, kg, s.  Typical use::

        ctl = SoftLandingController(WinchModel(load_parameters('lab')), load_mass_kg=16.0)
        ctl.reset(L_measured, wire_speed_m_s=0.0, distance_m=12.0)
        while True: voltage = ctl.step(dt, L, Ldot, i)

    State exposed after each :meth:`step` (attributes): ``s``, ``s_dot`` [1/s],
    ``z1`` (= ``path_error_m`` = L - L_d), ``z2``, ``z3``, ``speed_error_m_s``
    (Ldot - dL_d/dt), ``path_m`` (L_d), ``wire_rate_reference_m_s`` (dL_d/dt),
    ``alpha1``, ``alpha2``, ``voltage_unclipped_v``, ``voltage_v``, ``saturated``,
    ``phase`` (idle | lowering | final | landed), ``touchdown_detected``,
    ``brake_requested``, ``tension_estimate_n``, ``time_s``.

    :param model: the controller's :class:`WinchModel` (may differ from the plant's)
    :param law: ``'derived'`` or ``'thesis'``
    :param load_mass_kg: assumed load [kg] (used by the load feed-forward and alpha2_dot)
    :param gains: dict with any of p1, p2, p3 (> 0) and a1, a2, a3 (< 0); missing a_i
        are computed from p_i with q_i = 1 (Table 4.5)
    :param profile: dict of :class:`SpeedProfile` keywords (u_max, shape_a1..a3, f,
        path_slope, ends, thesis_derivatives, end_speed) and ``distance_m`` (s_2 - s_1)
    """

    def __init__(self, model, law='derived', load_mass_kg=16.0, gains=None, profile=None,
                 current_loop='zoh', touchdown_detection=True, touchdown_fraction=0.5,
                 touchdown_arm_fraction=0.7, touchdown_confirm_s=0.02,
                 touchdown_filter_s=0.005, touchdown_min_tension_n=10.0, overrun_m=0.05,
                 landing_slack_m=0.005, brake_speed_m_s=0.002, voltage_limit_v=None):
        """Validate the settings; the controller is idle until :meth:`reset`."""
        self.model = model
        if law not in LAWS:
            raise ValueError('law must be one of %s, got %r' % (LAWS, law))
        self.law = law
        if current_loop not in CURRENT_LOOPS:
            raise ValueError('current_loop must be one of %s, got %r'
                             % (CURRENT_LOOPS, current_loop))
        self.current_loop = current_loop
        self.load_mass_kg = _check(load_mass_kg, 'load_mass_kg', lambda x: x >= 0.0,
                                   'must be >= 0')
        self.p1, self.p2, self.p3 = THESIS_P
        self.a1, self.a2, self.a3 = gains_from_lyapunov(THESIS_P, THESIS_Q)
        self.set_gains(**(gains or {}))
        self.profile_settings = dict(u_max=0.1, distance_m=12.0, shape_a1=0.01, shape_a2=0.01,
                                     shape_a3=0.2, f=0.8, path_slope=-1.0, ends='lab',
                                     thesis_derivatives=False, end_speed=0.01)
        self.set_profile(**(profile or {}))
        self.touchdown_detection = bool(touchdown_detection)
        self.set_detector(touchdown_fraction=touchdown_fraction,
                          touchdown_arm_fraction=touchdown_arm_fraction,
                          touchdown_confirm_s=touchdown_confirm_s,
                          touchdown_filter_s=touchdown_filter_s,
                          touchdown_min_tension_n=touchdown_min_tension_n,
                          overrun_m=overrun_m, landing_slack_m=landing_slack_m,
                          brake_speed_m_s=brake_speed_m_s)
        self.voltage_limit_v = _check(
            model.voltage_limit_v if voltage_limit_v is None else voltage_limit_v,
            'voltage_limit_v', lambda x: x > 0.0, 'must be > 0')
        self.profile = None
        self._clear_status()

    # ------------------------------------------------------------------ settings
    def set_gains(self, **gains):
        """Set any of p1, p2, p3 (> 0), a1, a2, a3 (< 0) at runtime (ValueError, nothing set).

        If a p_i is given without a_i, a_i is recomputed as -1/(2 p_i) (q_i = 1, A.4).
        """
        allowed = ('p1', 'p2', 'p3', 'a1', 'a2', 'a3')
        unknown = set(gains) - set(allowed)
        if unknown:
            raise ValueError('unknown gain(s) %s; allowed: %s' % (sorted(unknown), allowed))
        new = {k: getattr(self, k) for k in allowed}
        for k in ('p1', 'p2', 'p3'):
            if k in gains:
                new[k] = _check(gains[k], k, lambda x: x > 0.0, 'must be > 0 (Lyapunov weight)')
                a_key = 'a' + k[1]
                if a_key not in gains:
                    new[a_key] = gains_from_lyapunov((new[k],), (1.0,))[0]
        for k in ('a1', 'a2', 'a3'):
            if k in gains:
                new[k] = _check(gains[k], k, lambda x: x < 0.0, 'must be < 0 (ERRATA 20, 43)')
        for k, v in new.items():
            setattr(self, k, v)

    def set_profile(self, **settings):
        """Set speed-profile settings (validated by building a trial profile).

        Keys: u_max [m/s] > 0, distance_m [m] > 0, shape_a1..a3 [m], f (0 < f < 1),
        path_slope, ends ('lab'|'thesis'), thesis_derivatives, end_speed [m/s] in
        (0, u_max].  They take effect at the next :meth:`reset`.
        """
        unknown = set(settings) - set(self.profile_settings)
        if unknown:
            raise ValueError('unknown profile setting(s) %s; allowed: %s'
                             % (sorted(unknown), sorted(self.profile_settings)))
        new = dict(self.profile_settings)
        new.update(settings)
        _check(new['distance_m'], 'distance_m', lambda x: x > 0.0, 'must be > 0')
        trial_start = None
        if new['ends'] == 'lab':
            trial_start = min(float(new['end_speed']), float(new['u_max']))
        self._make_profile(new, initial_wire_m=100.0, start_speed=trial_start)
        self.profile_settings = new

    def set_detector(self, **settings):
        """Set touchdown-detector / end-of-path settings (ValueError with the reason)."""
        rules = {
            'touchdown_fraction': (lambda x: 0.0 < x < 1.0, 'must satisfy 0 < x < 1'),
            'touchdown_arm_fraction': (lambda x: 0.0 < x <= 1.0, 'must satisfy 0 < x <= 1'),
            'touchdown_confirm_s': (lambda x: x >= 0.0, 'must be >= 0 s'),
            'touchdown_filter_s': (lambda x: x > 0.0, 'must be > 0 s'),
            'touchdown_min_tension_n': (lambda x: x >= 0.0, 'must be >= 0 N'),
            'overrun_m': (lambda x: x >= 0.0, 'must be >= 0 m'),
            'landing_slack_m': (lambda x: x >= 0.0, 'must be >= 0 m'),
            'brake_speed_m_s': (lambda x: x > 0.0, 'must be > 0 m/s'),
        }
        unknown = set(settings) - set(rules)
        if unknown:
            raise ValueError('unknown detector setting(s) %s' % sorted(unknown))
        checked = {k: _check(v, k, *rules[k]) for k, v in settings.items()}
        merged = {k: getattr(self, k, None) for k in rules}
        merged.update(checked)
        low, high = merged['touchdown_fraction'], merged['touchdown_arm_fraction']
        if low is not None and high is not None and not low < high:
            raise ValueError('touchdown_fraction must be < touchdown_arm_fraction')
        for k, v in checked.items():
            setattr(self, k, v)

    def set_load_mass(self, load_mass_kg):
        """Set the assumed load mass [kg] (>= 0)."""
        self.load_mass_kg = _check(load_mass_kg, 'load_mass_kg', lambda x: x >= 0.0,
                                   'must be >= 0')

    def _make_profile(self, st, initial_wire_m, start_speed):
        kwargs = dict(u_max=st['u_max'], s_end=st['distance_m'], s_start=0.0,
                      shape_a1=st['shape_a1'], shape_a2=st['shape_a2'], shape_a3=st['shape_a3'],
                      f=st['f'], path_slope=st['path_slope'], initial_wire_m=initial_wire_m,
                      ends=st['ends'], thesis_derivatives=st['thesis_derivatives'])
        if st['ends'] == 'lab':
            kwargs.update(start_speed=start_speed, end_speed=st['end_speed'])
        return SpeedProfile(**kwargs)

    # ------------------------------------------------------------------ run
    def reset(self, wire_on_reel_m, wire_speed_m_s=0.0, distance_m=None):
        """Start a landing from L = wire_on_reel_m [m].

        :param wire_speed_m_s: current wire speed, positive = paying out (= -Ldot); the
            lab profile starts from it (clipped to [end_speed, u_max], ERRATA 39)
        :param distance_m: distance to lower [m] (s_2); default the profile setting
        :raises ValueError: the distance would leave less than the safety wraps on the reel
        """
        length = _check(wire_on_reel_m, 'wire_on_reel_m', lambda x: x >= 0.0, 'must be >= 0')
        speed = _check(wire_speed_m_s, 'wire_speed_m_s', lambda x: True, '')
        st = dict(self.profile_settings)
        if distance_m is not None:
            st['distance_m'] = _check(distance_m, 'distance_m', lambda x: x > 0.0, 'must be > 0')
        reserve = self.model.minimum_wire_on_reel_m
        if length + st['path_slope'] * (st['distance_m'] + self.overrun_m) < reserve:
            raise ValueError('lowering %.3f m from L = %.3f m would leave less than the %g-wrap '
                             'reserve of %.3f m on the reel'
                             % (st['distance_m'], length, self.model.safety_wraps, reserve))
        start = None
        if st['ends'] == 'lab':
            start = min(max(speed, st['end_speed']), st['u_max'])
        self.profile = self._make_profile(st, initial_wire_m=length, start_speed=start)
        self._clear_status()
        self.phase = 'lowering'
        self.s = self.profile.s_start
        self._hold_s = None
        self._slack_end_s = None
        self._active_mass = self.load_mass_kg
        self._rate_filter = -speed
        self._tension = None
        self._armed = False
        self._below_time = 0.0
        self.detector_enabled = (self.touchdown_detection and self.load_mass_kg
                                 * self.model.gravity >= self.touchdown_min_tension_n)

    def _clear_status(self):
        self.phase = 'idle'
        self.s = 0.0
        self.s_dot = 0.0
        self.z1 = self.z2 = self.z3 = 0.0
        self.path_error_m = 0.0
        self.speed_error_m_s = 0.0
        self.path_m = float('nan')
        self.wire_rate_reference_m_s = 0.0
        self.alpha1 = self.alpha2 = 0.0
        self.voltage_unclipped_v = 0.0
        self.voltage_v = 0.0
        self.saturated = False
        self.touchdown_detected = False
        self.brake_requested = False
        self.tension_estimate_n = float('nan')
        self.time_s = 0.0
        self.detector_enabled = False

    def step(self, dt, wire_on_reel_m, wire_rate_m_s, current_a):
        """Advance one sample and return the motor voltage [V], clipped to +-voltage_limit_v.

        :param dt: sample period [s] (> 0) until the next call (the voltage is held)
        :param wire_on_reel_m: measured L [m]; :param wire_rate_m_s: measured Ldot [m/s]
            (thesis sign: < 0 pays out); :param current_a: measured armature current [A]
        Returns 0 V while idle.
        """
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError('dt must be finite and > 0 s, got %r' % (dt,))
        for name, val in (('wire_on_reel_m', wire_on_reel_m), ('wire_rate_m_s', wire_rate_m_s),
                          ('current_a', current_a)):
            if not math.isfinite(val):
                raise ValueError('%s must be finite, got %r' % (name, val))
        if self.phase == 'idle':
            self.voltage_v = self.voltage_unclipped_v = 0.0
            return 0.0
        prof = self.profile
        self._update_detector(dt, wire_on_reel_m, wire_rate_m_s, current_a)
        # ---- path parameter and the speed fed to the law
        if self.phase == 'landed':
            s, v, vp, vpp = self._hold_s, 0.0, 0.0, 0.0
        elif self.phase == 'touchdown':   # pay out landing_slack_m at the touchdown speed
            s, v, vp, vpp = self.s, prof.end_speed / abs(prof.path_slope), 0.0, 0.0
        else:
            s = self.s
            v, vp, vpp = prof.evaluate(s)
            if prof.ends == 'thesis' and s >= prof.s_end:
                s = prof.s_end   # ERRATA 44: s saturated, v(s_2) still fed
        voltage = self._law(dt, wire_on_reel_m, wire_rate_m_s, current_a, s, v, vp, vpp)
        limit = self.voltage_limit_v
        self.voltage_unclipped_v = voltage
        clipped = min(max(voltage, -limit), limit)
        self.saturated = clipped != voltage
        self.voltage_v = clipped
        self.s_dot = v
        # ---- advance s (Heun) and the phase logic
        if self.phase == 'touchdown':
            self.s += dt * v
            if self.s >= self._slack_end_s:
                self._enter_landed(wire_on_reel_m, slack=True)
        elif self.phase != 'landed':
            s_next = self.s + 0.5 * dt * (v + prof.speed(self.s + dt * v))
            if prof.ends == 'thesis':
                self.s = min(s_next, prof.s_end)
            else:
                self.s = s_next
                if self.s >= prof.s_end:
                    self.phase = 'final'
                if self.s >= prof.s_end + self.overrun_m:
                    self._enter_landed(wire_on_reel_m, slack=False)
        elif abs(wire_rate_m_s) < self.brake_speed_m_s:
            self.brake_requested = True
        self.time_s += dt
        return clipped

    def _enter_landed(self, wire_on_reel_m, slack):
        self.phase = 'landed'
        prof = self.profile
        self._hold_s = (wire_on_reel_m - prof.initial_wire_m) / prof.path_slope
        if slack:
            self.touchdown_detected = True
            self._active_mass = 0.0

    def _update_detector(self, dt, length, rate, current):
        model = self.model
        d = model.reel_diameter(length)
        r = model.reel_diameter_derivative(length) / d
        tau = self.touchdown_filter_s
        k = dt / (tau + dt)
        accel = (rate - self._rate_filter) / (tau + dt)   # dirty derivative of Ldot
        self._rate_filter += k * (rate - self._rate_filter)
        omega_dot = 2.0 / d * (accel - r * rate * rate)
        # tension at the load side [N]: 2 e^{mu sum phi}/D (K_t N i - I omega_dot)
        raw = 2.0 * model.capstan_factor / d * (
            model.torque_gain * current - model.reel_inertia(length) * omega_dot)
        if self._tension is None:
            self._tension = raw
        else:
            self._tension += k * (raw - self._tension)
        self.tension_estimate_n = self._tension
        if not self.detector_enabled or self.phase in ('touchdown', 'landed'):
            return
        weight = self.load_mass_kg * model.gravity
        if self._tension >= self.touchdown_arm_fraction * weight:
            self._armed = True
        if not self._armed:
            return
        if self._tension < self.touchdown_fraction * weight:
            # the wire is (probably) slack: drop the load feed-forward at once so that
            # the winch does not lift the load again, confirm before declaring touchdown
            self._active_mass = 0.0
            self._below_time += dt
            if self._below_time >= self.touchdown_confirm_s - 1e-12:
                self.touchdown_detected = True
                self.phase = 'touchdown'
                self._slack_end_s = self.s + self.landing_slack_m
        else:
            self._active_mass = self.load_mass_kg
            self._below_time = 0.0

    # ------------------------------------------------------------------ the law
    def _law(self, dt, length, rate, current, s, v, vp, vpp):
        m = self.model
        a1, a2, a3, p1, p2, p3 = self.a1, self.a2, self.a3, self.p1, self.p2, self.p3
        mass = self._active_mass
        a = self.profile.path_slope
        d = m.reel_diameter(length)
        dp = m.reel_diameter_derivative(length)
        c = 2.0 * d * dp                      # d(D^2)/dL
        r = dp / d
        rp = -c * dp / d ** 3
        inertia = m.reel_inertia(length)
        inertia_p = m.reel_inertia_derivative(length)
        i_eff = m.effective_inertia(length, mass)
        i_eff_p = m.effective_inertia_derivative(length, mass)
        k_t = m.torque_gain
        lam_g_m = m.gravity * mass / m.capstan_factor
        b = 0.5 * d * k_t / i_eff
        bp = 0.5 * k_t * (dp * i_eff - d * i_eff_p) / (i_eff * i_eff)
        r_e = inertia * r / i_eff
        r_e_p = (inertia_p * r + inertia * rp) / i_eff - inertia * r * i_eff_p / (i_eff * i_eff)
        load = 0.25 * d * d * lam_g_m / i_eff
        load_p = 0.25 * lam_g_m * (c * i_eff - d * d * i_eff_p) / (i_eff * i_eff)

        path = self.profile.path(s)
        z1 = length - path
        alpha1 = a * v + a1 * z1
        z2 = rate - alpha1
        alpha1_dot = a1 * (rate - a * v) + a * vp * v
        # partial derivatives of alpha1_dot and z's w.r.t. s
        z2_s = -a * vp + a1 * a
        alpha1_dot_s = -a1 * a * vp + a * (vpp * v + vp * vp)
        if self.law == 'derived':
            n2 = a2 * z2 - (p1 / p2) * z1 - r_e * rate * rate + load + alpha1_dot
            n2_l = -a2 * a1 - p1 / p2 - r_e_p * rate * rate + load_p
            n2_ld = a2 - 2.0 * r_e * rate + a1
            n2_s = a2 * z2_s + (p1 / p2) * a + alpha1_dot_s
            alpha2 = n2 / b
            alpha2_l = n2_l / b - n2 * bp / (b * b)
            alpha2_ld = n2_ld / b
            alpha2_s = n2_s / b
        else:
            gain = 2.0 * i_eff / d
            gain_p = 2.0 * (i_eff_p * d - i_eff * dp) / (d * d)
            k2 = a2 - p1 / p2
            n2 = k2 * z2 - (r / k_t) * rate * rate + alpha1_dot
            n2_l = -k2 * a1 - (rp / k_t) * rate * rate
            n2_ld = k2 - 2.0 * (r / k_t) * rate + a1
            n2_s = k2 * z2_s + alpha1_dot_s
            alpha2 = gain * n2
            alpha2_l = gain_p * n2 + gain * n2_l
            alpha2_ld = gain * n2_ld
            alpha2_s = gain * n2_s
        lddot_model = r_e * rate * rate + b * current - load
        alpha2_dot = alpha2_l * rate + alpha2_ld * lddot_model + alpha2_s * v
        z3 = current - alpha2
        k_e = m.back_emf_gain(length)
        r_a = m.armature_resistance
        l_a = m.armature_inductance
        cross = -(p2 / p3) * b * z2
        if self.current_loop == 'continuous':
            voltage = r_a * current + k_e * rate + l_a * (alpha2_dot + a3 * z3 + cross)
        else:
            beta = math.exp(-r_a * dt / l_a)
            target = alpha2 + dt * (alpha2_dot + cross) + math.exp(a3 * dt) * z3
            voltage = k_e * rate + r_a * (target - beta * current) / (1.0 - beta)
        self.z1, self.z2, self.z3 = z1, z2, z3
        self.alpha1, self.alpha2 = alpha1, alpha2
        self.path_m = path
        self.path_error_m = z1
        self.wire_rate_reference_m_s = a * v
        self.speed_error_m_s = rate - a * v
        return voltage

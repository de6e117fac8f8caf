"""Manual-mode wire-speed loop of the winch: speed reference -> motor voltage.

Thesis silent (the lab's manual mode is a joystick speed command, Sec. 1.1/5.1).  Design
from the winch model (eq. 3.42, ERRATA 27-28): in steady state V = R_a i + k_e(L) Ldot,
so the loop is a model feed-forward plus a PI on the wire-rate error with anti-windup::

    Ldot_ref = -speed_reference          (message convention: positive = paying out)
    e        = Ldot_ref - Ldot           [m/s]
    V        = k_e(L) Ldot_ref + R_a i_f + k_p e + x_i,    x_i' = k_i e
    V_out    = clip(V, +-voltage_limit)

i_f is the measured current low-pass filtered (``current_filter_s``), which carries the
load's holding current without knowing the load.  Anti-windup: the integrator is frozen
while the output saturates in the direction of the error, and it is clamped to
+-voltage_limit.  With the thesis' code back-EMF (k_e ~ 0, no speed limit, ERRATA 28) the
current feed-forward would be a positive feedback (i ~ V/R_a): it is off by default
for that model (``current_feedforward``) and the PI does all the work.
"""

import math


class SpeedLoop:
    """PI wire-speed controller with model feed-forward and anti-windup.

    Units: m/s, V, A, s.  :param model: :class:`WinchModel` of the winch
    :param kp_v_per_m_s: proportional gain [V/(m/s)] (>= 0)
    :param ki_v_per_m: integral gain [V/m] (>= 0)
    :param current_filter_s: time constant of the current feed-forward filter [s] (> 0)
    :param voltage_limit_v: output limit [V] (> 0), default the model's 24 V
    :param current_feedforward: add R_a i_f; default True for the physical back-EMF only
    """

    def __init__(self, model, kp_v_per_m_s=20.0, ki_v_per_m=200.0, current_filter_s=0.01,
                 voltage_limit_v=None, current_feedforward=None):
        """Validate the gains; start with zero integrator."""
        self.model = model
        if current_feedforward is None:
            current_feedforward = model.back_emf_model == 'physical'
        self.current_feedforward = bool(current_feedforward)
        self.set_gains(kp_v_per_m_s=kp_v_per_m_s, ki_v_per_m=ki_v_per_m,
                       current_filter_s=current_filter_s,
                       voltage_limit_v=model.voltage_limit_v if voltage_limit_v is None
                       else voltage_limit_v)
        self.reset()

    def set_gains(self, **gains):
        """Set kp_v_per_m_s, ki_v_per_m (>= 0), current_filter_s, voltage_limit_v (> 0)."""
        rules = {'kp_v_per_m_s': (lambda x: x >= 0.0, 'must be >= 0'),
                 'ki_v_per_m': (lambda x: x >= 0.0, 'must be >= 0'),
                 'current_filter_s': (lambda x: x > 0.0, 'must be > 0 s'),
                 'voltage_limit_v': (lambda x: x > 0.0, 'must be > 0 V')}
        unknown = set(gains) - set(rules)
        if unknown:
            raise ValueError('unknown speed-loop setting(s) %s' % sorted(unknown))
        checked = {}
        for key, value in gains.items():
            value = float(value)
            cond, reason = rules[key]
            if not math.isfinite(value) or not cond(value):
                raise ValueError('%s %s, got %r' % (key, reason, value))
            checked[key] = value
        for key, value in checked.items():
            setattr(self, key, value)

    def reset(self, current_a=0.0):
        """Clear the integrator; start the current filter at current_a [A]."""
        self.integrator_v = 0.0
        self._current_f = float(current_a)
        self.voltage_v = 0.0
        self.voltage_unclipped_v = 0.0
        self.saturated = False
        self.speed_error_m_s = 0.0

    def step(self, dt, speed_reference_m_s, wire_on_reel_m, wire_rate_m_s, current_a):
        """Return the voltage [V] for one sample of dt [s].

        :param speed_reference_m_s: wire speed reference, positive = paying out [m/s]
        :param wire_on_reel_m: L [m]; :param wire_rate_m_s: measured Ldot [m/s];
        :param current_a: measured current [A]
        """
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError('dt must be finite and > 0 s, got %r' % (dt,))
        for name, val in (('speed_reference_m_s', speed_reference_m_s),
                          ('wire_on_reel_m', wire_on_reel_m), ('wire_rate_m_s', wire_rate_m_s),
                          ('current_a', current_a)):
            if not math.isfinite(val):
                raise ValueError('%s must be finite, got %r' % (name, val))
        rate_ref = -speed_reference_m_s
        error = rate_ref - wire_rate_m_s
        self._current_f += dt / (self.current_filter_s + dt) * (current_a - self._current_f)
        model = self.model
        feedforward = (model.back_emf_gain(wire_on_reel_m) * rate_ref
                       + (model.armature_resistance * self._current_f
                          if self.current_feedforward else 0.0))
        voltage = feedforward + self.kp_v_per_m_s * error + self.integrator_v
        limit = self.voltage_limit_v
        clipped = min(max(voltage, -limit), limit)
        self.saturated = clipped != voltage
        if not (self.saturated and (voltage - clipped) * error > 0.0):
            self.integrator_v += self.ki_v_per_m * error * dt
            self.integrator_v = min(max(self.integrator_v, -limit), limit)
        self.voltage_v = clipped
        self.voltage_unclipped_v = voltage
        self.speed_error_m_s = error
        return clipped

"""In-process closed-loop simulation of the winch with a controller (ROS-free, for tests/studies).

The plant is a :class:`crane_description.winch_model.WinchModel` integrated with its
stable exponential step (:meth:`WinchModel.step`) at ``plant_substeps`` sub-steps per
control sample; the controller's voltage is held over the sample (zero-order hold).

Ground contact (touchdown): the load starts ``ground_distance_m`` above a surface.  It
touches down when the paid-out wire L_start - L reaches that distance; from then on the
wire is slack and the plant's load mass is 0 (eq. 3.42 with m_L = 0), until the wire is
reeled in above the contact level again.  The touchdown speed is the wire speed
(-Ldot, paying out) at the first contact, interpolated within the sub-step.
"""

import math

import numpy as np


class LandingResult:
    """Recorded closed-loop run: arrays ``t, L, Ldot, i, V, s, z1, speed_error, load`` and scalars.

    Scalars: ``touchdown_time_s`` / ``touchdown_speed_m_s`` (None if no contact),
    ``detected_time_s`` (controller's touchdown detection, None if none),
    ``landed_time_s`` (controller entered 'landed'), ``max_abs_voltage_v``.
    """

    def __init__(self, rows, touchdown, detected, landed):
        """Pack the recorded rows (list of tuples) into arrays."""
        arr = np.array(rows, dtype=float).reshape(-1, 9)
        (self.t, self.L, self.Ldot, self.i, self.V, self.s, self.z1, self.speed_error,
         self.load) = arr.T
        self.touchdown_time_s, self.touchdown_speed_m_s = touchdown
        self.detected_time_s = detected
        self.landed_time_s = landed
        self.max_abs_voltage_v = float(np.max(np.abs(self.V))) if len(self.V) else 0.0


def simulate_landing(plant, controller, load_mass_kg, initial_wire_m, duration_s, dt_s=1e-3,
                     plant_substeps=3, ground_distance_m=None, initial_rate_m_s=0.0,
                     initial_current_a=None, settle_after_landed_s=1.0, record_every=1,
                     plant_load_fn=None):
    """Run the controller on the plant; return a :class:`LandingResult`.

    :param plant: WinchModel of the true winch; :param controller: an object with
        ``step(dt, L, Ldot, i) -> V`` and attributes ``s, z1, speed_error_m_s, phase,
        touchdown_detected`` (e.g. a reset :class:`SoftLandingController`)
    :param load_mass_kg: true load [kg]; :param initial_wire_m: L at t = 0 [m]
    :param duration_s: maximum simulated time [s]; :param dt_s: control period [s]
    :param plant_substeps: plant steps per control period
    :param ground_distance_m: surface this far below the load's start [m], None = none
    :param initial_current_a: i(0) [A]; default the holding current (load hanging at rest)
    :param settle_after_landed_s: stop this long after the controller entered 'landed'
    :param plant_load_fn: optional f(t, L) -> load mass [kg] overriding the ground model
    """
    if dt_s <= 0.0 or plant_substeps < 1 or duration_s <= 0.0:
        raise ValueError('need dt_s > 0, plant_substeps >= 1, duration_s > 0')
    length = float(initial_wire_m)
    rate = float(initial_rate_m_s)
    current = (plant.holding_current(length, load_mass_kg) if initial_current_a is None
               else float(initial_current_a))
    contact_level = None if ground_distance_m is None else length - float(ground_distance_m)
    h = dt_s / plant_substeps
    steps = int(math.ceil(duration_s / dt_s - 1e-9))
    rows = []
    touchdown = (None, None)
    detected = None
    landed = None
    t = 0.0
    mass = load_mass_kg
    for k in range(steps):
        voltage = controller.step(dt_s, length, rate, current)
        if detected is None and getattr(controller, 'touchdown_detected', False):
            detected = t
        if landed is None and getattr(controller, 'phase', None) == 'landed':
            landed = t
        if k % record_every == 0:
            rows.append((t, length, rate, current, voltage, controller.s, controller.z1,
                         controller.speed_error_m_s, mass))
        for _ in range(plant_substeps):
            if plant_load_fn is not None:
                mass = plant_load_fn(t, length)
            elif contact_level is not None and length <= contact_level:
                mass = 0.0
            else:
                mass = load_mass_kg
            prev_length, prev_rate = length, rate
            length, rate, current = plant.step(length, rate, current, voltage, mass, h)
            if (contact_level is not None and touchdown[0] is None
                    and prev_length > contact_level >= length):
                frac = (prev_length - contact_level) / max(prev_length - length, 1e-15)
                touchdown = (t + frac * h, -(prev_rate + frac * (rate - prev_rate)))
            t += h
        if landed is not None and t >= landed + settle_after_landed_s:
            break
    rows.append((t, length, rate, current, controller.voltage_v, controller.s, controller.z1,
                 controller.speed_error_m_s, mass))
    return LandingResult(rows, touchdown, detected, landed)

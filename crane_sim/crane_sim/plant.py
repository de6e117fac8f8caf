"""The simulated crane lab: crane, actuators, winch, load and lab I/O (ROS-free core).

The :class:`Plant` stands in for the lab hardware behind the ``io/*`` topics
(DESIGN.md): it takes the actuator current setpoints and the winch command of the
lab PLC and returns what the PLC reads back every cycle (raw ADC counts, stop
sensors, winch feedback), plus ground truth for tests and plots.

One implementation serves both presets (ERRATA.md).  The models, each in its module:

* **Crane** (thesis §3.1, eq. 3.19 with 3.22 and 3.27):
  ``D q'' + C q' + G = tau_L(m_L) + Q u`` from
  :class:`crane_description.crane_model.CraneModel` (``dynamics_terms_scalar``),
  integrated with classical RK4 at ``physics_dt`` (1 ms), the actuator force ``u``
  held over the step; a crane at rest and held is not integrated again
  (:mod:`crane_sim.integrator`).
* **Actuators** (Table 4.2, App. A.2, §6.2) from
  :class:`crane_description.actuators.ActuatorModel`: the current setpoint is clamped
  to +-``current_limit_a`` (7 A, the ESCON modules), the motor current controllers are
  taken as ideal (the current follows its setpoint within one PLC cycle), force =
  ``current_to_force`` (:meth:`Plant.set_actuator_currents`); lead-screw friction in
  every RK4 stage, with the inertial coupling a held drive takes from the other arm
  (:mod:`crane_sim.contact`).
* **End stops** (Table 4.3): one-sided spring-dampers past the joint limits inside the
  RK4 stages and an inelastic backstop ``max_stop_penetration_rad`` past each limit
  (:mod:`crane_sim.contact`).
* **Winch** (§3.2, eq. 3.42) from :class:`crane_description.winch_model.WinchModel`:
  brake, voltage and speed modes, the speed mode the DEC motor controller's PI loop
  (§5.1.2) (:mod:`crane_sim.winch_drive`).
* **Load**: a point mass hanging vertically below the tip on the paid-out wire; it
  lands on ``ground_height`` and lifts off again (:mod:`crane_sim.load`).
* **Lab I/O**: the emulated gyros, accelerometers and ADC (Tables 5.1, 5.2, eq. 5.1),
  the stop sensors (§5.1.3) and ground truth (:mod:`crane_sim.readouts`,
  :mod:`crane_sim.sensor_emulation`).

:class:`Plant` holds one state; the modules above are mixins on it, so that the hot
path (``step``) stays scalar Python on the plant's own attributes.

Sign conventions: joint names and signs of DESIGN.md (theta2 > 0 raises the lower
arm, theta3 relative to the lower arm); frame 0 z up (ERRATA 6); positive actuator
current extends the actuator (the force direction per joint comes from
``ActuatorModel.current_to_force`` and ``Q``); winch: ``wire_on_reel`` L, ``Ldot`` > 0
reels in, positive voltage reels in, ``wire_speed`` = -Ldot (> 0 pays out).

Units: SI, radians; ADC counts are int16.
"""

import copy
import math

from crane_description.actuators import ActuatorModel
from crane_description.crane_model import CraneModel
from crane_description.parameters import load_parameters
from crane_description.winch_model import WinchModel

from crane_sim.contact import ContactMixin
from crane_sim.conventions import (finite, JOINT_NAMES, vector3, WINCH_MODE_BRAKE,
                                   WINCH_MODE_SPEED, WINCH_MODE_VOLTAGE, WINCH_MODES)
from crane_sim.integrator import IntegratorMixin
from crane_sim.load import HangingLoadMixin
from crane_sim.readouts import LabReadoutsMixin
from crane_sim.sensor_emulation import SensorEmulator
from crane_sim.winch_drive import WinchDriveMixin, WinchSpeedLoop

__all__ = ('DEFAULT_HANGING_LENGTH_M', 'DEFAULT_INITIAL_POSITIONS', 'JOINT_NAMES', 'Plant',
           'WINCH_MODE_BRAKE', 'WINCH_MODE_SPEED', 'WINCH_MODE_VOLTAGE', 'WINCH_MODES',
           'WinchSpeedLoop')

DEFAULT_INITIAL_POSITIONS = (0.0, math.pi / 4.0, -math.pi / 4.0)
"""Start pose [rad]: App. A.2 q0 = [0, 45 deg, -45 deg] (DESIGN.md)."""

DEFAULT_HANGING_LENGTH_M = 0.5
"""Default wire below the tip [m] when no initial wire on reel is given (§6.2.2)."""


class Plant(IntegratorMixin, ContactMixin, WinchDriveMixin, HangingLoadMixin,
            LabReadoutsMixin):
    """Crane + actuators + winch + load + lab I/O, stepped in whole physics steps.

    :param params: ``load_parameters(...)`` dict, a preset name (``'lab'``,
        ``'thesis'``) or a crane-parameter YAML path.
    :param load_mass_kg: true load [kg], >= 0 (0 = no load).
    :param initial_positions: [theta1, theta2, theta3] at rest [rad], inside the
        joint limits (clipped onto them if outside by less than 1e-9 rad).
    :param initial_wire_on_reel: wire on the reel L(0) [m] in [0, wire_length];
        None = ``wire_length - 0.5`` (load 0.5 m below the tip, §6.2.2).
    :param ground_height: z of the landing surface in frame 0 [m].
    :param seed: seed of the sensor noise (numpy Generator).
    :param physics_dt: physics step [s], in (0, 0.01].
    :param noise_scale: multiplies every sensor noise std (0 = noise free, 1 = lab).
    :param max_stop_penetration_rad: backstop of the spring-damper end stops: a
        joint never goes further past its limit [rad], > 0.
    :param winch_speed_kp: speed-mode proportional gain [V/(m/s)].
    :param winch_speed_ki: speed-mode integral gain [V/m].
    :raises ValueError: invalid argument (precise message).
    """

    def __init__(self, params='lab', load_mass_kg=0.0,
                 initial_positions=DEFAULT_INITIAL_POSITIONS, initial_wire_on_reel=None,
                 ground_height=0.0, seed=0, physics_dt=1e-3, noise_scale=1.0,
                 winch_speed_kp=40.0, winch_speed_ki=800.0, max_stop_penetration_rad=0.05):
        params = self._resolve_params(params)
        self._init_models(params, seed, noise_scale)
        self._physics_dt = None
        self._time_offset_s = 0.0      # time at the last physics_dt change [s]
        self._step_offset = 0          # step_count at the last physics_dt change
        self.physics_dt = physics_dt
        self.max_stop_penetration_rad = finite('max_stop_penetration_rad',
                                               max_stop_penetration_rad)
        if self.max_stop_penetration_rad <= 0.0:
            raise ValueError('max_stop_penetration_rad must be > 0, got %r'
                             % max_stop_penetration_rad)
        self.speed_loop = WinchSpeedLoop(self.winch, winch_speed_kp, winch_speed_ki)
        self._init_contact()
        self._init_stop_sensors()
        self.load_mass_kg = 0.0
        self.set_load_mass(load_mass_kg)
        self.ground_height = finite('ground_height', ground_height)
        q0 = self._initial_pose(initial_positions)
        wire0 = self._initial_wire(initial_wire_on_reel)
        self._init_state(q0, wire0)
        self._update_load(initial=True)

    @staticmethod
    def _resolve_params(params):
        """Return the parameter dict of ``params`` (a dict, a preset name or a YAML path)."""
        if isinstance(params, str):
            params = load_parameters(params)
        if not isinstance(params, dict):
            raise ValueError('params must be a load_parameters() dict or a preset name/path, '
                             'got %r' % (params,))
        return params

    def _init_models(self, params, seed, noise_scale):
        """Build the crane, actuator, winch and sensor models and cache their constants."""
        self.params = params
        self.crane = CraneModel(params)
        self.actuators = ActuatorModel(params)
        self.winch = WinchModel(params)
        self.gravity_m_s2 = float(self.crane.g)
        self.sensors = SensorEmulator(params.get('sensors'), gravity_m_s2=self.gravity_m_s2,
                                      seed=seed, noise_scale=finite('noise_scale', noise_scale))
        if noise_scale < 0.0:
            raise ValueError('noise_scale must be >= 0, got %r' % noise_scale)
        geometry = self.crane.geometry
        self._tip_geometry = (geometry['h'], geometry['L1'], geometry['L2'])
        self._com_geometry = (geometry['L1'], geometry['k'], geometry['n'])
        self.current_limit_a = float(self.actuators.current_limit_a)
        self._force_per_ampere = tuple(map(float, self.actuators.force_per_ampere))

    def _initial_pose(self, initial_positions):
        """Return the start pose [rad], clipped onto the joint limits within 1e-9 rad."""
        q0 = vector3('initial_positions', initial_positions)
        for j in range(3):
            low, high = self.lower_limits[j], self.upper_limits[j]
            if q0[j] < low - 1e-9 or q0[j] > high + 1e-9:
                raise ValueError('initial_positions[%s] = %.6g rad outside the joint limits '
                                 '[%.6g, %.6g] rad (Table 4.3)'
                                 % (JOINT_NAMES[j], q0[j], low, high))
            q0[j] = min(max(q0[j], low), high)
        return q0

    def _initial_wire(self, initial_wire_on_reel):
        """Return L(0) [m] in [0, wire_length]; None = the load 0.5 m below the tip."""
        wire_length = self.winch.wire_length_m
        if initial_wire_on_reel is None:
            initial_wire_on_reel = wire_length - DEFAULT_HANGING_LENGTH_M
        wire0 = finite('initial_wire_on_reel', initial_wire_on_reel)
        if not 0.0 <= wire0 <= wire_length:
            raise ValueError('initial_wire_on_reel must be in [0, %g] m, got %r'
                             % (wire_length, wire0))
        return wire0

    def _init_state(self, q0, wire0):
        """Set the dynamic state: at rest at ``q0``, ``wire0`` on the reel, braked."""
        self.step_count = 0
        self.q = q0
        self.dq = [0.0, 0.0, 0.0]
        self.ddq = [0.0, 0.0, 0.0]
        self.wire_on_reel = wire0
        self.wire_rate = 0.0          # Ldot [m/s], > 0 reels in
        self.wire_accel = 0.0         # Lddot over the last step [m/s^2]
        self.motor_current = 0.0      # armature current [A]
        self.motor_voltage = 0.0      # applied voltage [V]
        self.currents_cmd = [0.0, 0.0, 0.0]
        self.actuator_force = [0.0, 0.0, 0.0]   # motor force (after the current limit)
        self.friction = [0.0, 0.0, 0.0]
        self.axial_load = [0.0, 0.0, 0.0]
        self.winch_mode = WINCH_MODE_BRAKE
        self.winch_voltage_cmd = 0.0
        self.winch_speed_cmd = 0.0
        self.landed = False
        self.touchdown_speed = None   # [m/s] > 0 downwards, of the last touchdown
        self.touchdown_time = None    # [s]
        self.touchdown_count = 0
        self._landed_position = [0.0, 0.0, 0.0]
        self._last_sample_time = None
        self._frozen = None           # (force, mass, q, tip, terms): found at rest, held

    def set_load_mass(self, load_mass_kg):
        """Set the true load [kg] (>= 0); takes effect at the next step."""
        mass = finite('load_mass_kg', load_mass_kg)
        if mass < 0.0:
            raise ValueError('load_mass_kg must be >= 0, got %r' % mass)
        self.load_mass_kg = mass

    def set_ground_height(self, ground_height):
        """Set z of the landing surface [m]."""
        self.ground_height = finite('ground_height', ground_height)

    def set_actuator_currents(self, currents_a):
        """Set the current setpoints [A] of (base, lower, upper); clamped to +-limit.

        :raises ValueError: not 3 finite numbers (the previous setpoints stay).
        """
        c0, c1, c2 = vector3('actuator currents', currents_a)
        limit = self.current_limit_a
        c0 = min(max(c0, -limit), limit)
        c1 = min(max(c1, -limit), limit)
        c2 = min(max(c2, -limit), limit)
        k0, k1, k2 = self._force_per_ampere     # ActuatorModel.current_to_force, in floats
        self.currents_cmd = [c0, c1, c2]
        self.actuator_force = [k0 * c0, k1 * c1, k2 * c2]

    def hold(self):
        """Zero the currents and engage the brake (estop / command timeout)."""
        self.set_actuator_currents((0.0, 0.0, 0.0))
        self.set_winch_command(WINCH_MODE_BRAKE)

    _STATE_FIELDS = ('step_count', 'q', 'dq', 'ddq', 'wire_on_reel', 'wire_rate', 'wire_accel',
                     'motor_current', 'motor_voltage', 'currents_cmd', 'actuator_force',
                     'friction', 'winch_mode', 'winch_voltage_cmd', 'winch_speed_cmd',
                     'landed', 'touchdown_speed', 'touchdown_time', 'touchdown_count',
                     '_landed_position', 'axial_load', 'load_mass_kg', 'ground_height',
                     '_last_sample_time', '_physics_dt', '_time_offset_s', '_step_offset')

    def snapshot(self):
        """Return a copy of the whole dynamic state (incl. sensor biases and RNG)."""
        state = {name: copy.copy(getattr(self, name)) for name in self._STATE_FIELDS}
        state['speed_loop_integral'] = self.speed_loop.integral_v
        state['sensors'] = copy.deepcopy(self.sensors)
        return state

    def restore(self, state):
        """Restore a :meth:`snapshot` (the snapshot stays reusable)."""
        for name in self._STATE_FIELDS:
            setattr(self, name, copy.copy(state[name]))
        self.speed_loop.integral_v = state['speed_loop_integral']
        self._frozen = None
        self.sensors = copy.deepcopy(state['sensors'])

"""The simulated crane lab: crane, actuators, winch, load and lab I/O (ROS-free core).

The :class:`Plant` stands in for the lab hardware behind the ``io/*`` topics
(DESIGN.md): it takes the actuator current setpoints and the winch command of the
lab PLC and returns what the PLC reads back every cycle (raw ADC counts, stop
sensors, winch feedback), plus ground truth for tests and plots.

Models (one implementation for both presets, ERRATA.md):

* **Crane** (thesis §3.1, eq. 3.19 with 3.22 and 3.27):
  ``D q'' + C q' + G = tau_L(m_L) + Q u`` from
  :class:`crane_description.crane_model.CraneModel` (``forward_dynamics_scalar``),
  integrated with classical RK4 at ``physics_dt`` (1 ms), the actuator force ``u``
  held constant over the step.
* **Actuators** (Table 4.2, App. A.2, §6.2) from
  :class:`crane_description.actuators.ActuatorModel`: the current setpoint is clamped
  to +-``current_limit_a`` (7 A, the ESCON modules), the motor current controllers are
  taken as ideal (the current follows its setpoint within one PLC cycle), force =
  ``current_to_force``; friction from ``friction_force(actuator_speed, applied_force)``
  (direction-dependent static/dynamic friction and self-locking in ``lab``, zero in
  ``thesis``), evaluated at the start of each physics step.  An actuator that sticks
  (|speed| below the stick band and the friction law cancelling the applied force) is
  held at rest by a velocity projection, so the stiff stick/slip law never drives the
  explicit integrator unstable.
* **End stops** at the joint limits (Table 4.3): an inelastic contact.  When a joint
  reaches its limit it is put back on the limit and its velocity into the stop is
  removed by an impulse along ``D^-1 e_j`` (the other arm joint takes the reaction,
  momentum consistent); while the arm is pressed against the stop the same projection
  every step gives the constrained dynamics.  Unconditionally stable at 1 ms.
* **Stop sensors** (§5.1.3): ``<joint>/lower_stop`` / ``<joint>/upper_stop`` switch
  on ``stop_sensor_margin_rad`` before the hard stop (the inductive sensors see the
  actuator approaching its end).
* **Winch** (§3.2, eq. 3.42) from :class:`crane_description.winch_model.WinchModel`:
  ``WinchModel.step`` (exact exponential of the stiff current/speed pair, wire on the
  reel kept in [0, wire_length]).  Modes as crane_msgs/WinchCommand: 0 brake (reel
  locked, motor off, armature current decays), 1 voltage (clamped to
  +-``voltage_limit_v``), 2 speed: the DEC motor controller's own speed loop, modelled
  as back-EMF feed-forward plus a PI on the wire rate with anti-windup (§5.1.2).
* **Load** (thesis silent beyond eq. 3.20): a point mass hanging vertically below the
  crane tip on the paid-out wire (no swing yet)::

      hanging_length = wire_length - wire_on_reel       [m]
      load = tip - (0, 0, hanging_length)               (inertial frame 0, z up)

  While it hangs, its mass loads the crane tip (tau_L, eq. 3.22) and the winch.  When
  its z reaches ``ground_height`` it lands: it stays where it touched down, the wire
  goes slack (load mass seen by crane and winch -> 0), and the touchdown speed
  (downward speed of the load at contact [m/s], > 0) is recorded.  When the wire is
  reeled in until the load would be above the ground it lifts off again.  The load is
  a separate state so that a swinging pendulum can replace ``_update_load`` later.

Sign conventions: joint names and signs of DESIGN.md (theta2 > 0 raises the lower
arm, theta3 relative to the lower arm); frame 0 z up (ERRATA 6); positive actuator
current extends the actuator (the force direction per joint comes from
``ActuatorModel.current_to_force`` and ``Q``); winch: ``wire_on_reel`` L, ``Ldot`` > 0
reels in, positive voltage reels in, ``wire_speed`` = -Ldot (> 0 pays out).

Units: SI, radians; ADC counts are int16.  The hot path (``step``) is scalar Python.
"""

import copy
import math

from crane_description.actuators import ActuatorModel
from crane_description.crane_model import CraneModel
from crane_description.kinematics import body_rotation
from crane_description.parameters import load_parameters
from crane_description.winch_model import WinchModel

from crane_sim.sensor_emulation import SensorEmulator

JOINT_NAMES = ('base_joint', 'lower_arm_joint', 'upper_arm_joint')
"""Joint names (DESIGN.md), the order of every 3-vector here."""

WINCH_MODE_BRAKE = 0
WINCH_MODE_VOLTAGE = 1
WINCH_MODE_SPEED = 2
WINCH_MODES = (WINCH_MODE_BRAKE, WINCH_MODE_VOLTAGE, WINCH_MODE_SPEED)
"""Winch command modes, the crane_msgs/WinchCommand MODE_* constants."""

DEFAULT_INITIAL_POSITIONS = (0.0, math.pi / 4.0, -math.pi / 4.0)
"""Start pose [rad]: App. A.2 q0 = [0, 45 deg, -45 deg] (DESIGN.md)."""

DEFAULT_HANGING_LENGTH_M = 0.5
"""Default wire below the tip [m] when no initial wire on reel is given (§6.2.2)."""


def _finite(name, value):
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError('%s must be a number, got %r' % (name, value)) from None
    if not math.isfinite(value):
        raise ValueError('%s must be finite, got %r' % (name, value))
    return value


def _vector3(name, values):
    try:
        values = list(map(float, values))
    except (TypeError, ValueError):
        raise ValueError('%s must be 3 numbers, got %r' % (name, values)) from None
    if len(values) != 3:
        raise ValueError('%s must have 3 elements (%s), got %d'
                         % (name, ', '.join(JOINT_NAMES), len(values)))
    if not math.isfinite(values[0] + values[1] + values[2]):   # one of them, or overflow
        for joint, value in zip(JOINT_NAMES, values):
            if not math.isfinite(value):
                raise ValueError('%s[%s] must be finite, got %r' % (name, joint, value))
    return values


class WinchSpeedLoop:
    """The winch motor controller's speed mode (DEC 50/5, §5.1.2): feed-forward + PI.

    ``V = k_e(L) Ldot_ref + R_a i_hold(L, m) + kp (Ldot_ref - Ldot) + xi``,
    ``xi' = ki (Ldot_ref - Ldot)``, V clamped to +-voltage_limit; xi stops integrating
    while V is clamped in the direction of the error (anti-windup).  The feed-forward
    uses the model's back-EMF gain and holding current (the real controller is tuned
    to its motor the same way).  ``Ldot_ref = -speed`` (speed > 0 pays out).

    :param winch: WinchModel.
    :param kp_v_per_m_s: proportional gain [V/(m/s)], >= 0.
    :param ki_v_per_m: integral gain [V/m], >= 0.
    """

    def __init__(self, winch, kp_v_per_m_s=40.0, ki_v_per_m=800.0):
        self.winch = winch
        self.kp = _finite('speed loop kp', kp_v_per_m_s)
        self.ki = _finite('speed loop ki', ki_v_per_m)
        if self.kp < 0.0 or self.ki < 0.0:
            raise ValueError('speed loop gains must be >= 0, got kp=%r ki=%r' % (self.kp, self.ki))
        self.integral_v = 0.0

    def reset(self):
        """Clear the integral state (on entering speed mode)."""
        self.integral_v = 0.0

    def voltage(self, wire_rate_ref_m_s, wire_on_reel_m, wire_rate_m_s, load_mass_kg, dt):
        """Return the motor voltage [V] for one step of ``dt`` [s]."""
        winch = self.winch
        limit = winch.voltage_limit_v
        error = wire_rate_ref_m_s - wire_rate_m_s
        feed_forward = (winch.back_emf_gain(wire_on_reel_m) * wire_rate_ref_m_s
                        + winch.armature_resistance
                        * winch.holding_current(wire_on_reel_m, load_mass_kg))
        unclamped = feed_forward + self.kp * error + self.integral_v
        if unclamped > limit:
            if error < 0.0:
                self.integral_v += self.ki * error * dt
            return limit
        if unclamped < -limit:
            if error > 0.0:
                self.integral_v += self.ki * error * dt
            return -limit
        self.integral_v += self.ki * error * dt
        return unclamped


class Plant:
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
        if isinstance(params, str):
            params = load_parameters(params)
        if not isinstance(params, dict):
            raise ValueError('params must be a load_parameters() dict or a preset name/path, '
                             'got %r' % (params,))
        self.params = params
        self.crane = CraneModel(params)
        self.actuators = ActuatorModel(params)
        self.winch = WinchModel(params)
        self.gravity_m_s2 = float(self.crane.g)
        self.sensors = SensorEmulator(params.get('sensors'), gravity_m_s2=self.gravity_m_s2,
                                      seed=seed, noise_scale=_finite('noise_scale', noise_scale))
        if noise_scale < 0.0:
            raise ValueError('noise_scale must be >= 0, got %r' % noise_scale)
        self._physics_dt = None
        self._time_offset_s = 0.0      # time at the last physics_dt change [s]
        self._step_offset = 0          # step_count at the last physics_dt change
        self.physics_dt = physics_dt
        self.max_stop_penetration_rad = _finite('max_stop_penetration_rad',
                                                max_stop_penetration_rad)
        if self.max_stop_penetration_rad <= 0.0:
            raise ValueError('max_stop_penetration_rad must be > 0, got %r'
                             % max_stop_penetration_rad)
        self.speed_loop = WinchSpeedLoop(self.winch, winch_speed_kp, winch_speed_ki)

        crane = self.crane
        self.lower_limits = [float(v) for v in crane.joint_lower_limits]
        self.upper_limits = [float(v) for v in crane.joint_upper_limits]
        self.stop_sensor_distance_rad = [float(v) for v in crane.stop_sensor_distance]
        self._stops = tuple(zip(self.lower_limits, self.upper_limits,
                                [float(v) for v in crane.end_stop_stiffness],
                                [float(v) for v in crane.end_stop_damping]))
        self._limits_flat = (self.lower_limits[0], self.upper_limits[0], self.lower_limits[1],
                             self.upper_limits[1], self.lower_limits[2], self.upper_limits[2])
        geometry = crane.geometry
        self._tip_geometry = (geometry['h'], geometry['L1'], geometry['L2'])
        self._com_geometry = (geometry['L1'], geometry['k'], geometry['n'])
        self.current_limit_a = float(self.actuators.current_limit_a)
        self._force_per_ampere = tuple(map(float, self.actuators.force_per_ampere))
        self._terms = crane.dynamics_terms_scalar
        self._friction = self.actuators.friction_force_scalar
        self._friction_enabled = bool(self.actuators.friction_enabled)
        self._stick = tuple((float(self.actuators.friction['stick_speed'][j]),
                             float(self.actuators.friction['stick_damping'][j]))
                            for j in range(3))
        self._quiet = 1e-12
        """|dq| [rad/s] and |ddq| [rad/s^2] below which a crane counts as at rest."""
        self._held_quiet = 1e-6
        """|dq| [rad/s] below which a crane whose drives all stick counts as at rest.

        In the stick band a held drive's speed decays as exp(-c t / m) (c the stick
        damping, c/m 196-462 1/s in the lab preset): from 1e-6 rad/s on it would still
        travel about 5e-9 rad, and take 30-70 RK4 steps to get to 1e-12."""

        # stop sensors: the two linear actuators (§5.1.3); the base drive has none
        self.digital_channels = []
        self._stop_checks = []
        for j in (1, 2):
            for side, name in ((-1, 'lower_stop'), (+1, 'upper_stop')):
                self.digital_channels.append('%s/%s' % (JOINT_NAMES[j], name))
                self._stop_checks.append((j, side))

        self.load_mass_kg = 0.0
        self.set_load_mass(load_mass_kg)
        self.ground_height = _finite('ground_height', ground_height)

        q0 = _vector3('initial_positions', initial_positions)
        for j in range(3):
            low, high = self.lower_limits[j], self.upper_limits[j]
            if q0[j] < low - 1e-9 or q0[j] > high + 1e-9:
                raise ValueError('initial_positions[%s] = %.6g rad outside the joint limits '
                                 '[%.6g, %.6g] rad (Table 4.3)'
                                 % (JOINT_NAMES[j], q0[j], low, high))
            q0[j] = min(max(q0[j], low), high)
        wire_length = self.winch.wire_length_m
        if initial_wire_on_reel is None:
            initial_wire_on_reel = wire_length - DEFAULT_HANGING_LENGTH_M
        wire0 = _finite('initial_wire_on_reel', initial_wire_on_reel)
        if not 0.0 <= wire0 <= wire_length:
            raise ValueError('initial_wire_on_reel must be in [0, %g] m, got %r'
                             % (wire_length, wire0))

        # ---- state ----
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
        self._update_load(initial=True)

    # ------------------------------------------------------------------ set-up helpers
    @staticmethod
    def _check_dt(physics_dt):
        dt = _finite('physics_dt', physics_dt)
        if not 0.0 < dt <= 0.01:
            raise ValueError('physics_dt must be in (0, 0.01] s, got %r' % dt)
        return dt

    # ------------------------------------------------------------------ inputs
    @property
    def time(self):
        """Return the simulated time [s] (whole physics steps since the start).

        Steps taken before a change of :attr:`physics_dt` keep their old length: the time
        at the change is kept as an offset, so the clock never jumps (a run-time
        ``physics_dt`` change once rewound it to ``step_count * new_dt``, and the sensor
        emulation got a negative sample interval).
        """
        return self._time_offset_s + (self.step_count - self._step_offset) * self._physics_dt

    @property
    def physics_dt(self):
        """Return the physics step [s]."""
        return self._physics_dt

    @physics_dt.setter
    def physics_dt(self, value):
        dt = self._check_dt(value)
        if getattr(self, '_physics_dt', None) is not None:
            self._time_offset_s = self.time
            self._step_offset = self.step_count
        self._physics_dt = dt

    def set_load_mass(self, load_mass_kg):
        """Set the true load [kg] (>= 0); takes effect at the next step."""
        mass = _finite('load_mass_kg', load_mass_kg)
        if mass < 0.0:
            raise ValueError('load_mass_kg must be >= 0, got %r' % mass)
        self.load_mass_kg = mass

    def set_ground_height(self, ground_height):
        """Set z of the landing surface [m]."""
        self.ground_height = _finite('ground_height', ground_height)

    def set_actuator_currents(self, currents_a):
        """Set the current setpoints [A] of (base, lower, upper); clamped to +-limit.

        :raises ValueError: not 3 finite numbers (the previous setpoints stay).
        """
        c0, c1, c2 = _vector3('actuator currents', currents_a)
        limit = self.current_limit_a
        c0 = min(max(c0, -limit), limit)
        c1 = min(max(c1, -limit), limit)
        c2 = min(max(c2, -limit), limit)
        k0, k1, k2 = self._force_per_ampere     # ActuatorModel.current_to_force, in floats
        self.currents_cmd = [c0, c1, c2]
        self.actuator_force = [k0 * c0, k1 * c1, k2 * c2]

    def set_winch_command(self, mode, voltage=0.0, speed=0.0):
        """Set the winch command (crane_msgs/WinchCommand semantics).

        :param mode: 0 brake, 1 voltage, 2 speed.
        :param voltage: motor voltage [V] for mode 1 (> 0 reels in), clamped to the limit.
        :param speed: wire speed setpoint [m/s] for mode 2 (> 0 pays out).
        :raises ValueError: unknown mode or non-finite values (the previous command stays).
        """
        if isinstance(mode, bool) or int(mode) != mode or int(mode) not in WINCH_MODES:
            raise ValueError('winch mode must be one of %s (brake, voltage, speed), got %r'
                             % (WINCH_MODES, mode))
        voltage = _finite('winch voltage', voltage)
        speed = _finite('winch speed', speed)
        mode = int(mode)
        if mode == WINCH_MODE_SPEED and self.winch_mode != WINCH_MODE_SPEED:
            self.speed_loop.reset()
        limit = self.winch.voltage_limit_v
        self.winch_mode = mode
        self.winch_voltage_cmd = min(max(voltage, -limit), limit)
        self.winch_speed_cmd = speed

    def hold(self):
        """Zero the currents and engage the brake (estop / command timeout)."""
        self.set_actuator_currents((0.0, 0.0, 0.0))
        self.set_winch_command(WINCH_MODE_BRAKE)

    # ------------------------------------------------------------------ stepping
    def steps_per_period(self, period_s):
        """Return the whole number of physics steps in ``period_s`` [s].

        :raises ValueError: period not a positive multiple of physics_dt (to 1e-9).
        """
        period = _finite('period', period_s)
        steps = int(round(period / self.physics_dt))
        if steps < 1 or abs(steps * self.physics_dt - period) > 1e-9 * max(1.0, period):
            raise ValueError('period %r s is not a positive whole multiple of physics_dt %r s'
                             % (period, self.physics_dt))
        return steps

    def step(self, period_s):
        """Advance by ``period_s`` [s] (a whole number of physics steps).

        A crane that a step found at rest and held (``_physics_step``) is not integrated
        again while its forces, its state and its load mass stay those the rest was
        found for: such a step advances only the winch and the load.  Within a period
        only a touchdown or a lift-off (the load mass) can end that; a new force comes
        with the next period.
        """
        steps = self.steps_per_period(period_s)
        crane_mass = self._crane_mass
        winch_step = self._winch_step
        update_load = self._update_load
        k = 0
        while k < steps:
            frozen = self._frozen
            if not (frozen is not None and frozen[0] == self.actuator_force
                    and frozen[1] == crane_mass() and frozen[2] == self.q
                    and self.dq == [0.0, 0.0, 0.0]):
                self._physics_step()
                k += 1
                frozen = self._frozen
                if frozen is None:
                    continue
            # at rest and held: the tip has not moved either
            dt = self.physics_dt
            mass, tip = frozen[1], frozen[3]
            while k < steps and crane_mass() == mass:
                winch_step(dt)
                self.step_count += 1
                update_load(tip=tip)
                k += 1

    def _crane_mass(self):
        return 0.0 if self.landed else self.load_mass_kg

    def _stop_torque(self, j, position, velocity):
        """Return the hard-stop torque of joint j [N m] (one-sided spring-damper)."""
        low, high, stiffness, damping = self._stops[j]
        if position > high:
            return min(0.0, -stiffness * (position - high) - damping * velocity)
        if position < low:
            return max(0.0, -stiffness * (position - low) - damping * velocity)
        return 0.0

    def _accelerations(self, q1, q2, q3, dq1, dq2, dq3, mass, terms=None):
        """Return (ddq1, ddq2, ddq3) [rad/s^2] of eq. 3.19 with friction and end stops.

        u = motor force (held over the step) + friction of the state (per RK4 stage, so
        that a held actuator also resists the end-stop reaction of the other arm).
        ``terms``: the model terms of this very state if known (a crane at rest where
        the last step left it), else evaluated.  A stop acts only past its limit (where
        ``_stop_torque`` is not 0).

        Friction (``ActuatorModel.friction_force_scalar``, regularised Karnopp,
        actuators.py) needs the force a held actuator must resist.  Its ``axial_load``
        (the friction magnitude) is ``Q^-1 (tau_L - C q' - G)``; the ``applied_force`` is
        the motor force plus that load plus the end-stop reaction.  That is exact while
        both arm actuators are held.  When one arm slips and the other is held, the held
        one must also take the inertial coupling of the moving arm (D23): with ddq_j = 0,
        row j of eq. 3.19 gives the generalized force on joint j as
        ``r_j - D_jk r_k / D_kk``, with r the generalized forces without the held
        joint's friction.  Without this the coupling would drag the held arm through
        its stick band (the upper arm would sink while the lower arm moves).  The held
        screw carries that coupled load, so it is also its ``axial_load``: a
        self-locking screw (friction coefficients > 1) is never back-driven by it.
        The friction forces of the evaluation are kept in ``_stage_friction``.
        """
        if terms is None:
            terms = self._terms(q1, q2, q3, dq1, dq2, dq3, mass)
        d11, d22, d23, d33, cq1, cq2, cq3, g1, g2, g3, tl1, tl2, tl3, q22, q33 = terms
        force0, force1, force2 = self.actuator_force
        lim = self._limits_flat
        past1 = not (lim[0] <= q1 <= lim[1])
        past2 = not (lim[2] <= q2 <= lim[3])
        past3 = not (lim[4] <= q3 <= lim[5])
        stop1 = self._stop_torque(0, q1, dq1) if past1 else 0.0
        stop2 = self._stop_torque(1, q2, dq2) if past2 else 0.0
        stop3 = self._stop_torque(2, q3, dq3) if past3 else 0.0
        if self._friction_enabled:
            friction = self._friction
            axial1 = tl1 - cq1 - g1
            axial2 = (tl2 - cq2 - g2) / q22
            axial3 = (tl3 - cq3 - g3) / q33
            # generalized forces on the joints without friction (motor, load, gravity, stops)
            r1 = force0 + axial1
            r2 = q22 * (force1 + axial2)
            r3 = q33 * (force2 + axial3)
            if past1:
                r1 += stop1
            if past2:
                r2 += stop2
            if past3:
                r3 += stop3
            v2 = q22 * dq2
            v3 = q33 * dq3
            applied2 = r2 / q22
            applied3 = r3 / q33
            f1 = friction(0, dq1, r1, axial1)
            f2 = friction(1, v2, applied2, axial2)
            f3 = friction(2, v3, applied3, axial3)
            # held: in the stick band, the friction cancels the applied force (not at its
            # limit)
            (stick1, damping1), (stick2, damping2), (stick3, damping3) = self._stick
            held2 = (abs(v2) <= stick2 and abs(f2 + applied2 + damping2 * v2)
                     <= 1e-9 * (1.0 + abs(applied2)))
            held3 = (abs(v3) <= stick3 and abs(f3 + applied3 + damping3 * v3)
                     <= 1e-9 * (1.0 + abs(applied3)))
            if held2 and not held3:
                applied = (r2 - d23 * (r3 + q33 * f3) / d33) / q22
                f2 = friction(1, v2, applied, applied - force1)
                self._stage_held = False
            elif held3 and not held2:
                applied = (r3 - d23 * (r2 + q22 * f2) / d22) / q33
                f3 = friction(2, v3, applied, applied - force2)
                self._stage_held = False
            else:
                self._stage_held = held2 and held3 and abs(dq1) <= stick1 and abs(
                    f1 + r1 + damping1 * dq1) <= 1e-9 * (1.0 + abs(r1))
        else:
            f1 = f2 = f3 = 0.0
            self._stage_held = False
        self._stage_friction = (f1, f2, f3)
        self._stage_terms = terms
        r1 = force0 + f1 + tl1 - cq1 - g1
        r2 = q22 * (force1 + f2) + tl2 - cq2 - g2
        r3 = q33 * (force2 + f3) + tl3 - cq3 - g3
        if past1:
            r1 += stop1
        if past2:
            r2 += stop2
        if past3:
            r3 += stop3
        inv_det = 1.0 / (d22 * d33 - d23 * d23)
        return (r1 / d11, (d33 * r2 - d23 * r3) * inv_det, (d22 * r3 - d23 * r2) * inv_det)

    def _physics_step(self):
        """Advance one physics step: actuators, crane (RK4), winch, load.

        A crane at rest with its old force is the caller's (``step``); a new force on a
        crane at rest re-evaluates only the friction, with the model terms of the rest.
        """
        dt = self.physics_dt
        q1, q2, q3 = self.q
        dq1, dq2, dq3 = self.dq
        mass = self._crane_mass()
        frozen = self._frozen
        at_rest = dq1 == 0.0 and dq2 == 0.0 and dq3 == 0.0
        rest_terms = rest_tip = None
        if frozen is not None and at_rest and frozen[1] == mass and frozen[2] == self.q:
            # a new force on the crane at rest: same model terms, new friction
            rest_terms, rest_tip = frozen[4], frozen[3]
        self._frozen = None
        acc = self._accelerations
        a1 = acc(q1, q2, q3, dq1, dq2, dq3, mass, rest_terms)
        self.friction = list(self._stage_friction)
        t = self._stage_terms
        self.axial_load = [t[10] - t[4] - t[7], (t[11] - t[5] - t[8]) / t[13],
                           (t[12] - t[6] - t[9]) / t[14]]
        quiet = self._quiet
        held_quiet = self._held_quiet
        if ((abs(dq1) < quiet and abs(dq2) < quiet and abs(dq3) < quiet
                and abs(a1[0]) < quiet and abs(a1[1]) < quiet and abs(a1[2]) < quiet)
                or (self._stage_held and abs(dq1) < held_quiet and abs(dq2) < held_quiet
                    and abs(dq3) < held_quiet)):
            # at rest and held (self-locking / balanced): nothing moves this step
            self.dq = [0.0, 0.0, 0.0]
            self.ddq = [0.0, 0.0, 0.0]
            # (force, mass, q, tip, the terms if evaluated at dq = 0 exactly: reusable)
            if rest_tip is None:
                rest_tip = (self._tip_height()[0], 0.0)
            self._frozen = (list(self.actuator_force), mass, list(self.q), rest_tip,
                            t if at_rest else None)
        else:
            # ---- classical RK4 on the crane, u held over the step
            h = 0.5 * dt
            v1, v2, v3 = dq1 + h * a1[0], dq2 + h * a1[1], dq3 + h * a1[2]
            b1 = acc(q1 + h * dq1, q2 + h * dq2, q3 + h * dq3, v1, v2, v3, mass)
            w1, w2, w3 = dq1 + h * b1[0], dq2 + h * b1[1], dq3 + h * b1[2]
            c1 = acc(q1 + h * v1, q2 + h * v2, q3 + h * v3, w1, w2, w3, mass)
            x1, x2, x3 = dq1 + dt * c1[0], dq2 + dt * c1[1], dq3 + dt * c1[2]
            d1 = acc(q1 + dt * w1, q2 + dt * w2, q3 + dt * w3, x1, x2, x3, mass)
            s = dt / 6.0
            nq = [q1 + s * (dq1 + 2.0 * v1 + 2.0 * w1 + x1),
                  q2 + s * (dq2 + 2.0 * v2 + 2.0 * w2 + x2),
                  q3 + s * (dq3 + 2.0 * v3 + 2.0 * w3 + x3)]
            ndq = [dq1 + s * (a1[0] + 2.0 * b1[0] + 2.0 * c1[0] + d1[0]),
                   dq2 + s * (a1[1] + 2.0 * b1[1] + 2.0 * c1[1] + d1[1]),
                   dq3 + s * (a1[2] + 2.0 * b1[2] + 2.0 * c1[2] + d1[2])]
            self._limit_penetration(nq, ndq)
            if not all(map(math.isfinite, nq + ndq)):
                raise FloatingPointError(
                    'crane state not finite at t = %.6f s (q = %s, dq = %s, force = %s)'
                    % (self.time, nq, ndq, self.actuator_force))
            self.ddq = [(ndq[0] - dq1) / dt, (ndq[1] - dq2) / dt, (ndq[2] - dq3) / dt]
            self.q = nq
            self.dq = ndq
        # ---- winch
        self._winch_step(dt)
        self.step_count += 1
        self._update_load()

    def _limit_penetration(self, q, dq):
        """Backstop of the spring-damper stops: never more than max_penetration past a limit.

        Inelastic clamp (position onto limit +- max_penetration, velocity into the
        stop removed); inactive in normal operation (the stops deflect ~0.1 deg).
        """
        margin = self.max_stop_penetration_rad
        for j in range(3):
            low = self.lower_limits[j] - margin
            high = self.upper_limits[j] + margin
            if q[j] < low:
                q[j] = low
                dq[j] = max(dq[j], 0.0)
            elif q[j] > high:
                q[j] = high
                dq[j] = min(dq[j], 0.0)

    def _winch_step(self, dt):
        mass = 0.0 if self.landed else self.load_mass_kg
        mode = self.winch_mode
        winch = self.winch
        if mode == WINCH_MODE_BRAKE:
            # reel locked, motor off: no back-EMF (Ldot = 0), the current decays.
            self.motor_voltage = 0.0
            self.motor_current = winch.step_current(self.motor_current, self.wire_on_reel,
                                                    0.0, 0.0, dt)
            self.wire_accel = 0.0     # the brake's stopping impulse is not reported
            self.wire_rate = 0.0
            return
        if mode == WINCH_MODE_VOLTAGE:
            voltage = self.winch_voltage_cmd
        else:
            voltage = self.speed_loop.voltage(-self.winch_speed_cmd, self.wire_on_reel,
                                              self.wire_rate, mass, dt)
        self.motor_voltage = voltage
        rate0 = self.wire_rate
        self.wire_on_reel, self.wire_rate, self.motor_current = winch.step(
            self.wire_on_reel, self.wire_rate, self.motor_current, voltage, mass, dt)
        self.wire_accel = (self.wire_rate - rate0) / dt

    # ------------------------------------------------------------------ load
    def hanging_length(self):
        """Return the wire below the tip, wire_length - wire_on_reel [m]."""
        return self.winch.wire_length_m - self.wire_on_reel

    def _tip_height(self):
        """Return (tip z [m], tip z rate [m/s]) cheaply (eq. 3.21, frames of ERRATA 4, 6).

        z_tip = h + L1 sin(theta2) + L2 sin(theta2 + theta3); the unit tests check it
        against ``CraneModel.tip_position``.
        """
        h, arm1, arm2 = self._tip_geometry
        q2 = self.q[1]
        q23 = q2 + self.q[2]
        dq2 = self.dq[1]
        return (h + arm1 * math.sin(q2) + arm2 * math.sin(q23),
                arm1 * math.cos(q2) * dq2 + arm2 * math.cos(q23) * (dq2 + self.dq[2]))

    def _update_load(self, initial=False, tip=None):
        """Update the load after a step: hanging, touchdown, resting on the ground, lift-off.

        Per physics step only the height is checked (cheap); positions are computed on
        demand by :attr:`load_position`.  ``tip``: (z, z rate) of the tip if known (a
        frozen step: the crane at rest where the last step left it), else computed.
        """
        tip_z, tip_vz = self._tip_height() if tip is None else tip
        z = tip_z - self.hanging_length()
        if self.landed:
            if z > self.ground_height:
                self.landed = False         # the wire is taut again: lift-off
            return
        if z <= self.ground_height:
            tip = self.tip_position()
            self._landed_position = [tip[0], tip[1], self.ground_height]
            self.landed = True
            if not initial:
                self.touchdown_speed = max(0.0, -(tip_vz + self.wire_rate))
                self.touchdown_time = self.time
                self.touchdown_count += 1

    @property
    def load_position(self):
        """Return the load position in frame 0 [m] (on the ground where it landed)."""
        if self.landed:
            return list(self._landed_position)
        tip = self.tip_position()
        return [tip[0], tip[1], tip[2] - self.hanging_length()]

    @property
    def load_velocity(self):
        """Return the load velocity in frame 0 [m/s] (tip velocity + Ldot up; 0 landed)."""
        if self.landed:
            return [0.0, 0.0, 0.0]
        jacobian = self.crane.tip_jacobian(self.q)
        dq = self.dq
        v = [float(jacobian[i][0] * dq[0] + jacobian[i][1] * dq[1] + jacobian[i][2] * dq[2])
             for i in range(3)]
        v[2] += self.wire_rate
        return v

    # ------------------------------------------------------------------ readouts
    def tip_position(self, q=None):
        """Return the crane tip in frame 0 [m] (eq. 3.21)."""
        p = self.crane.tip_position(self.q if q is None else q)
        return (float(p[0]), float(p[1]), float(p[2]))

    def _com_accelerations(self):
        """Return {body: (R, com accel (3,))} for the two arms, in closed form.

        Arm CoMs in planar frame-1 coordinates (eq. 3.8, ERRATA 4, 5): lower
        ``(k c2, h + k s2)``, upper ``(L1 c2 + n c23, h + L1 s2 + n s23)``; inertial
        ``p = (c1 x, -s1 x, z)`` (ERRATA 6) differentiated twice with the base slew
        (centripetal and Coriolis terms of theta1).  R = kinematics.body_rotation.
        The unit tests check it against :meth:`_com_accelerations_numeric`.
        """
        q1, q2, q3 = self.q
        dq1, dq2, dq3 = self.dq
        a1, a2, a3 = self.ddq
        arm1, k, n = self._com_geometry
        c1, s1 = math.cos(q1), math.sin(q1)
        c2, s2 = math.cos(q2), math.sin(q2)
        q23 = q2 + q3
        c23, s23 = math.cos(q23), math.sin(q23)
        w23 = dq2 + dq3
        b23 = a2 + a3
        out = {}
        for body, x, dx, ddx, ddz, cos_pitch, sin_pitch in (
                ('lower_arm', k * c2, -k * s2 * dq2, -k * (s2 * a2 + c2 * dq2 * dq2),
                 k * (c2 * a2 - s2 * dq2 * dq2), c2, s2),
                ('upper_arm', arm1 * c2 + n * c23, -arm1 * s2 * dq2 - n * s23 * w23,
                 -arm1 * (s2 * a2 + c2 * dq2 * dq2) - n * (s23 * b23 + c23 * w23 * w23),
                 arm1 * (c2 * a2 - s2 * dq2 * dq2) + n * (c23 * b23 - s23 * w23 * w23),
                 c23, s23)):
            centripetal = dq1 * dq1 * x
            accel = (c1 * ddx - 2.0 * s1 * dq1 * dx - c1 * centripetal - s1 * a1 * x,
                     -(s1 * ddx + 2.0 * c1 * dq1 * dx - s1 * centripetal + c1 * a1 * x),
                     ddz)
            out[body] = (body_rotation(q1, cos_pitch, sin_pitch), accel)
        return out

    def _com_accelerations_numeric(self, h=1e-3):
        """Return {body: (R, com accel (3,))} for the two arms (reference for tests).

        a = d2/dt2 com(q(t)) by the central difference of com along the local Taylor
        path q(t +- h) = q +- h dq + h^2/2 ddq (exact J ddq + dq' H dq to O(h^2)).
        """
        q, dq, ddq = self.q, self.dq, self.ddq
        centre = self.crane.body_poses(q)
        plus = self.crane.body_poses([q[i] + h * dq[i] + 0.5 * h * h * ddq[i] for i in range(3)])
        minus = self.crane.body_poses([q[i] - h * dq[i] + 0.5 * h * h * ddq[i]
                                       for i in range(3)])
        out = {}
        inv = 1.0 / (h * h)
        for body in ('lower_arm', 'upper_arm'):
            rotation, com = centre[body]
            cp = plus[body][1]
            cm = minus[body][1]
            out[body] = (rotation, [float((cp[i] - 2.0 * com[i] + cm[i]) * inv)
                                    for i in range(3)])
        return out

    def sample_io(self):
        """Return one ADC frame of the current state: (channel names, int16 counts)."""
        now = self.time
        dt = 0.0 if self._last_sample_time is None else now - self._last_sample_time
        self._last_sample_time = now
        arms = self._com_accelerations()
        dq = self.dq
        return self.sensors.sample(
            dt, arms['lower_arm'][0], arms['lower_arm'][1], dq[1],
            arms['upper_arm'][0], arms['upper_arm'][1], dq[1] + dq[2], base_rate_rad_s=dq[0])

    def digital_inputs(self):
        """Return (channel names, states): the stop sensors (§5.1.3)."""
        distance = self.stop_sensor_distance_rad
        states = []
        for j, side in self._stop_checks:
            if side < 0:
                states.append(self.q[j] <= self.lower_limits[j] + distance[j])
            else:
                states.append(self.q[j] >= self.upper_limits[j] - distance[j])
        return list(self.digital_channels), states

    def winch_feedback(self):
        """Return the winch feedback as a dict (crane_msgs/WinchFeedback fields, SI)."""
        # slack = the load (or the empty hook) rests on the ground (WinchFeedback.msg), not
        # "no pull": an empty hook hanging on the wire is no touchdown, and a winch that
        # lowers it sees its touchdown as the flag rising (crane_winch README)
        slack = self.landed
        mass = 0.0 if self.landed else self.load_mass_kg
        # T = m_L (g + kappa Lddot) at the load (winch_model.py), / capstan factor at the reel
        kappa = 1.0 if self.winch.include_load_inertia else 0.0
        tension = max(0.0, mass * (self.winch.gravity + kappa * self.wire_accel)
                      / self.winch.capstan_factor)
        return {
            'wire_on_reel': self.wire_on_reel,
            'wire_speed': -self.wire_rate,
            'motor_current': self.motor_current,
            'motor_voltage': self.motor_voltage,
            'wire_tension': tension,
            'slack_wire': bool(slack),
            'brake_engaged': self.winch_mode == WINCH_MODE_BRAKE,
        }

    def generalized_actuator_force(self):
        """Return Q u_motor [N m] per joint: the motor force of each drive on its joint.

        Friction is not included (it is internal to the actuator and reported by
        :meth:`ground_truth`), so zero current gives zero effort.
        """
        q = self.q
        terms = self._terms(q[0], q[1], q[2], 0.0, 0.0, 0.0, 0.0)
        force = self.actuator_force
        return [force[0], terms[13] * force[1], terms[14] * force[2]]

    def ground_truth(self):
        """Return a dict of true state: q, dq, ddq, tip, load position/velocity, touchdown."""
        return {
            'time': self.time,
            'q': list(self.q),
            'dq': list(self.dq),
            'ddq': list(self.ddq),
            'tip_position': list(self.tip_position()),
            'load_position': list(self.load_position),
            'load_velocity': list(self.load_velocity),
            'landed': self.landed,
            'touchdown_speed': self.touchdown_speed,
            'touchdown_time': self.touchdown_time,
            'actuator_force': list(self.actuator_force),
            'friction_force': list(self.friction),
            'currents': list(self.currents_cmd),
        }

    # ------------------------------------------------------------------ snapshots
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

"""In-process crane lab: the ROS-free cores wired exactly like the node graph (no DDS).

:class:`InProcessLab` runs a :class:`crane_bringup.scenarios.Scenario` through

``Plant`` (crane_sim) -> ``SensorDriverCore`` + ``EstimatorCore`` (crane_estimation, via
``estimation_chain.run_chain``) -> ``PositionControlCore`` (crane_control.position_control) and
``WinchControlCore`` (crane_winch.winch_control) -> back to the plant,

in the lockstep order of the nodes (scenarios.py timing contract): at period k the
plant's sample k (stamp t_k) goes through the driver and the estimator, the position
controller computes the currents for stamp t_k from the estimate (``feedback=
'estimator'``) or the true state (``'true_state'``), the winch controller the winch
command from winch feedback k; the plant applies both during [t_k, t_k+1).

Events (scenario targets and winch actions) are delivered as the ROS runner delivers
them: right before the update of the first period with t_k >= t_e, i.e. after the
update of period k-1 (a shaped target is therefore planned from t_{k-1}, the
``PositionControlCore.set_target`` behaviour; a soft-land goal starts from winch
feedback k-1).  A ``speed`` winch action is re-sent every period until the next winch
action (winch/speed_reference is a stream; the core stops it after
``manual.reference_timeout``).  Stream references are handed over as
``set_stream(t_k, reference(t_k))`` before the update of period k (the node ignores
streams before its first sample, so the first period holds the measured pose).  The
controller gets the joints the estimator node would publish (``EstimatorOutput.names``):
during the estimator's ``warmup`` after start (0.5 s) the arm joints are withheld and
the controller holds, as over ROS (``estimator_overrides={'warmup': 0.0}`` turns it off).

The estimator's Kalman filter is filterpy's, as in the node; nothing is converted to
messages (the Imu sign round trip is lossless, crane_estimation.sensor_driver), so the
runs over ROS give the same numbers.

Units: SI, radians, seconds.
"""

import gc
import math
import time

from crane_bringup import arguments
from crane_bringup import scenarios as scenario_defs
from crane_bringup.scenario_log import ScenarioLog, signal_arrays, SIGNALS
from crane_description.parameters import load_parameters

FEEDBACKS = ('estimator', 'true_state')


class InProcessLab:
    """The lab's cores wired like the nodes (module docstring).

    :param preset: ``'lab'`` or ``'thesis'`` (crane.yaml presets, ERRATA.md).
    :param load_mass_kg: true load [kg]; None = the scenario's.
    :param seed: sensor noise seed (plant ``seed``).
    :param feedback: ``'estimator'`` or ``'true_state'``; None = the scenario's default
        (lab: estimator, thesis: true state as in the thesis' simulations).
    :param friction: None = the preset's (lab on, thesis off); False / True overrides
        crane.yaml ``actuators.friction.enabled``.
    :param noise_scale: multiplies the sensor noise (plant ``noise_scale``).
    :param controller_load_mass_kg: load the controllers assume; None = the scenario's.
    :param control_period_s: control period [s]; the timing contract fixes 0.01 (other
        values are for studies, e.g. the thesis soft landing at 1 ms).
    :param position_control: extra keyword arguments of ``PositionControlCore.from_preset``.
        With ``friction=False`` the park rule is off unless given here: nothing holds
        the arms at zero current without the self-locking friction.
    :param winch_settings: overrides of the winch controller settings.
    :param load_follows_slack_wire: the position controller assumes no load while the
        winch feedback reports a slack wire (the node parameter of that name).
    :param estimator_overrides: estimator node parameters (``ESTIMATOR_DEFAULTS`` names,
        e.g. ``{'warmup': 0.0}``) that replace the defaults.
    """

    def __init__(self, preset='lab', load_mass_kg=None, seed=0, feedback=None, friction=None,
                 noise_scale=1.0, controller_load_mass_kg=None, control_period_s=None,
                 position_control=None, winch_settings=None,
                 load_follows_slack_wire=True, estimator_overrides=None):
        """Validate and store the settings; the cores are built per run."""
        if preset not in scenario_defs.PRESETS:
            raise ValueError('preset must be one of %s, got %r' % (scenario_defs.PRESETS, preset))
        if feedback is not None and feedback not in FEEDBACKS:
            raise ValueError('feedback must be one of %s, got %r' % (FEEDBACKS, feedback))
        for name, value in (('load_mass_kg', load_mass_kg),
                            ('controller_load_mass_kg', controller_load_mass_kg)):
            if value is not None and not (math.isfinite(value) and value >= 0.0):
                raise ValueError('%s must be finite and >= 0, got %r' % (name, value))
        if control_period_s is None:
            control_period_s = scenario_defs.CONTROL_PERIOD_S
        if not (math.isfinite(control_period_s) and 0.0 < control_period_s <= 0.1):
            raise ValueError('control_period_s must be in (0, 0.1] s, got %r' % control_period_s)
        self.preset = preset
        self.load_mass_kg = load_mass_kg
        self.seed = int(seed)
        self.feedback = feedback
        self.friction = friction
        self.noise_scale = float(noise_scale)
        self.controller_load_mass_kg = controller_load_mass_kg
        self.control_period_s = float(control_period_s)
        self.position_control = dict(position_control or {})
        self.winch_settings = dict(winch_settings or {})
        self.load_follows_slack_wire = bool(load_follows_slack_wire)
        self.estimator_overrides = dict(estimator_overrides or {})

    # ------------------------------------------------------------------ build
    def _params(self):
        overrides = None
        if self.friction is not None:
            overrides = {'actuators': {'friction': {'enabled': bool(self.friction)}}}
        return _parameters(self.preset, overrides)

    def build(self, scenario):
        """Return the wired cores for ``scenario`` (dict: plant, driver, estimator, ...)."""
        from crane_control.position_control import PositionControlCore
        from crane_estimation.estimator import EstimatorCore
        from crane_estimation.sensor_driver import SensorDriverCore
        from crane_sim.plant import Plant
        from crane_common.parameter_schema import node_parameters
        from crane_winch.winch_control import WinchControlCore

        if scenario.preset != self.preset:
            raise ValueError('scenario %r is defined for preset %r, the lab runs %r'
                             % (scenario.name, scenario.preset, self.preset))
        params = self._params()
        load = scenario.load_mass_kg if self.load_mass_kg is None else self.load_mass_kg
        assumed = scenario.controller_load_mass_kg if self.controller_load_mass_kg is None \
            else self.controller_load_mass_kg
        plant = Plant(params, load_mass_kg=load, initial_positions=scenario.initial_positions,
                      initial_wire_on_reel=scenario.initial_wire_on_reel,
                      ground_height=scenario.ground_height, seed=self.seed,
                      noise_scale=self.noise_scale)
        driver = SensorDriverCore.from_parameters(params.get('sensors'))
        estimator = EstimatorCore.from_parameters(params, self.estimator_overrides)
        position_kwargs = dict(self.position_control)
        if self.friction is False:
            position_kwargs.setdefault('park_timeout_s', 0.0)
        position = PositionControlCore.from_preset(
            self.preset, params=params, load_mass_kg=assumed,
            control_period_s=self.control_period_s, **position_kwargs)
        settings = node_parameters('crane_winch', 'winch_controller', self.preset, {
            'load_mass': assumed, 'control_period': self.control_period_s}).as_dict()
        settings.update(self.winch_settings)
        winch = WinchControlCore(settings)
        return dict(plant=plant, driver=driver, estimator=estimator, position=position,
                    winch=winch, params=params, load_mass_kg=load)

    # ------------------------------------------------------------------ run
    def run(self, scenario, progress=None, duration_s=None):
        """Run ``scenario`` (a Scenario or a name) and return a :class:`ScenarioLog`.

        :param progress: optional callable ``progress(t_s, duration_s)``, called about
            once per simulated second.
        :param duration_s: run only the first ``duration_s`` seconds (None = all).
        """
        if isinstance(scenario, str):
            scenario = scenario_defs.build(scenario, self.preset)
        feedback = self.feedback or scenario.feedback
        cores = self.build(scenario)
        period = self.control_period_s
        duration = scenario.duration_s
        if duration_s is not None:
            duration = min(duration_s, duration)
        steps = int(round(duration / period))
        loop = _Loop(scenario, cores, feedback, period, self.load_follows_slack_wire)
        # the loop makes only short-lived objects and its records (no reference cycles):
        # the cyclic collector would only scan the growing log over and over, so it pauses
        gc_was_enabled = gc.isenabled()
        gc.disable()
        try:
            wall0 = time.perf_counter()
            loop.run(steps, duration, progress)
            rows = loop.rows()
        finally:
            if gc_was_enabled:
                gc.enable()
        wall = time.perf_counter() - wall0
        arrays = signal_arrays(rows)
        plant = cores['plant']
        return ScenarioLog(
            arrays, touchdown_speed=plant.touchdown_speed, touchdown_time=plant.touchdown_time,
            touchdowns=loop.touchdowns, landing_results=loop.landing_results,
            wall_time_s=wall, scenario=scenario.name,
            preset=self.preset, load_mass_kg=cores['load_mass_kg'], seed=self.seed,
            feedback=feedback, duration_s=steps * period, control_period_s=period)


LOWER_STOP_NAMES = ('base_joint/lower_stop', 'lower_arm_joint/lower_stop',
                    'upper_arm_joint/lower_stop')
UPPER_STOP_NAMES = ('base_joint/upper_stop', 'lower_arm_joint/upper_stop',
                    'upper_arm_joint/upper_stop')
"""The stop-sensor channels of io/digital the position controller reads, per joint."""

_NAN = float('nan')
_NO_LANDING = (_NAN, _NAN, _NAN, _NAN)


class _Loop:
    """The control periods of one :meth:`InProcessLab.run` (module docstring, lockstep order).

    Each period k: :meth:`deliver_events` (events due, delivered after the update of
    k-1), :meth:`stream_reference`, the plant's sample k through :meth:`estimate` (driver
    and estimator) and :meth:`control` (position controller), the winch controller,
    :meth:`record`, then the plant steps under both commands.
    """

    def __init__(self, scenario, cores, feedback, period, load_follows_slack_wire):
        """Take the wired cores (:meth:`InProcessLab.build`) and the run's settings."""
        from crane_common.stamps import stamp_ns_to_seconds
        from crane_bringup.estimation_chain import run_chain
        from crane_estimation.estimator import EstimatorCore

        self.scenario = scenario
        self.plant, self.driver = cores['plant'], cores['driver']
        self.estimator = cores['estimator']
        self.position, self.winch = cores['position'], cores['winch']
        self.feedback = feedback
        self.period = period
        self.period_ns = int(round(period * 1e9))
        self.load_follows_slack_wire = load_follows_slack_wire
        self.stamp_ns_to_seconds = stamp_ns_to_seconds
        self.sample_time_s = EstimatorCore.sample_time_s
        self.run_chain = run_chain
        self.events = scenario.events()
        self.next_event = 0
        self.manual_speed = None
        self.stop_channels = self.lower_at = self.upper_at = None
        plant = self.plant
        self.wire_length = plant.winch.wire_length_m
        geometry = plant.crane.geometry
        self.h, self.arm1, self.arm2 = geometry['h'], geometry['L1'], geometry['L2']
        self.sensors = plant.sensors
        self.records = []
        self.landing_results = []
        self.touchdowns = []
        self.touchdown_count = plant.touchdown_count
        if scenario.estop_until_s > 0.0:
            self.position.set_estop(True)
            self.winch.set_estop(True, 0.0)

    def run(self, steps, duration, progress):
        """Run periods 0 .. steps-1; ``progress(t, duration)`` about once per second."""
        plant, winch = self.plant, self.winch
        period, period_ns = self.period, self.period_ns
        stamp_ns_to_seconds, sample_time_s = self.stamp_ns_to_seconds, self.sample_time_s
        progress_every = max(1, int(round(1.0 / period)))
        for k in range(steps):
            t = k * period
            # the sample time as the nodes read it from the sample's stamp (integer ns):
            # stamp_to_seconds in the controllers, EstimatorCore.add in the estimator;
            # with these the run over ROS gives the same floats
            ns = k * period_ns
            t_stamp = stamp_ns_to_seconds(ns)
            t_est = sample_time_s(ns)
            self.deliver_events(t)
            index, ref = self.stream_reference(t, t_stamp)
            # ---- plant sample k
            names, counts = plant.sample_io()
            channels, states = plant.digital_inputs()
            fb = plant.winch_feedback()
            q_true = plant.q
            dq_true = plant.dq
            readings, joint, q_est, dq_est, valid = self.estimate(t_est, names, counts)
            out = self.control(t_stamp, channels, states, fb, q_true, dq_true, q_est, dq_est,
                               valid)
            # ---- winch controller (io/winch -> io/winch_command)
            command = winch.update(t_stamp, t_stamp, fb['wire_on_reel'], fb['wire_speed'],
                                   fb['motor_current'], fb['wire_tension'], fb['slack_wire'],
                                   fb['brake_engaged'])
            result = winch.pop_landing_result()
            if result is not None:
                self.landing_results.append(dict(result.as_dict(), state=result.state, time_s=t))
            self.record(t, index, ref, q_true, dq_true, q_est, dq_est, out, fb, command, joint,
                        readings)
            # ---- commands act during [t_k, t_k+1)
            plant.set_actuator_currents(out.currents_a)
            plant.set_winch_command(command.mode, command.voltage, command.speed)
            plant.step(period)
            if plant.touchdown_count != self.touchdown_count:
                self.touchdown_count = plant.touchdown_count
                self.touchdowns.append((plant.touchdown_time, plant.touchdown_speed))
            if progress is not None and k % progress_every == 0:
                progress(t, duration)

    def deliver_events(self, t):
        """Deliver the events due at the period of ``t`` (after the update of k-1)."""
        events, position, winch = self.events, self.position, self.winch
        while self.next_event < len(events) and events[self.next_event][0] <= t + 1e-9:
            _, kind, payload = events[self.next_event]
            self.next_event += 1
            if kind == 'estop_release':
                position.set_estop(False)
                winch.set_estop(False, t)
            elif kind == 'target':
                position.set_target({i: p for i, p in enumerate(payload.position)})
            elif payload.kind == 'soft_land':
                reason = winch.start_landing(payload.distance_m, payload.u_max_m_s, now_s=t)
                if reason is not None:
                    raise ValueError('scenario %r: soft_land at %.3f s rejected: %s'
                                     % (self.scenario.name, payload.time_s, reason))
            elif payload.kind == 'speed':
                self.manual_speed = payload.speed_m_s
            else:
                self.manual_speed = None
                winch.set_speed_reference(0.0, t)
        if self.manual_speed is not None:
            # winch/speed_reference streamed every period (manual.reference_timeout)
            winch.set_speed_reference(self.manual_speed, t)

    def stream_reference(self, t, t_stamp):
        """Hand the stream sample of ``t`` to the controller; return (segment index, ref)."""
        index = self.scenario.segment_at(t)
        segment = self.scenario.segments[index]
        ref = None
        if segment.kind == 'stream':
            ref = segment.source.sample(t)
            self.position.set_stream(t_stamp,
                                     {0: ref.position[0], 1: ref.position[1],
                                      2: ref.position[2]},
                                     {0: ref.velocity[0], 1: ref.velocity[1],
                                      2: ref.velocity[2]},
                                     {0: ref.acceleration[0], 1: ref.acceleration[1],
                                      2: ref.acceleration[2]})
        return index, ref

    def estimate(self, t_est, names, counts):
        """Run driver and estimator on sample k; return what the estimator node publishes.

        Returns (readings, joint estimate, q_est, dq_est, valid): its warm-up withholds
        the arm joints (NaN, not valid); the base joint keeps its held value.
        """
        readings, est = self.run_chain(self.driver, self.estimator, t_est, names, counts)
        joint = est.estimate
        published = est.names
        valid = tuple(name in published for name in joint.joint_names)
        q_est = [joint.positions_rad[i] if valid[i] else _NAN for i in range(3)]
        dq_est = [joint.velocities_rad_s[i] if valid[i] else _NAN for i in range(3)]
        if not valid[0]:
            q_est[0] = joint.positions_rad[0]
            dq_est[0] = 0.0
        return readings, joint, q_est, dq_est, valid

    def control(self, t_stamp, channels, states, fb, q_true, dq_true, q_est, dq_est, valid):
        """Run the position controller (joint_states -> io/actuator_currents); return out."""
        position = self.position
        if self.load_follows_slack_wire:      # the node's io/winch subscription
            position.set_load_resting(fb['slack_wire'], t_stamp)
        if channels != self.stop_channels:       # where each stop sensor is in io/digital
            self.stop_channels = channels
            self.lower_at = [channels.index(n) if n in channels else None
                             for n in LOWER_STOP_NAMES]
            self.upper_at = [channels.index(n) if n in channels else None
                             for n in UPPER_STOP_NAMES]
        position.set_stop_sensors(
            [False if i is None else states[i] for i in self.lower_at],
            [False if i is None else states[i] for i in self.upper_at])
        if self.feedback == 'true_state':
            return position.update(t_stamp, q_true, dq_true, (True, True, True))
        if valid[1] and valid[2]:
            return position.update(t_stamp, q_est, dq_est, tuple(valid))
        position.watchdog(t_stamp)
        return position.hold_output(t_stamp)

    def record(self, t, index, ref, q_true, dq_true, q_est, dq_est, out, fb, command, joint,
               readings):
        """Log period k: one record, in the order of SIGNALS."""
        nan = _NAN
        arm1, arm2, plant = self.arm1, self.arm2, self.plant
        q2, q3 = q_true[1], q_true[2]
        x = arm1 * math.cos(q2) + arm2 * math.cos(q2 + q3)
        z = self.h + arm1 * math.sin(q2) + arm2 * math.sin(q2 + q3)
        lower, upper = joint.lower, joint.upper
        if out.holding and ref is not None:
            ref_p, ref_v = ref.position, ref.velocity     # the scenario's, not the hold's
        else:
            ref_p, ref_v = out.reference.position, out.reference.velocity
        landing = self.winch.landing
        if landing is not None:
            landing_row = (landing.path_m, -landing.wire_rate_reference_m_s,
                           landing.path_error_m, -landing.speed_error_m_s)
        else:
            landing_row = _NO_LANDING
        landed = plant.landed
        gyro_l = readings.get('lower_arm_gyro')
        gyro_u = readings.get('upper_arm_gyro')
        lowpass_l = self.estimator.joint.lower.lowpass.value
        lowpass_u = self.estimator.joint.upper.lowpass.value
        bias = self.sensors.gyro_bias_rad_s
        self.records.append(
            (t, list(q_true), list(dq_true), q_est, dq_est, ref_p, ref_v,
             out.currents_a, out.z1, out.gravity_estimate_m_s2, out.holding,
             out.saturated, (x * math.cos(q_true[0]), -x * math.sin(q_true[0]), z),
             fb['wire_on_reel'], fb['wire_speed'], fb['motor_current'],
             command.voltage if command.mode == 1 else 0.0, command.mode)
            + landing_row
            + ((plant.ground_height if landed
                else z - (self.wire_length - fb['wire_on_reel'])), landed,
               (nan if lower.accel_angle_rad is None else lower.accel_angle_rad,
                nan if upper.accel_angle_rad is None else upper.accel_angle_rad),
               (nan if gyro_l is None or gyro_l.value is None else gyro_l.value,
                nan if gyro_u is None or gyro_u.value is None else gyro_u.value),
               (nan if lowpass_l is None else lowpass_l,
                nan if lowpass_u is None else lowpass_u),
               (lower.bias_rad_s, upper.bias_rad_s),
               (bias['gyro_lower_arm'], bias['gyro_upper_arm']), index))

    def rows(self):
        """Return ``{signal: [per-period values]}`` of the records."""
        records = self.records
        return dict(zip(SIGNALS, map(list, zip(*records)))) if records else \
            {name: [] for name in SIGNALS}


_PARAMETER_CACHE = {}


def _parameters(preset, overrides):
    """Return the parameters of ``preset`` with ``overrides``, parsed once per file version.

    Parsing crane.yaml costs ~70 ms (pure-Python YAML), a noticeable part of a short run;
    the memo is keyed by preset, overrides and the file's modification time and hands
    out deep copies.
    """
    import copy
    import os

    from crane_description.parameters import default_parameter_file

    key = (preset, repr(overrides), os.stat(default_parameter_file()).st_mtime_ns)
    params = _PARAMETER_CACHE.get(key)
    if params is None:
        params = _PARAMETER_CACHE[key] = load_parameters(preset, overrides=overrides)
    return copy.deepcopy(params)


def run_scenario(name, preset='lab', load_mass_kg=None, seed=0, progress=None, **lab_kwargs):
    """Build scenario ``name`` for ``preset`` and run it in-process; return (scenario, log)."""
    scenario = scenario_defs.build(name, preset, load_mass_kg)
    lab = InProcessLab(preset, seed=seed, **lab_kwargs)
    return scenario, lab.run(scenario, progress=progress)


# ----------------------------------------------------------------------------- CLI pieces
def add_arguments(parser):
    """Add the ``crane scenario NAME`` options (in-process runner) to ``parser``."""
    parser.add_argument('name', choices=sorted(scenario_defs.SCENARIOS),
                        help='scenario (thesis experiment)')
    parser.add_argument('--preset', choices=scenario_defs.PRESETS, default='lab',
                        help='parameter preset (ERRATA.md); default lab')
    parser.add_argument('--load', type=arguments.non_negative_float, action='append', default=None,
                        help='true load [kg] (repeat for several runs); default the '
                             "scenario's (lab_day: 16 and 6 kg)")
    parser.add_argument('--seed', type=arguments.non_negative_int, default=0,
                        help='sensor noise seed')
    parser.add_argument('--feedback', choices=FEEDBACKS, default=None,
                        help="controller feedback (default: lab estimator, thesis true state)")
    parser.add_argument('--output', '-o', default=None,
                        help='write report.md and the PNG figures into this folder')
    parser.add_argument('--quiet', action='store_true', help='no progress output')


def run(args):
    """Run ``crane scenario NAME --inprocess`` and print the metric tables.

    :returns: 0 if every metric is as documented (pass or known miss), else 1.
    """
    import sys

    from crane_bringup import metrics

    loads = args.load
    if loads is None:
        loads = [16.0, 6.0] if args.name == 'lab_day' else [None]
    logs, tables, scenario_list = [], [], []
    status = 0
    show = sys.stderr.isatty() and not args.quiet     # a terminal only: quiet in CI logs
    for load in loads:
        scenario = scenario_defs.build(args.name, args.preset, load)
        lab = InProcessLab(args.preset, seed=args.seed, feedback=args.feedback)

        def progress(t, duration):
            sys.stderr.write('\r[crane] %s %g kg: %5.1f / %.1f s' % (
                scenario.name, scenario.load_mass_kg, t, duration))
            sys.stderr.flush()

        log = lab.run(scenario, progress=progress if show else None)
        if show:
            sys.stderr.write('\n')
        results = metrics.evaluate(scenario, log)
        print(metrics.table(results, '%s (%s, %g kg): %.1f s simulated in %.2f s (RTF %.1f)'
                            % (scenario.name, args.preset, scenario.load_mass_kg,
                               log.duration_s, log.wall_time_s,
                               log.duration_s / max(log.wall_time_s, 1e-9))))
        print()
        if not metrics.all_ok(results):
            status = 1
        logs.append(log)
        tables.append(results)
        scenario_list.append(scenario)
    if args.output:
        from crane_bringup.report import write_report
        path = write_report(logs, tables, args.output, scenario_list)
        print('[crane] report: %s' % path)
    return status

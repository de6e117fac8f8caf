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

import numpy as np

from crane_bringup import arguments
from crane_bringup import scenarios as scenario_defs
from crane_description.parameters import load_parameters

FEEDBACKS = ('estimator', 'true_state')

SIGNALS = (
    't', 'q_true', 'dq_true', 'q_est', 'dq_est', 'ref', 'ref_vel', 'currents', 'z1', 'g_hat',
    'holding', 'saturated', 'tip', 'wire_on_reel', 'wire_speed', 'motor_current', 'voltage',
    'winch_mode', 'path_ref', 'speed_ref', 'path_error', 'speed_error', 'load_z', 'landed',
    'raw_tilt', 'raw_gyro', 'rate_lowpass', 'bias_est', 'bias_true', 'segment',
)
"""Signals of a :class:`ScenarioLog` (arrays, one row per control period)."""


def signal_arrays(rows):
    """Return ``{signal: ndarray}`` from per-period lists of every signal of SIGNALS."""
    arrays = {}
    for name in SIGNALS:
        dtype = bool if name in ('holding', 'saturated', 'landed') else float
        arrays[name] = np.asarray(rows[name], dtype=dtype)
    arrays['segment'] = arrays['segment'].astype(int)
    arrays['winch_mode'] = arrays['winch_mode'].astype(int)
    return arrays


class ScenarioLog:
    """Recorded run: numpy arrays per signal (rows = control periods t_k) and scalars.

    Arrays (N = periods; joint order base, lower, upper; ``arm`` = lower, upper):

    ``t`` [s]; ``q_true``, ``dq_true`` (N, 3) plant state at t_k [rad, rad/s];
    ``q_est``, ``dq_est`` (N, 3) estimator output (NaN where not valid; base = its held
    value); ``ref``, ``ref_vel`` (N, 3) reference used by the controller; ``currents``
    (N, 3) [A]; ``z1`` (N, 3) controller error q_fb - x_d [rad]; ``g_hat`` (N,)
    K_i xi [m/s^2]; ``holding`` (N,) bool; ``saturated`` (N, 3) bool; ``tip`` (N, 3) true
    crane tip [m]; ``wire_on_reel`` [m], ``wire_speed`` [m/s, + pays out],
    ``motor_current`` [A], ``voltage`` (commanded, 0 when braked) [V], ``winch_mode``
    (WinchCommand mode); ``path_ref`` [m], ``speed_ref`` [m/s, + pays out],
    ``path_error`` [m], ``speed_error`` [m/s] of the soft landing (NaN outside it);
    ``load_z`` [m], ``landed`` bool; ``raw_tilt`` (N, 2) accelerometer tilt per arm
    (absolute, eq. 5.2) [rad]; ``raw_gyro`` (N, 2) gyro readings (absolute rate + bias)
    [rad/s]; ``rate_lowpass`` (N, 2) low-pass output; ``bias_est``, ``bias_true`` (N, 2)
    [rad/s]; ``segment`` (N,) index of the active reference segment.

    Scalars: ``touchdown_speed`` [m/s] / ``touchdown_time`` [s] of the last touchdown
    (plant ground truth, None without one), ``touchdowns`` (list of (time, speed) of every
    touchdown; the load lifts off again when the wire is reeled in), ``landing_results``
    (list of winch LandingResult dicts), ``wall_time_s``, ``scenario`` (name), ``preset``,
    ``load_mass_kg``, ``seed``, ``feedback``.
    """

    def __init__(self, arrays, **scalars):
        """Store arrays (dict name -> ndarray) and scalars as attributes."""
        self.signals = tuple(arrays)
        for name, value in arrays.items():
            setattr(self, name, value)
        for name, value in scalars.items():
            setattr(self, name, value)

    def window(self, t_from=None, t_to=None):
        """Return the boolean mask of ``t_from <= t <= t_to`` (None = open)."""
        mask = np.ones(self.t.shape, dtype=bool)
        if t_from is not None:
            mask &= self.t >= t_from - 1e-9
        if t_to is not None:
            mask &= self.t <= t_to + 1e-9
        return mask

    @property
    def q_feedback(self):
        """Return the joint state the controller used (N, 3): estimate or truth."""
        return self.q_est if self.feedback == 'estimator' else self.q_true

    @property
    def tracking_error(self):
        """Return q_true - ref (N, 3) [rad]: the true tracking error."""
        return self.q_true - self.ref

    def as_dict(self):
        """Return {signal: array} (e.g. for np.savez)."""
        return {name: getattr(self, name) for name in self.signals}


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
        settings = {'preset': self.preset, 'load_mass': assumed,
                    'control_period': self.control_period_s}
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
        from crane_common.ros_params import stamp_ns_to_seconds
        from crane_bringup.estimation_chain import run_chain
        from crane_estimation.estimator import EstimatorCore

        if isinstance(scenario, str):
            scenario = scenario_defs.build(scenario, self.preset)
        feedback = self.feedback or scenario.feedback
        cores = self.build(scenario)
        plant, driver, estimator = cores['plant'], cores['driver'], cores['estimator']
        position, winch = cores['position'], cores['winch']
        period = self.control_period_s
        duration = scenario.duration_s
        if duration_s is not None:
            duration = min(duration_s, duration)
        steps = int(round(duration / period))
        events = scenario.events()
        next_event = 0
        manual_speed = None
        lower_stop_names = ('base_joint/lower_stop', 'lower_arm_joint/lower_stop',
                            'upper_arm_joint/lower_stop')
        upper_stop_names = ('base_joint/upper_stop', 'lower_arm_joint/upper_stop',
                            'upper_arm_joint/upper_stop')
        stop_channels = lower_at = upper_at = None
        wire_length = plant.winch.wire_length_m
        geometry = plant.crane.geometry
        h, arm1, arm2 = geometry['h'], geometry['L1'], geometry['L2']
        sensors = plant.sensors
        nan = float('nan')
        records = []
        append = records.append
        no_landing = (nan, nan, nan, nan)
        landing_results = []
        touchdowns = []
        touchdown_count = plant.touchdown_count
        segment_at = scenario.segment_at
        segments = scenario.segments
        progress_every = max(1, int(round(1.0 / period)))
        if scenario.estop_until_s > 0.0:
            position.set_estop(True)
            winch.set_estop(True, 0.0)
        period_ns = int(round(period * 1e9))
        sample_time_s = EstimatorCore.sample_time_s
        # the loop makes only short-lived objects and its records (no reference cycles):
        # the cyclic collector would only scan the growing log over and over, so it pauses
        gc_was_enabled = gc.isenabled()
        gc.disable()
        try:
            wall0 = time.perf_counter()
            for k in range(steps):
                t = k * period
                # the sample time as the nodes read it from the sample's stamp (integer ns):
                # stamp_to_seconds in the controllers, EstimatorCore.add in the estimator;
                # with these the run over ROS gives the same floats
                ns = k * period_ns
                t_stamp = stamp_ns_to_seconds(ns)
                t_est = sample_time_s(ns)
                # ---- events due at this period (delivered after the update of k-1)
                while next_event < len(events) and events[next_event][0] <= t + 1e-9:
                    _, kind, payload = events[next_event]
                    next_event += 1
                    if kind == 'estop_release':
                        position.set_estop(False)
                        winch.set_estop(False, t)
                    elif kind == 'target':
                        position.set_target({i: p for i, p in enumerate(payload.position)})
                    elif payload.kind == 'soft_land':
                        reason = winch.start_landing(payload.distance_m, payload.u_max_m_s,
                                                     now_s=t)
                        if reason is not None:
                            raise ValueError('scenario %r: soft_land at %.3f s rejected: %s'
                                             % (scenario.name, payload.time_s, reason))
                    elif payload.kind == 'speed':
                        manual_speed = payload.speed_m_s
                    else:
                        manual_speed = None
                        winch.set_speed_reference(0.0, t)
                if manual_speed is not None:
                    # winch/speed_reference streamed every period (manual.reference_timeout)
                    winch.set_speed_reference(manual_speed, t)
                index = segment_at(t)
                segment = segments[index]
                ref = None
                if segment.kind == 'stream':
                    ref = segment.source.sample(t)
                    position.set_stream(t_stamp,
                                        {0: ref.position[0], 1: ref.position[1],
                                         2: ref.position[2]},
                                        {0: ref.velocity[0], 1: ref.velocity[1],
                                         2: ref.velocity[2]},
                                        {0: ref.acceleration[0], 1: ref.acceleration[1],
                                         2: ref.acceleration[2]})
                # ---- plant sample k
                names, counts = plant.sample_io()
                channels, states = plant.digital_inputs()
                fb = plant.winch_feedback()
                q_true = plant.q
                dq_true = plant.dq
                # ---- sensor driver + estimator
                readings, est = run_chain(driver, estimator, t_est, names, counts)
                joint = est.estimate
                # what the estimator node publishes: its warm-up withholds valid arm joints
                published = est.names
                valid = tuple(name in published for name in joint.joint_names)
                q_est = [joint.positions_rad[i] if valid[i] else nan for i in range(3)]
                dq_est = [joint.velocities_rad_s[i] if valid[i] else nan for i in range(3)]
                if not valid[0]:
                    q_est[0] = joint.positions_rad[0]
                    dq_est[0] = 0.0
                # ---- position controller (joint_states -> io/actuator_currents)
                if self.load_follows_slack_wire:      # the node's io/winch subscription
                    position.set_load_resting(fb['slack_wire'], t_stamp)
                if channels != stop_channels:       # where each stop sensor is in io/digital
                    stop_channels = channels
                    lower_at = [channels.index(n) if n in channels else None
                                for n in lower_stop_names]
                    upper_at = [channels.index(n) if n in channels else None
                                for n in upper_stop_names]
                position.set_stop_sensors(
                    [False if i is None else states[i] for i in lower_at],
                    [False if i is None else states[i] for i in upper_at])
                if feedback == 'true_state':
                    out = position.update(t_stamp, q_true, dq_true, (True, True, True))
                elif valid[1] and valid[2]:
                    out = position.update(t_stamp, q_est, dq_est, tuple(valid))
                else:
                    position.watchdog(t_stamp)
                    out = position.hold_output(t_stamp)
                # ---- winch controller (io/winch -> io/winch_command)
                command = winch.update(t_stamp, t_stamp, fb['wire_on_reel'], fb['wire_speed'],
                                       fb['motor_current'], fb['wire_tension'], fb['slack_wire'],
                                       fb['brake_engaged'])
                result = winch.pop_landing_result()
                if result is not None:
                    landing_results.append(dict(result.as_dict(), state=result.state, time_s=t))
                landing = winch.landing
                # ---- log period k: one record, in the order of SIGNALS
                q2, q3 = q_true[1], q_true[2]
                x = arm1 * math.cos(q2) + arm2 * math.cos(q2 + q3)
                z = h + arm1 * math.sin(q2) + arm2 * math.sin(q2 + q3)
                lower, upper = joint.lower, joint.upper
                if out.holding and ref is not None:
                    ref_p, ref_v = ref.position, ref.velocity     # the scenario's, not the hold's
                else:
                    ref_p, ref_v = out.reference.position, out.reference.velocity
                if landing is not None:
                    landing_row = (landing.path_m, -landing.wire_rate_reference_m_s,
                                   landing.path_error_m, -landing.speed_error_m_s)
                else:
                    landing_row = no_landing
                landed = plant.landed
                gyro_l = readings.get('lower_arm_gyro')
                gyro_u = readings.get('upper_arm_gyro')
                lowpass_l = estimator.joint.lower.lowpass.value
                lowpass_u = estimator.joint.upper.lowpass.value
                bias = sensors.gyro_bias_rad_s
                append((t, list(q_true), list(dq_true), q_est, dq_est, ref_p, ref_v,
                        out.currents_a, out.z1, out.gravity_estimate_m_s2, out.holding,
                        out.saturated, (x * math.cos(q_true[0]), -x * math.sin(q_true[0]), z),
                        fb['wire_on_reel'], fb['wire_speed'], fb['motor_current'],
                        command.voltage if command.mode == 1 else 0.0, command.mode)
                       + landing_row
                       + ((plant.ground_height if landed
                           else z - (wire_length - fb['wire_on_reel'])), landed,
                          (nan if lower.accel_angle_rad is None else lower.accel_angle_rad,
                           nan if upper.accel_angle_rad is None else upper.accel_angle_rad),
                          (nan if gyro_l is None or gyro_l.value is None else gyro_l.value,
                           nan if gyro_u is None or gyro_u.value is None else gyro_u.value),
                          (nan if lowpass_l is None else lowpass_l,
                           nan if lowpass_u is None else lowpass_u),
                          (lower.bias_rad_s, upper.bias_rad_s),
                          (bias['gyro_lower_arm'], bias['gyro_upper_arm']), index))
                # ---- commands act during [t_k, t_k+1)
                plant.set_actuator_currents(out.currents_a)
                plant.set_winch_command(command.mode, command.voltage, command.speed)
                plant.step(period)
                if plant.touchdown_count != touchdown_count:
                    touchdown_count = plant.touchdown_count
                    touchdowns.append((plant.touchdown_time, plant.touchdown_speed))
                if progress is not None and k % progress_every == 0:
                    progress(t, duration)
            rows = dict(zip(SIGNALS, map(list, zip(*records)))) if records else \
                {name: [] for name in SIGNALS}
        finally:
            if gc_was_enabled:
                gc.enable()
        wall = time.perf_counter() - wall0
        arrays = signal_arrays(rows)
        return ScenarioLog(
            arrays, touchdown_speed=plant.touchdown_speed, touchdown_time=plant.touchdown_time,
            touchdowns=touchdowns, landing_results=landing_results, wall_time_s=wall,
            scenario=scenario.name,
            preset=self.preset, load_mass_kg=cores['load_mass_kg'], seed=self.seed,
            feedback=feedback, duration_s=steps * period, control_period_s=period)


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


# ----------------------------------------------------------------------------- sweep
def _landing_case(case):
    preset, mass, seed, kwargs = case
    from crane_bringup import metrics
    scenario = scenario_defs.soft_landing(preset, mass)
    log = InProcessLab(preset, seed=seed, **kwargs).run(scenario)
    results = {r.name: r.value for r in metrics.evaluate(scenario, log)}
    return dict(mass_kg=mass, touchdown_speed_m_s=metrics.touchdown_speed(log),
                max_path_error_m=results.get('max |path error|',
                                             results.get('max |path error| after 1 s')),
                max_abs_voltage_v=results.get('max |V|'), wall_time_s=log.wall_time_s)


def available_cores():
    """Return the number of CPU cores this process may use."""
    import os
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def sweep_soft_landing(preset='lab', masses=(0.0, 2.0, 6.0, 10.0, 16.0, 25.0), seed=0,
                       processes=None, out=print, **lab_kwargs):
    """Run the soft_landing scenario for every load mass, in parallel; return the rows.

    :param masses: true load masses [kg] (the controllers assume the same mass).
    :param processes: worker processes (None = the cores available, at most len(masses)).
    :param out: line printer (None = silent); prints one row per mass, then the
        throughput (scenarios/s) and the cores used.
    :returns: list of dicts (mass_kg, touchdown_speed_m_s, max_path_error_m,
        max_abs_voltage_v, wall_time_s), in the order of ``masses``.
    """
    import multiprocessing

    masses = [float(m) for m in masses]
    if not masses:
        raise ValueError('masses must not be empty')
    for mass in masses:
        if not (math.isfinite(mass) and mass >= 0.0):
            raise ValueError('load masses must be finite and >= 0, got %r' % mass)
    cores = available_cores()
    processes = min(cores, len(masses)) if processes is None else int(processes)
    if processes < 1:
        raise ValueError('processes must be >= 1, got %r' % processes)
    cases = [(preset, mass, seed, lab_kwargs) for mass in masses]
    start = time.perf_counter()
    if processes == 1:
        rows = [_landing_case(case) for case in cases]
    else:
        # forkserver: forking a process that holds DDS threads (a test process, a node)
        # can crash the children; the fork server is a fresh process
        # (a worker ends with this process, however it ends: supervision module)
        from crane_bringup.supervision import bind_worker_to_supervisor
        with multiprocessing.get_context('forkserver').Pool(
                processes, initializer=bind_worker_to_supervisor) as pool:
            rows = pool.map(_landing_case, cases)
    wall = time.perf_counter() - start
    if out is not None:
        out('%8s  %14s  %14s  %8s' % ('load kg', 'touchdown m/s', 'max |z1| mm', 'max |V|'))
        for row in rows:
            out('%8.2f  %14.5f  %14.4f  %8.2f' % (row['mass_kg'], row['touchdown_speed_m_s'],
                                                  1e3 * row['max_path_error_m'],
                                                  row['max_abs_voltage_v']))
        out('%d soft landings (%s) in %.2f s: %.2f scenarios/s on %d process(es), %d core(s) '
            'available' % (len(rows), preset, wall, len(rows) / wall, processes, cores))
    return rows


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


def add_sweep_arguments(parser):
    """Add the ``crane sweep`` options to ``parser``."""
    parser.add_argument('--preset', choices=scenario_defs.PRESETS, default='lab',
                        help='parameter preset; default lab')
    parser.add_argument('--masses', type=arguments.non_negative_float, nargs='+',
                        default=[0.0, 2.0, 6.0, 10.0, 16.0, 25.0],
                        help='load masses [kg] of the soft landings')
    parser.add_argument('--processes', type=arguments.positive_int, default=None,
                        help='worker processes (default: the cores available)')
    parser.add_argument('--seed', type=arguments.non_negative_int, default=0,
                        help='sensor noise seed')


def run_sweep(args):
    """Run ``crane sweep``: soft landings over the load masses; return 0."""
    sweep_soft_landing(args.preset, args.masses, seed=args.seed, processes=args.processes)
    return 0

"""The log of a scenario run over ROS, built from its recording.

:func:`log_from_recording` reads the topics of :data:`LOG_TOPICS` from the rosbag2 folder
:func:`crane_bringup.ros_scenario.run_on_ros` recorded, keys every message by its header
stamp and builds a :class:`~crane_bringup.scenario_log.ScenarioLog` with one row per plant
sample (``sim/joint_states``), so the metrics are computed from what a user could replay.
A topic without a message for a stamp gives NaN (the controller's status: holding, no
reference) in that row.

Units: SI, radians, seconds.
"""

import numpy as np

from crane_bringup import scenarios as scenario_defs
from crane_bringup.scenario_log import ScenarioLog, signal_arrays, SIGNALS

NS = 1000000000
JOINTS = ('base_joint', 'lower_arm_joint', 'upper_arm_joint')
_NAN = float('nan')

#: The recorded topics (relative to the namespace) :func:`log_from_recording` reads.
LOG_TOPICS = ('sim/touchdown', 'sim/joint_states', 'joint_states', 'position_controller/status',
              'io/actuator_currents', 'io/winch', 'io/winch_command', 'winch/status',
              'sim/load', 'estimator/state', 'imu/lower_arm', 'imu/upper_arm', 'sim/gyro_bias')


def _ns(stamp):
    return stamp.sec * NS + stamp.nanosec


def _by_name(names, values, order):
    index = {name: i for i, name in enumerate(names)}
    return [values[index[n]] if n in index and index[n] < len(values) else float('nan')
            for n in order]


def _read_by_stamp(path, ns):
    """Return ({relative topic: {stamp ns: msg}}, sorted [(log ns, speed)] of touchdowns)."""
    from crane_bringup.recording import read_messages

    per_topic = {}
    touchdowns = []
    wanted = [ns + '/' + topic for topic in LOG_TOPICS]
    # file order, only the topics the log is built from: every message is keyed by its
    # header stamp below, so the merge by log time is not needed (about half the time)
    for topic, _type, log_ns, msg in read_messages(path, topics=wanted, time_order=False):
        if topic == ns + '/sim/touchdown':
            touchdowns.append((log_ns, msg.data))
            continue
        header = getattr(msg, 'header', None)
        if header is None:
            continue
        per_topic.setdefault(topic[len(ns) + 1:] if topic.startswith(ns) else topic,
                             {})[_ns(header.stamp)] = msg
    touchdowns.sort()
    return per_topic, touchdowns


def log_from_recording(path, scenario, namespace='/crane'):
    """Build a :class:`ScenarioLog` (rows = sample stamps) from a scenario recording."""
    from crane_description.crane_model import CraneModel
    from crane_description.parameters import load_parameters

    per_topic, touchdowns = _read_by_stamp(path, namespace.rstrip('/'))
    truth = per_topic.get('sim/joint_states', {})
    # the plant runs on while the runner drains and stops the graph: keep the scenario's span
    end_ns = int(round(scenario.duration_s * NS))
    stamps = sorted(stamp for stamp in truth if stamp < end_ns)
    model = CraneModel(load_parameters(scenario.preset))
    topics = {name: per_topic.get(name, {}) for name in LOG_TOPICS}
    rows = {name: [] for name in SIGNALS}
    for stamp in stamps:
        t = stamp / NS
        q = _append_motion(rows, stamp, t, topics)
        rows['tip'].append(list(model.tip_position(np.asarray(q))))
        _append_winch(rows, stamp, topics)
        rows['landed'].append(bool(touchdowns) and stamp >= touchdowns[0][0])
        _append_estimator(rows, stamp, topics)
        rows['segment'].append(scenario.segment_at(t))
    arrays = signal_arrays(rows)
    touchdown = touchdowns[-1] if touchdowns else None
    return ScenarioLog(
        arrays, touchdown_speed=None if touchdown is None else touchdown[1],
        touchdown_time=None if touchdown is None else touchdown[0] / NS,
        touchdowns=[(t_ns / NS, speed) for t_ns, speed in touchdowns], landing_results=[],
        wall_time_s=float('nan'), scenario=scenario.name,
        preset=scenario.preset, load_mass_kg=scenario.load_mass_kg, seed=None,
        feedback=scenario.feedback, duration_s=scenario.duration_s,
        control_period_s=scenario_defs.CONTROL_PERIOD_S)


def _append_motion(rows, stamp, t, topics):
    """Append truth, estimate, the controller's status and currents; return q_true."""
    nan = _NAN
    joints = JOINTS
    true = topics['sim/joint_states'][stamp]
    q = _by_name(true.name, true.position, joints)
    rows['t'].append(t)
    rows['q_true'].append(q)
    rows['dq_true'].append(_by_name(true.name, true.velocity, joints))
    e = topics['joint_states'].get(stamp)
    rows['q_est'].append(_by_name(e.name, e.position, joints) if e else [nan] * 3)
    rows['dq_est'].append(_by_name(e.name, e.velocity, joints) if e else [nan] * 3)
    s = topics['position_controller/status'].get(stamp)
    if s is not None:
        rows['ref'].append(_by_name(s.joints, s.reference, joints))
        rows['ref_vel'].append(_by_name(s.joints, s.reference_velocity, joints))
        rows['z1'].append(_by_name(s.joints, s.z1, joints))
        rows['g_hat'].append(s.gravity_estimate)
        rows['holding'].append(bool(s.holding))
        rows['saturated'].append([bool(v) for v in _by_name(
            s.joints, [float(x) for x in s.saturated], joints)])
    else:
        for key in ('ref', 'ref_vel', 'z1'):
            rows[key].append([nan] * 3)
        rows['g_hat'].append(nan)
        rows['holding'].append(True)
        rows['saturated'].append([False] * 3)
    c = topics['io/actuator_currents'].get(stamp)
    rows['currents'].append(_by_name(c.joints, c.current, joints) if c else [nan] * 3)
    return q


def _append_winch(rows, stamp, topics):
    """Append winch feedback, command, the soft landing's status and the load height."""
    nan = _NAN
    w = topics['io/winch'].get(stamp)
    rows['wire_on_reel'].append(w.wire_on_reel if w else nan)
    rows['wire_speed'].append(w.wire_speed if w else nan)
    rows['motor_current'].append(w.motor_current if w else nan)
    cmd = topics['io/winch_command'].get(stamp)
    rows['voltage'].append(cmd.voltage if cmd is not None and cmd.mode == 1 else 0.0)
    rows['winch_mode'].append(cmd.mode if cmd is not None else 0)
    ws = topics['winch/status'].get(stamp)
    landing = ws is not None and ws.mode == 2
    rows['path_ref'].append(ws.path_reference if landing else nan)
    rows['speed_ref'].append(ws.speed_reference if landing else nan)
    rows['path_error'].append(ws.path_error if landing else nan)
    rows['speed_error'].append(ws.speed_error if landing else nan)
    point = topics['sim/load'].get(stamp)
    rows['load_z'].append(point.point.z if point else nan)


def _append_estimator(rows, stamp, topics):
    """Append the estimator's internals, the raw gyro rates and the true gyro bias."""
    nan = _NAN
    st = topics['estimator/state'].get(stamp)
    if st is not None and len(st.accel_angle) >= 2:
        rows['raw_tilt'].append(list(st.accel_angle[:2]))
        rows['rate_lowpass'].append(list(st.rate[:2]))
        rows['bias_est'].append(list(st.gyro_bias[:2]))
    else:
        rows['raw_tilt'].append([nan, nan])
        rows['rate_lowpass'].append([nan, nan])
        rows['bias_est'].append([nan, nan])
    gl, gu = topics['imu/lower_arm'].get(stamp), topics['imu/upper_arm'].get(stamp)
    rows['raw_gyro'].append([_imu_rate(gl), _imu_rate(gu)])
    bias = topics['sim/gyro_bias'].get(stamp)
    rows['bias_true'].append([bias.vector.x, bias.vector.y] if bias else [nan, nan])


def _imu_rate(msg):
    """Return the pitch rate of a sensor_msgs/Imu [rad/s] (NaN if missing/unavailable)."""
    if msg is None or msg.angular_velocity_covariance[0] == -1.0:
        return float('nan')
    # the sensor_driver reports the arm pitch rate on the y axis, raising the arm being a
    # rotation about -y: angular_velocity.y = IMU_PITCH_SIGN * pitch rate (sensor_driver.py)
    from crane_estimation.sensor_driver import IMU_PITCH_SIGN
    return IMU_PITCH_SIGN * msg.angular_velocity.y

"""The record of one scenario run: per-period signal arrays and the run's scalars.

Both runners return a :class:`ScenarioLog`: the in-process lab
(:mod:`crane_bringup.inprocess`) from its loop, the ROS runner from the recording
(:mod:`crane_bringup.recorded_log`); :mod:`crane_bringup.metrics` computes on it.

Units: SI, radians, seconds.
"""

import numpy as np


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

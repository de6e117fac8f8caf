"""Fig. 6.1-style plot: raw vs filtered angle and rate of both arms (thesis §6.1).

Runs the lab in-process (``crane_sim.plant.Plant`` -> io/adc counts ->
:class:`~crane_estimation.sensor_driver.SensorDriverCore` ->
:class:`~crane_estimation.estimator.EstimatorCore`, exactly the numbers of the
``sensor_driver`` and ``estimator`` nodes): the crane stands still, then both joints
ramp at 8 deg/s (a velocity PI on the true rate stands in for the position
controller), then stand still again.  Saves a PNG (matplotlib Agg).

Usage: ``ros2 run crane_bringup plot_filters [--out PATH] [--seed N]``
(default ``docs/figures/fig_6_1_filters.png``).  :func:`simulate` is also used by
``bench/estimator_accuracy.py``.

Units: s, rad (plotted in deg).
"""

import argparse
import math
import os

from crane_bringup.estimation_chain import run_chain
from crane_estimation.estimator import EstimatorCore
from crane_estimation.sensor_driver import SensorDriverCore

DEG = math.pi / 180.0
RAMP_GAINS = {1: (5.0, 200.0), 2: (5.0 / 3.0, 200.0 / 3.0)}
"""Velocity PI of the stand-in controller [A/(rad/s)], [A/rad] (tuned on the lab plant)."""


def simulate(seed=0, rest_s=10.0, ramp_s=3.0, after_s=3.0, ramp_rate_rad_s=(8 * DEG, -8 * DEG),
             preset='lab', period_s=0.01, estimator_overrides=None):
    """Run the lab in-process and return a dict of numpy arrays (one row per PLC cycle).

    Keys: t, q2, q3 (true joints), w2, w3 (true rates), q2_est, q3_est, w2_est, w3_est
    (estimator joint_states), tilt2, tilt3 (raw accelerometer tilt, absolute),
    gyro2, gyro3 (raw gyro, absolute), rate2_filt, rate3_filt (low-pass minus bias,
    absolute), b2, b3 (true biases), b2_est, b3_est, valid2, valid3.
    """
    import numpy as np
    from crane_description.parameters import load_parameters
    from crane_sim.plant import Plant

    params = load_parameters(preset)
    plant = Plant(params, seed=seed)
    driver = SensorDriverCore.from_parameters(params['sensors'])
    estimator = EstimatorCore.from_parameters(params, estimator_overrides)
    integral = {1: 0.0, 2: 0.0}
    rows = []
    steps = int(round((rest_s + ramp_s + after_s) / period_s))
    for k in range(steps):
        t = k * period_s
        q, dq = list(plant.q), list(plant.dq)
        channels, counts = plant.sample_io()
        bias = plant.sensors.gyro_bias_rad_s
        readings, out = run_chain(driver, estimator, t, channels, counts)
        est = out.estimate
        currents = [0.0, 0.0, 0.0]
        for j in (1, 2):
            if rest_s <= t < rest_s + ramp_s:
                error = ramp_rate_rad_s[j - 1] - dq[j]
                integral[j] += error * period_s
                kp, ki = RAMP_GAINS[j]
                currents[j] = kp * error + ki * integral[j]
            elif t >= rest_s + ramp_s:
                currents[j] = -RAMP_GAINS[j][0] * dq[j]
            currents[j] = max(-7.0, min(7.0, currents[j]))
        plant.set_actuator_currents(currents)
        plant.step(period_s)
        nan = float('nan')
        rows.append((
            t, q[1], q[2], dq[1], dq[2], est.positions_rad[1], est.positions_rad[2],
            est.velocities_rad_s[1], est.velocities_rad_s[2],
            est.lower.accel_angle_rad if est.lower.accel_angle_rad is not None else nan,
            est.upper.accel_angle_rad if est.upper.accel_angle_rad is not None else nan,
            _value(readings, 'lower_arm_gyro'), _value(readings, 'upper_arm_gyro'),
            est.lower.rate_rad_s, est.upper.rate_rad_s,
            bias['gyro_lower_arm'], bias['gyro_upper_arm'],
            est.lower.bias_rad_s, est.upper.bias_rad_s, est.valid[1], est.valid[2]))
    names = ('t', 'q2', 'q3', 'w2', 'w3', 'q2_est', 'q3_est', 'w2_est', 'w3_est', 'tilt2',
             'tilt3', 'gyro2', 'gyro3', 'rate2_filt', 'rate3_filt', 'b2', 'b3', 'b2_est',
             'b3_est', 'valid2', 'valid3')
    data = np.array(rows, dtype=float)
    return {name: data[:, i] for i, name in enumerate(names)}


def _value(readings, slot):
    reading = readings.get(slot)
    return reading.value if reading is not None and reading.value is not None \
        else float('nan')


def plot(run, path):
    """Draw the 2 x 2 figure (angles top, rates bottom; lower arm left) into ``path``."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np

    t = run['t']
    fig, axes = plt.subplots(2, 2, figsize=(13, 8), sharex=True)
    arms = (('Lower arm (Gyro 1), $\\theta_2$', run['tilt2'], run['q2_est'], run['q2'],
             run['gyro2'], run['rate2_filt'], run['w2']),
            ('Upper arm (Gyro 2), absolute $\\theta_2+\\theta_3$', run['tilt3'],
             run['q2_est'] + run['q3_est'], run['q2'] + run['q3'], run['gyro3'],
             run['rate3_filt'], run['w2'] + run['w3']))
    for col, (title, tilt, angle, true_angle, gyro, rate, true_rate) in enumerate(arms):
        ax = axes[0, col]
        ax.plot(t, tilt / DEG, color='0.7', lw=0.6, label='raw: accelerometer tilt (eq. 5.2)')
        ax.plot(t, angle / DEG, color='C0', lw=1.4, label='Kalman estimate')
        ax.plot(t, true_angle / DEG, color='k', lw=0.9, ls='--', label='true (simulation)')
        ax.set_title(title)
        values = np.concatenate([tilt[t >= 1.0], true_angle]) / DEG
        low, high = np.nanpercentile(values, 0.2), np.nanpercentile(values, 99.8)
        margin = 0.1 * (high - low) + 1.0
        ax.set_ylim(low - margin, high + 2.5 * margin)
        ax.set_ylabel('angle [deg]')
        ax.grid(alpha=0.3)
        ax.legend(loc='upper left', fontsize=8, ncol=3)
        ax = axes[1, col]
        ax.plot(t, gyro / DEG, color='0.7', lw=0.6, label='raw gyro (rate + bias + noise)')
        ax.plot(t, rate / DEG, color='C1', lw=1.4, label='low-pass - bias estimate')
        ax.plot(t, true_rate / DEG, color='k', lw=0.9, ls='--', label='true (simulation)')
        settled = t >= 1.0
        values = np.concatenate([gyro[settled], true_rate[settled]]) / DEG
        low, high = np.nanmin(values), np.nanmax(values)
        margin = 0.15 * (high - low) + 0.5
        ax.set_ylim(low - margin, high + 2.5 * margin)
        ax.annotate('start-up transient (P0 = I) clipped', xy=(0.99, 0.02),
                    xycoords='axes fraction', ha='right', fontsize=7, color='0.4')
        ax.set_ylabel('rate [deg/s]')
        ax.set_xlabel('time [s]')
        ax.grid(alpha=0.3)
        ax.legend(loc='upper left', fontsize=8, ncol=3)
    fig.suptitle('Gyro/accelerometer filtering (cf. thesis Fig. 6.1): lab preset, default '
                 'noise, standstill, then both joints ramp at 8 deg/s (in-process '
                 'sensor_driver + estimator cores)', fontsize=11)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv=None):
    """Command line: simulate and save the figure."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', default=os.path.join('docs', 'figures', 'fig_6_1_filters.png'),
                        help='PNG path (default: %(default)s)')
    parser.add_argument('--seed', type=int, default=0, help='sensor noise seed')
    parser.add_argument('--preset', default='lab', choices=('lab', 'thesis'))
    args = parser.parse_args(argv)
    # both joints raise at 8 deg/s (the upper arm's absolute rate is then 16 deg/s); 2.4 s
    # keeps the upper arm inside its -24.4 deg limit
    run = simulate(seed=args.seed, preset=args.preset, rest_s=10.0, ramp_s=2.4, after_s=3.0,
                   ramp_rate_rad_s=(8 * DEG, 8 * DEG))
    print('saved %s' % plot(run, args.out))


if __name__ == '__main__':
    main()

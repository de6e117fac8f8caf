"""Tests of the in-process estimation chain (run_chain) and the Fig. 6.1 tool plot_filters."""

import math

from crane_bringup import plot_filters
from crane_bringup.estimation_chain import run_chain
from crane_description.parameters import load_parameters
from crane_estimation import adc
from crane_estimation.estimator import EstimatorCore
from crane_estimation.sensor_driver import SensorDriverCore
import matplotlib.image
import numpy as np
import pytest

CHANNELS = ['gyro_lower_arm', 'gyro_upper_arm', 'accel_lower_arm', 'accel_upper_arm']
DEG = math.pi / 180.0


def test_run_chain_is_the_node_computation():
    driver = SensorDriverCore.from_parameters(load_parameters('lab')['sensors'])
    core = EstimatorCore.from_parameters(load_parameters('lab'), {'warmup': 0.0})
    volts = (2.5125, 2.5125, 1.5 + 0.5 * math.sin(0.8), 1.5)
    counts = [adc.volts_to_counts(v) for v in volts]
    _, out = run_chain(driver, core, 0.0, CHANNELS, counts)
    assert out.positions[0] == pytest.approx(math.asin(math.sin(0.8) * 9.80665 / 9.81),
                                             abs=1e-3)


def test_plot_filters_follows_the_ramp_and_writes_the_figure(tmp_path):
    """The Fig. 6.1 run: plant -> driver -> estimator; the estimate follows the truth."""
    run = plot_filters.simulate(seed=0, rest_s=5.0, ramp_s=1.0, after_s=0.5,
                                ramp_rate_rad_s=(8 * DEG, 8 * DEG))
    t = run['t']
    assert len(t) == 650 and set(run) >= {'q2', 'q2_est', 'w2_est', 'b2_est', 'tilt3'}
    settled = t >= 1.0
    for joint in ('q2', 'q3'):         # the estimator acceptance: <= 2 deg in the ramp
        error = np.abs(run[joint + '_est'][settled] - run[joint][settled]).max() / DEG
        assert error < 2.0, '%s max error %.3f deg' % (joint, error)
    assert run['q2'][-1] - run['q2'][0] > 5.0 * DEG          # the ramp moved the arm
    path = plot_filters.plot(run, str(tmp_path / 'fig.png'))
    assert matplotlib.image.imread(path).shape[:2] == (880, 1430)

"""ROS-free tests of crane_estimation.estimator (the estimator core) and its parameters."""

import math

import pytest

from crane_estimation.estimator import EstimatorCore

DEG = math.pi / 180.0

#: These tests look at the filters from the first sample on; the warmup hold of
#: joint_states has its own test.
NO_WARMUP = {'warmup': 0.0}


def _sample(k, core, part, stamp0=10_000_000_000):
    return core.add(part, stamp0 + k * 10_000_000, 0.5 * DEG, 9.81 * math.sin(0.7), k * 0.01)


def test_estimator_pairing_matches_step():
    paired = EstimatorCore(NO_WARMUP)
    direct = EstimatorCore(NO_WARMUP)
    outputs = []
    for k in range(5):
        assert _sample(k, paired, 'upper_arm') == []
        got = _sample(k, paired, 'lower_arm')
        assert len(got) == 1
        outputs += got
    for k, out in enumerate(outputs):
        t = 10.0 + k * 0.01
        ref = direct.step(t, 0.5 * DEG, 9.81 * math.sin(0.7), 0.5 * DEG, 9.81 * math.sin(0.7))
        assert out.positions == pytest.approx(ref.positions, rel=1e-12)
        assert out.names == ['lower_arm_joint', 'upper_arm_joint']


def test_estimator_pairing_flushes_missing_and_drops_late():
    core = EstimatorCore(dict(NO_WARMUP, sync_tolerance=0.02))
    assert _sample(0, core, 'lower_arm') == []
    # the upper stream moved on: stamp 0 is flushed with the upper sample missing
    assert _sample(1, core, 'upper_arm') and core.counters['incomplete_samples'] == 1
    # a lone sample is flushed by poll() once it is older than sync_tolerance
    _sample(2, core, 'lower_arm')
    flushed = core.poll(100.0)
    assert flushed and flushed[-1].missing
    assert _sample(0, core, 'upper_arm') == [] and core.counters['late_samples'] == 1


def test_estimator_apply_keeps_state_and_rejects():
    core = EstimatorCore(NO_WARMUP)
    for k in range(50):
        core.step(k * 0.01, 0.5 * DEG, 6.0, 0.5 * DEG, 0.0)
    bias = core.joint.lower.kalman.bias_rad_s
    core.apply({'lower_arm.tau': 0.3, 'lower_arm.measurement_variance': 1e-2,
                'upper_arm.process_noise': [1e-7, 1e-7]})
    assert core.joint.lower.kalman.bias_rad_s == bias
    assert core.joint.lower.tau_s == 0.3
    with pytest.raises(ValueError):
        core.apply({'lower_arm.tau': -1.0})
    with pytest.raises(ValueError, match='unknown'):
        core.apply({'gain': 1.0})


def test_invalid_joint_left_out_with_reason():
    core = EstimatorCore(dict(NO_WARMUP, sensor_timeout=0.05))
    core.step(0.0, 0.0, 6.0, 0.0, 0.0)
    for k in range(1, 10):
        out = core.step(k * 0.01, 0.0, None, 0.0, 0.0)
    assert out.names == []
    assert 'accelerometer' in out.invalid['lower_arm_joint']
    assert 'needs the lower arm' in out.invalid['upper_arm_joint']


def test_warmup_withholds_the_arm_joints_after_start_and_reset():
    core = EstimatorCore({'warmup': 0.5})
    rest = (0.0, 9.81 * 0.7071067811865476, 0.0, 0.0)
    outputs = [core.step(0.01 * k, *rest) for k in range(80)]
    assert all(not out.names for out in outputs[:50])
    assert 'initialising' in outputs[0].invalid['lower_arm_joint']
    assert outputs[50].names == ['lower_arm_joint', 'upper_arm_joint']
    core.reset()
    again = [core.step(0.8 + 0.01 * k, *rest) for k in range(60)]
    assert not again[0].names and again[55].names


def test_samples_closer_than_min_sample_interval_are_rejected():
    """A 100 Hz stream passes; forged samples 2 ms after a real one are counted, not used."""
    core = EstimatorCore()
    outputs = []
    for k in range(20):
        stamp = 1_000_000_000 + k * 10_000_000
        for part in ('lower_arm', 'upper_arm'):
            outputs += core.add(part, stamp, 0.0, 6.9, stamp * 1e-9 + 0.001)
            # a forged sample 2 ms later on the same stream
            outputs += core.add(part, stamp + 2_000_000, 0.0, 6.9, stamp * 1e-9 + 0.0015)
    assert core.counters['too_frequent_samples'] == 40
    assert [o.stamp_ns for o in outputs] == [1_000_000_000 + k * 10_000_000 for k in range(20)]
    off = EstimatorCore({'min_sample_interval': 0.0})
    off.add('lower_arm', 10_000_000, 0.0, 6.9, 0.011)
    off.add('lower_arm', 12_000_000, 0.0, 6.9, 0.0115)
    assert off.counters['too_frequent_samples'] == 0


def test_lone_forged_stamps_between_the_frames_are_rejected_across_streams():
    """Forged samples with their own stamps on other streams do not become samples.

    The real frames (lower, upper, base share a stamp) come every 10 ms; a forger sends
    one sample per stream with a fresh stamp 3, 4 and 5 ms after each frame.  Each would
    be a lone sample time (processed as incomplete): 4 outputs per frame instead of 1.
    """
    core = EstimatorCore()
    outputs = []
    frames = [1_000_000_000 + k * 10_000_000 for k in range(30)]
    for stamp in frames:
        for part in ('lower_arm', 'upper_arm', 'base'):
            outputs += core.add(part, stamp, 0.0, 6.9, stamp * 1e-9 + 0.001)
        for offset_ms, part in ((3, 'lower_arm'), (4, 'upper_arm'), (5, 'base')):
            forged = stamp + offset_ms * 1_000_000
            outputs += core.add(part, forged, 0.0, 6.9, forged * 1e-9 + 0.0001)
    outputs += core.poll(10.0)
    # the forged stamps 3 and 4 ms after a frame are within 5 ms of the frame's stamp on
    # the other streams and are rejected; the one 5 ms after it is exactly
    # min_sample_interval away and passes: one lone sample per frame instead of three
    # (min_sample_interval 0: 120 outputs)
    assert [o.stamp_ns for o in outputs if o.stamp_ns in frames] == frames
    assert len(outputs) == 2 * len(frames)
    assert core.counters['too_frequent_samples'] == 2 * len(frames)
    assert core.counters['incomplete_samples'] == len(frames)


def _frame(k, core, stamp0, tilt, parts=('lower_arm', 'upper_arm')):
    """Both arm samples of frame ``k`` (stamp stamp0 + k periods); return the outputs."""
    outputs = []
    for part in parts:
        outputs += core.add(part, stamp0 + k * 10_000_000, 0.0, 9.81 * math.sin(tilt),
                            100.0 + k * 0.01)
    return outputs


def test_estimator_source_restart_reinitialises_and_carries_on():
    """Issue 24.8: imu stamps 0..12 s, then from 0 again (a replay played a second time).

    The jump back beyond the tolerance re-initialises the filters (the new source's tilt,
    not the old estimate) and the warm-up, and the new samples give joint_states again;
    a sample late by two periods is still dropped and counted.
    """
    core = EstimatorCore({'warmup': 0.5})
    first = []
    for k in range(1201):
        first += _frame(k, core, 0, 0.7)
    assert len(first) == 1201 and first[-1].names == ['lower_arm_joint', 'upper_arm_joint']
    assert first[-1].positions[0] == pytest.approx(0.7, abs=0.01)
    assert _frame(1199, core, 0, 0.7) == [] and core.counters['late_samples'] == 2
    assert core.counters['source_restarts'] == 0
    second = []
    for k in range(100):
        second += _frame(k, core, 0, 0.3)
    assert core.counters['source_restarts'] == 1
    assert core.last_restart == (1200 * 10_000_000, 0)
    assert len(second) == 100 and [out.stamp_ns for out in second[:2]] == [0, 10_000_000]
    assert not second[0].names and 'initialising' in second[0].invalid['lower_arm_joint']
    assert second[60].names == ['lower_arm_joint', 'upper_arm_joint']
    # re-initialised from the new tilt at once, not converging from the old 0.7 rad
    assert second[60].positions[0] == pytest.approx(0.3, abs=0.005)
    assert core.counters['late_samples'] == 2
    assert _frame(97, core, 0, 0.3) == [] and core.counters['late_samples'] == 4


def test_estimator_stamps_back_within_the_tolerance_are_late_not_a_restart():
    core = EstimatorCore(NO_WARMUP)
    for k in range(300):
        _frame(k, core, 0, 0.7)
    # 0.99 s back: late (out of order), the stream goes on with newer samples
    assert _frame(200, core, 0, 0.7) == []
    assert core.counters['source_restarts'] == 0 and core.counters['late_samples'] == 2
    assert len(_frame(300, core, 0, 0.7)) == 1


def test_restart_tolerance_is_a_parameter():
    """restart_tolerance (s): a jump back within it is late, beyond it a restart."""
    core = EstimatorCore(NO_WARMUP)
    core.apply({'restart_tolerance': 5.0})
    for k in range(300):
        _frame(k, core, 0, 0.7)
    assert _frame(0, core, 0, 0.7) == []                 # 2.99 s back < 5 s: late
    assert core.counters['source_restarts'] == 0
    core.apply({'restart_tolerance': 1.0})
    assert len(_frame(0, core, 0, 0.7)) == 1              # now beyond: a restart
    assert core.counters['source_restarts'] == 1
    with pytest.raises(ValueError):
        core.apply({'restart_tolerance': -1.0})


def test_impossible_readings_are_rejected_and_outputs_stay_finite():
    """Finite but impossible imu values (1e308 rad/s) never reach the filters.

    Without the range check such a sample overflowed the angle and rate to inf / NaN in
    joint_states.  Random samples mixing readings inside the sensors' range with extreme
    ones: every extreme one raises, and every output stays finite.
    """
    import random
    core = EstimatorCore({})
    rng = random.Random(1)
    extreme = [1e308, -1e308, 1e300, 1e10, -1e10, 20.0 * core.values['max_angular_rate']]
    stamp = 50_000_000_000
    rejected = 0
    for _ in range(2000):
        stamp += 10_000_000
        for part in ('lower_arm', 'upper_arm'):
            gyro = rng.choice(extreme + [rng.uniform(-1.0, 1.0)] * 4)
            accel = rng.choice(extreme + [rng.uniform(-9.0, 9.0)] * 4)
            try:
                outputs = core.add(part, stamp, gyro, accel, stamp * 1e-9)
            except ValueError as error:
                assert 'beyond max_' in str(error)
                rejected += 1
                continue
            assert abs(gyro) <= core.values['max_angular_rate']
            assert abs(accel) <= core.values['max_specific_force']
            for output in outputs:
                assert all(math.isfinite(v) for v in output.positions), output.positions
                assert all(math.isfinite(v) for v in output.velocities), output.velocities
    assert rejected > 500

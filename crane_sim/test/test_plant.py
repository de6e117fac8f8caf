"""Unit tests of the ROS-free plant core (crane_sim.plant)."""

import math

from crane_estimation.adc import counts_to_volts
from crane_estimation.sensors import AccelerometerConversion, GyroConversion, tilt_angle_rad
import numpy as np
import pytest

from crane_sim.plant import JOINT_NAMES, Plant, WINCH_MODE_BRAKE, WINCH_MODE_SPEED, \
    WINCH_MODE_VOLTAGE

DEG = math.pi / 180.0


def make(preset='lab', **kwargs):
    kwargs.setdefault('noise_scale', 0.0)
    return Plant(preset, **kwargs)


def assert_finite(plant):
    truth = plant.ground_truth()
    for key in ('q', 'dq', 'ddq', 'tip_position', 'load_position', 'load_velocity'):
        assert np.all(np.isfinite(truth[key])), (key, truth[key])
    fb = plant.winch_feedback()
    keys = ('wire_on_reel', 'wire_speed', 'motor_current', 'motor_voltage', 'wire_tension')
    assert all(math.isfinite(fb[k]) for k in keys)


# ---------------------------------------------------------------- actuators, friction (§6.2)
@pytest.mark.parametrize('current_a, direction', [
    (6.0, +1),     # above the ~5.5 A lifting breakaway: lifts (model/io sign: + extends)
    (5.0, 0),      # below breakaway: static friction holds
    (-3.5, -1),    # beyond the ~3 A lowering breakaway: lowers
    (-2.5, 0),     # self-locking: the arm must be driven down past breakaway
    (0.0, 0),      # self-locking: zero current holds the arm (no sinking)
])
def test_lower_actuator_breakaway_lab(current_a, direction):
    plant = make('lab')
    plant.set_actuator_currents([0.0, current_a, 0.0])
    plant.step(0.3)
    moved = plant.q[1] - 45.0 * DEG
    if direction == 0:
        assert abs(moved) < 1e-6
    else:
        assert direction * moved > 1.0 * DEG
    assert abs(plant.q[2] + 45.0 * DEG) < 0.5 * DEG   # the upper arm stays held


@pytest.mark.parametrize('current_a, direction', [(1.5, +1), (0.5, 0), (-1.0, -1), (0.0, 0)])
def test_upper_actuator_moves_expected_way_lab(current_a, direction):
    plant = make('lab')
    plant.set_actuator_currents([0.0, 0.0, current_a])
    plant.step(0.3)
    moved = plant.q[2] + 45.0 * DEG
    if direction == 0:
        assert abs(moved) < 1e-6
    else:
        assert direction * moved > 0.5 * DEG
    assert abs(plant.q[1] - 45.0 * DEG) < 1e-4   # held (stick-band creep only)


def test_thesis_preset_holding_currents_balance_gravity():
    """No friction in 'thesis': the static holding currents keep the arms still.

    The holding force is -axial load (Q^-1 (tau_L - G)); with 16 kg at q0 this is the
    thesis' ~2.1 A lower / ~1.7 A upper (ERRATA 1, thesis preset summary).
    """
    plant = make('thesis', load_mass_kg=16.0)
    plant.step(0.001)
    hold = [-load / per_a for load, per_a in zip(plant.axial_load,
                                                 plant.actuators.force_per_ampere)]
    assert hold[1] == pytest.approx(2.1, abs=0.1)
    assert hold[2] == pytest.approx(1.67, abs=0.05)
    plant = make('thesis', load_mass_kg=16.0)
    plant.set_actuator_currents(hold)
    plant.step(1.0)
    np.testing.assert_allclose(plant.q, [0.0, 45 * DEG, -45 * DEG], atol=2e-3)
    plant.set_actuator_currents([0.0, hold[1] + 0.2, hold[2]])
    plant.step(0.5)
    assert plant.q[1] > 45 * DEG + 0.5 * DEG


def test_currents_are_clamped_to_the_limit():
    plant = make('lab')
    plant.set_actuator_currents([0.0, 100.0, -100.0])
    assert plant.currents_cmd == [0.0, 7.0, -7.0]
    np.testing.assert_allclose(plant.actuator_force[1:],
                               [7.0 * plant.actuators.force_per_ampere[1],
                                -7.0 * plant.actuators.force_per_ampere[2]])


# ---------------------------------------------------------------- end stops, stop sensors
def test_end_stops_hold_and_stop_sensors_switch():
    plant = make('thesis')      # no friction: the unpowered arms fall onto their lower stops
    channels, states = plant.digital_inputs()
    assert channels == ['lower_arm_joint/lower_stop', 'lower_arm_joint/upper_stop',
                        'upper_arm_joint/lower_stop', 'upper_arm_joint/upper_stop']
    assert states == [False] * 4
    plant.step(3.0)
    low = plant.lower_limits
    assert plant.q[1] == pytest.approx(low[1], abs=0.3 * DEG)
    assert plant.q[2] == pytest.approx(low[2], abs=0.3 * DEG)
    np.testing.assert_allclose(plant.dq, 0.0, atol=1e-3)
    assert plant.digital_inputs()[1] == [True, False, True, False]
    assert_finite(plant)


def test_end_stop_survives_full_current_impact():
    """7 A into the upper stop at full speed, for a long time: no blow-up, stays at the stop."""
    plant = make('thesis')
    plant.set_actuator_currents([0.0, 7.0, 7.0])
    plant.step(4.0)
    high = plant.upper_limits
    assert plant.q[1] == pytest.approx(high[1], abs=0.5 * DEG)
    assert plant.q[2] == pytest.approx(high[2], abs=0.5 * DEG)
    assert plant.digital_inputs()[1] == [False, True, False, True]
    assert_finite(plant)


@pytest.mark.parametrize('joint, side', [(1, -1), (1, +1), (2, -1), (2, +1)])
def test_stop_sensor_switches_at_its_distance_before_the_stop(joint, side):
    plant = make('lab')
    distance = plant.stop_sensor_distance_rad[joint]
    limit = plant.lower_limits[joint] if side < 0 else plant.upper_limits[joint]
    index = plant.digital_channels.index('%s/%s' % (
        JOINT_NAMES[joint], 'lower_stop' if side < 0 else 'upper_stop'))
    plant.q[joint] = limit - side * (distance + 1e-4)
    assert not plant.digital_inputs()[1][index]
    plant.q[joint] = limit - side * (distance - 1e-4)
    assert plant.digital_inputs()[1][index]


# ---------------------------------------------------------------- ADC emulation
def _decode(plant, counts_by_name):
    gyro = GyroConversion()
    accel = AccelerometerConversion()
    out = {}
    for name, count in counts_by_name.items():
        volts = counts_to_volts(count)
        out[name] = gyro.to_si(volts) if name.startswith('gyro') else accel.to_si(volts)
    return out


def test_adc_counts_decode_to_true_rates_and_angles_without_noise():
    """Decode with crane_estimation (eq. 5.1, Tables 5.1/5.2); gyro = rate + bias."""
    plant = make('thesis')     # falls freely: non-zero rates
    plant.step(0.2)
    channels, counts = plant.sample_io()
    values = _decode(plant, dict(zip(channels, counts)))
    bias = plant.sensors.gyro_bias_rad_s
    gyro_lsb = 20.0 / 65535 / 0.025 * DEG       # one count in rad/s
    assert values['gyro_lower_arm'] - bias['gyro_lower_arm'] == pytest.approx(
        plant.dq[1], abs=gyro_lsb)
    assert values['gyro_upper_arm'] - bias['gyro_upper_arm'] == pytest.approx(
        plant.dq[1] + plant.dq[2], abs=gyro_lsb)
    # at rest the accelerometers read the absolute arm inclination (eq. 5.2, ERRATA 46)
    plant = make('lab', initial_positions=[0.0, 60 * DEG, -70 * DEG])
    plant.step(0.05)
    values = _decode(plant, dict(zip(*plant.sample_io())))
    assert tilt_angle_rad(values['accel_lower_arm'], 9.81) == pytest.approx(60 * DEG,
                                                                            abs=0.05 * DEG)
    assert tilt_angle_rad(values['accel_upper_arm'], 9.81) == pytest.approx(-10 * DEG,
                                                                            abs=0.05 * DEG)


def test_adc_noise_averages_to_the_truth():
    plant = make('lab', noise_scale=1.0, seed=3)
    rates, angles = [], []
    for _ in range(400):
        plant.step(0.01)
        values = _decode(plant, dict(zip(*plant.sample_io())))
        rates.append(values['gyro_lower_arm'])
        angles.append(tilt_angle_rad(values['accel_lower_arm'], 9.81))
    # 0.35 deg/s white noise (std of the mean 0.018 deg/s) on top of the ~0.5 deg/s bias
    bias = plant.sensors.gyro_bias_rad_s['gyro_lower_arm']
    assert np.mean(rates) == pytest.approx(bias, abs=0.1 * DEG)
    assert np.std(rates) == pytest.approx(0.35 * DEG, rel=0.2)
    assert np.mean(angles) == pytest.approx(45 * DEG, abs=0.3 * DEG)


@pytest.mark.parametrize('q, dq, ddq', [
    ([0.0, 0.8, -0.7], [0.0, 0.3, -0.5], [0.0, 2.0, -3.0]),
    ([0.7, 1.1, -1.2], [0.4, -0.2, 0.6], [1.5, -1.0, 0.5])])
def test_closed_form_com_accelerations_match_numeric(q, dq, ddq):
    plant = make('lab')
    plant.q, plant.dq, plant.ddq = list(q), list(dq), list(ddq)
    exact = plant._com_accelerations()
    numeric = plant._com_accelerations_numeric(h=1e-3)
    for body in ('lower_arm', 'upper_arm'):
        np.testing.assert_allclose(exact[body][0], numeric[body][0], atol=1e-12)
        np.testing.assert_allclose(exact[body][1], numeric[body][1], atol=1e-4)


def test_accelerometer_sees_arm_acceleration():
    """The emulated specific force includes the CoM acceleration (not only gravity)."""
    plant = make('thesis')
    plant.step(0.149)        # free fall under gravity: large accelerations, no stop yet
    com_prev = plant.crane.body_poses(plant.q)['lower_arm'][1]
    plant.step(0.001)
    com_now = plant.crane.body_poses(plant.q)['lower_arm'][1]
    arms = plant._com_accelerations()
    plant.step(0.001)
    com_next = plant.crane.body_poses(plant.q)['lower_arm'][1]
    finite_difference = (com_next - 2.0 * com_now + com_prev) / 1e-6
    np.testing.assert_allclose(arms['lower_arm'][1], finite_difference, atol=0.02)
    assert np.linalg.norm(arms['lower_arm'][1]) > 0.5


# ---------------------------------------------------------------- invalid inputs
@pytest.mark.parametrize('bad', [
    [0.0, float('nan'), 0.0], [0.0, float('inf'), 0.0], [1.0, 2.0], [1.0, 2.0, 3.0, 4.0],
    None, 'abc'])
def test_bad_currents_rejected_and_previous_kept(bad):
    plant = make('lab')
    plant.set_actuator_currents([0.0, 1.0, 0.5])
    with pytest.raises(ValueError, match='actuator currents'):
        plant.set_actuator_currents(bad)
    assert plant.currents_cmd == [0.0, 1.0, 0.5]


def test_huge_finite_currents_are_clamped_not_rejected():
    """Finite values whose sum overflows to inf are still finite (the check is per value)."""
    plant = make('lab')
    plant.set_actuator_currents([1e308, 1e308, -1e308])
    assert plant.currents_cmd == [7.0, 7.0, -7.0]
    with pytest.raises(ValueError, match=r'actuator currents\[upper_arm_joint\] must be finite'):
        plant.set_actuator_currents([1e308, 1e308, float('-inf')])
    assert plant.currents_cmd == [7.0, 7.0, -7.0]


@pytest.mark.parametrize('mode, voltage, speed, match', [
    (3, 0.0, 0.0, 'winch mode'), (-1, 0.0, 0.0, 'winch mode'), (1.5, 0.0, 0.0, 'winch mode'),
    (1, float('nan'), 0.0, 'voltage'), (2, 0.0, float('inf'), 'speed')])
def test_bad_winch_command_rejected(mode, voltage, speed, match):
    plant = make('lab')
    plant.set_winch_command(WINCH_MODE_VOLTAGE, voltage=3.0)
    with pytest.raises(ValueError, match=match):
        plant.set_winch_command(mode, voltage, speed)
    assert (plant.winch_mode, plant.winch_voltage_cmd) == (WINCH_MODE_VOLTAGE, 3.0)


@pytest.mark.parametrize('kwargs, match', [
    ({'load_mass_kg': -1.0}, 'load_mass_kg'), ({'load_mass_kg': float('nan')}, 'load_mass_kg'),
    ({'initial_positions': [0.0, 0.0, -0.5]}, 'outside the joint limits'),
    ({'initial_positions': [0.0, 0.7]}, '3 elements'),
    ({'initial_wire_on_reel': 150.0}, 'initial_wire_on_reel'),
    ({'physics_dt': 0.0}, 'physics_dt'), ({'ground_height': float('inf')}, 'ground_height'),
    ({'noise_scale': -1.0}, 'noise_scale')])
def test_bad_constructor_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        make('lab', **kwargs)


def test_period_must_be_whole_physics_steps():
    plant = make('lab')
    assert plant.steps_per_period(0.01) == 10
    with pytest.raises(ValueError, match='whole multiple'):
        plant.step(0.0015)
    with pytest.raises(ValueError, match='period'):
        plant.step(float('nan'))


def test_random_extreme_commands_never_produce_nan():
    rng = np.random.default_rng(7)
    for preset in ('lab', 'thesis'):
        plant = make(preset, load_mass_kg=16.0, noise_scale=1.0, ground_height=0.3)
        for _ in range(150):
            plant.set_actuator_currents(rng.uniform(-10.0, 10.0, 3))
            plant.set_winch_command(int(rng.integers(0, 3)), rng.uniform(-30, 30),
                                    rng.uniform(-1, 1))
            plant.step(0.02)
            plant.sample_io()
            assert_finite(plant)
            assert 0.0 <= plant.wire_on_reel <= plant.winch.wire_length_m
            for j in (1, 2):
                assert plant.lower_limits[j] - 0.06 <= plant.q[j] <= plant.upper_limits[j] + 0.06


# ---------------------------------------------------------------- winch
@pytest.mark.parametrize('preset', ['lab', 'thesis'])
@pytest.mark.parametrize('speed', [0.05, -0.08])
def test_winch_speed_mode_tracks(preset, speed):
    plant = make(preset, load_mass_kg=6.0)
    plant.set_winch_command(WINCH_MODE_SPEED, speed=speed)
    plant.step(1.5)
    assert plant.winch_feedback()['wire_speed'] == pytest.approx(speed, abs=2e-3)
    assert not plant.winch_feedback()['brake_engaged']


def test_winch_brake_holds_the_load_and_voltage_mode_moves_it():
    plant = make('lab', load_mass_kg=16.0)
    wire0 = plant.wire_on_reel
    plant.step(1.0)
    fb = plant.winch_feedback()
    assert fb['brake_engaged'] and fb['wire_on_reel'] == wire0 and fb['wire_speed'] == 0.0
    assert fb['wire_tension'] == pytest.approx(16.0 * 9.81)
    plant.set_winch_command(WINCH_MODE_VOLTAGE, voltage=10.0)   # positive reels in
    plant.step(0.5)
    fb = plant.winch_feedback()
    assert fb['wire_on_reel'] > wire0 and fb['wire_speed'] < 0.0
    assert fb['motor_voltage'] == 10.0
    plant.set_winch_command(WINCH_MODE_VOLTAGE, voltage=-10.0)
    plant.step(0.5)
    assert plant.winch_feedback()['wire_speed'] > 0.0
    plant.set_winch_command(WINCH_MODE_BRAKE)
    plant.step(0.01)
    held = plant.wire_on_reel
    plant.step(0.5)
    assert plant.wire_on_reel == held


def test_wire_on_reel_stays_within_the_reel():
    plant = make('thesis', initial_wire_on_reel=99.9)
    plant.set_winch_command(WINCH_MODE_VOLTAGE, voltage=24.0)
    plant.step(2.0)
    assert plant.wire_on_reel == pytest.approx(plant.winch.wire_length_m)
    assert plant.wire_on_reel <= plant.winch.wire_length_m


# ---------------------------------------------------------------- load and ground
def test_load_hangs_below_the_tip():
    plant = make('lab', load_mass_kg=6.0, initial_wire_on_reel=99.0)
    tip = plant.tip_position()
    np.testing.assert_allclose(plant.load_position, [tip[0], tip[1], tip[2] - 1.0])
    assert not plant.landed


def test_touchdown_slackens_wire_and_records_speed():
    plant = make('lab', load_mass_kg=6.0, ground_height=0.6)
    z0 = plant.load_position[2]            # 0.88 m: 0.28 m above the ground
    assert z0 > 0.6
    plant.set_winch_command(WINCH_MODE_SPEED, speed=0.05)
    for _ in range(1000):
        plant.step(0.01)
        if plant.landed:
            break
    assert plant.landed and plant.touchdown_count == 1
    assert plant.touchdown_speed == pytest.approx(0.05, abs=3e-3)
    assert plant.load_position[2] == pytest.approx(0.6)
    assert plant.time == pytest.approx((z0 - 0.6) / 0.05 + 0.1, abs=0.2)
    fb = plant.winch_feedback()
    assert fb['slack_wire'] and fb['wire_tension'] == 0.0
    # the crane no longer carries the load: the lower actuator's axial load drops
    plant.step(0.01)
    unloaded = plant.axial_load[1]
    reference = make('lab', load_mass_kg=0.0)
    reference.step(0.001)
    assert unloaded == pytest.approx(reference.axial_load[1], rel=1e-3)
    # reel in again: lift-off, the load hangs and pulls again
    plant.set_winch_command(WINCH_MODE_SPEED, speed=-0.05)
    plant.step(1.0)
    assert not plant.landed and not plant.winch_feedback()['slack_wire']
    assert plant.touchdown_count == 1


def test_initial_load_on_the_ground_is_landed_without_touchdown_event():
    plant = make('lab', load_mass_kg=6.0, ground_height=1.0)
    assert plant.landed and plant.touchdown_count == 0 and plant.touchdown_speed is None


# ---------------------------------------------------------------- kinematics helpers, state
@pytest.mark.parametrize('q', [[0.0, 0.6, -0.5], [0.4, 1.2, -1.4], [-1.0, 0.9, -0.8]])
def test_cheap_tip_height_matches_crane_model(q):
    plant = make('lab')
    plant.q = list(q)
    plant.dq = [0.3, -0.2, 0.5]
    z, vz = plant._tip_height()
    assert z == pytest.approx(float(plant.crane.tip_position(q)[2]), abs=1e-12)
    jac = plant.crane.tip_jacobian(q)
    assert vz == pytest.approx(float(jac[2] @ np.array(plant.dq)), abs=1e-12)


def test_snapshot_restore_reproduces_the_run():
    plant = make('lab', load_mass_kg=6.0, noise_scale=1.0, seed=11)
    plant.set_actuator_currents([0.0, 6.0, 1.2])
    plant.set_winch_command(WINCH_MODE_SPEED, speed=0.05)
    plant.step(0.2)
    state = plant.snapshot()
    plant.step(0.3)
    first = (plant.ground_truth(), plant.sample_io())
    plant.restore(state)
    plant.step(0.3)
    second = (plant.ground_truth(), plant.sample_io())
    assert first == second


class _NoRestShortcut(Plant):
    """A plant that forgets each step that it found the crane at rest (no shortcut)."""

    def step(self, period_s):
        for _ in range(self.steps_per_period(period_s)):
            self._frozen = None
            self._physics_step()


def _count_terms(plant):
    calls = [0]
    terms = plant._terms

    def counted(*args):
        calls[0] += 1
        return terms(*args)
    plant._terms = counted
    return calls


def test_rest_shortcut_gives_the_floats_of_the_full_step():
    """A crane at rest skips the model (same state) or reuses its terms (new force).

    Both shortcuts must give the very floats of the full step: held arms whose current
    changes every period inside the self-locking band, a breakaway and a move, and a new
    hold, with the winch moving.  The friction readout is the same float too, except in
    the period where the crane comes to rest: the full step then re-evaluates it at
    dq = 0, the shortcut keeps the value of the step that found dq < 1e-12 (it differs
    in the 11th digit).  The held crane is not evaluated again, whatever its current.
    """
    plants = [make('lab'), _NoRestShortcut('lab', noise_scale=0.0)]
    counts = [_count_terms(plant) for plant in plants]
    for plant in plants:
        plant.set_winch_command(WINCH_MODE_VOLTAGE, voltage=2.0)

    def hold(k):
        return [0.0, 0.5 * math.sin(0.3 * k), -0.4 * math.cos(0.2 * k)]
    currents = [hold(k) for k in range(60)] + [[0.0, 7.0, 0.0]] * 10 + [hold(k) for k in range(60)]
    q_start = list(plants[0].q)
    was_at_rest = False
    rest_periods = 0
    for amps in currents:
        rows = []
        evaluations = counts[0][0]
        for plant in plants:
            plant.set_actuator_currents(amps)
            plant.step(0.01)
            rows.append(((plant.q, plant.dq, plant.ddq, plant.wire_on_reel, plant.wire_rate),
                         plant.friction + plant.axial_load))
        assert rows[0][0] == rows[1][0], amps
        at_rest = plants[0].dq == [0.0, 0.0, 0.0]
        if was_at_rest and at_rest:
            assert rows[0][1] == rows[1][1], amps
            rest_periods += 1
            if rest_periods > 1:
                # a new current on the held crane: the terms of the last period reused
                # (the first period at rest evaluates them at dq = 0 exactly)
                assert counts[0][0] == evaluations, amps
        else:
            assert rows[0][1] == pytest.approx(rows[1][1], rel=1e-9, abs=1e-9), amps
            rest_periods = 0
        was_at_rest = at_rest
    assert plants[0].q[1] - q_start[1] > 5.0 * DEG          # the 7 A lifted the lower arm
    assert was_at_rest and rest_periods > 40                 # and it is held again
    assert counts[1][0] > 10 * len(currents), counts         # the full step: every step


def test_rest_shortcut_within_a_period_follows_touchdown_and_lift_off():
    """A held crane whose load lands and lifts off inside a period: same floats."""
    plants = [make('lab', load_mass_kg=6.0, ground_height=0.6),
              _NoRestShortcut('lab', load_mass_kg=6.0, ground_height=0.6, noise_scale=0.0)]
    for plant in plants:
        plant.set_actuator_currents([0.0, 0.0, 0.0])
    events = []
    for k in range(400):
        rows = []
        for plant in plants:
            plant.set_winch_command(WINCH_MODE_SPEED, speed=0.2 if k < 200 else -0.2)
            plant.step(0.01)
            rows.append((plant.q, plant.dq, plant.wire_on_reel, plant.wire_rate,
                         plant.landed, plant.touchdown_time, plant.touchdown_speed,
                         plant.friction, plant.axial_load))
        assert rows[0] == rows[1], k
        events.append(plants[0].landed)
    touchdown = events.index(True)
    lift_off = touchdown + events[touchdown:].index(False)
    assert 0 < touchdown < 200 < lift_off < 400
    t_touch = plants[0].touchdown_time
    assert abs(t_touch / 0.01 - round(t_touch / 0.01)) > 0.05    # inside a period
    assert plants[0].dq == [0.0, 0.0, 0.0]                           # held throughout


def test_a_held_crane_at_a_micro_radian_per_second_counts_as_at_rest():
    """Stick friction holds every drive: below 1e-6 rad/s the crane is taken at rest.

    Without the rule the stick-band speed decays to 1e-12 rad/s over 30-70 more RK4 steps
    per move; the position it still travels on the way is below 1e-8 rad.
    """
    plants = [make('lab'), make('lab')]
    plants[1]._held_quiet = 0.0                 # the 1e-12 rule only
    counts = [_count_terms(plant) for plant in plants]
    periods_to_rest = []
    for plant in plants:
        plant.set_actuator_currents([0.0, 7.0, 0.0])
        plant.step(0.1)                         # lift the lower arm
        plant.set_actuator_currents([0.0, 0.0, 0.0])
        for k in range(100):                    # the self-locking screws hold it
            plant.step(0.01)
            if plant.dq == [0.0, 0.0, 0.0]:
                periods_to_rest.append(k)
                break
        plant.step(0.5)
        assert plant.dq == [0.0, 0.0, 0.0]
    assert plants[0].q[1] > 45.5 * DEG
    assert max(abs(a - b) for a, b in zip(plants[0].q, plants[1].q)) < 1e-8
    assert periods_to_rest[0] < periods_to_rest[1]
    assert counts[0][0] + 100 < counts[1][0], counts


def test_physics_dt_change_keeps_the_clock_continuous():
    """A run-time physics_dt change (plant node parameter) must not rewind time.

    Time was step_count * physics_dt: halving the step at t = 0.97 s set it to 0.485 s and
    the next ADC sample raised 'dt_s must be >= 0' (the plant node died in the parameter
    fuzzing test).
    """
    plant = make('lab', seed=3)
    plant.step(0.97)
    plant.sample_io()
    assert plant.time == pytest.approx(0.97, abs=1e-12)
    plant.physics_dt = 0.0005
    assert plant.time == pytest.approx(0.97, abs=1e-12)
    plant.step(0.01)
    assert plant.steps_per_period(0.01) == 20
    assert plant.time == pytest.approx(0.98, abs=1e-12)
    plant.sample_io()                     # a positive sample interval again
    plant.physics_dt = 0.002
    plant.step(0.02)
    assert plant.time == pytest.approx(1.00, abs=1e-12)
    with pytest.raises(ValueError):
        plant.physics_dt = 0.0
    assert plant.physics_dt == 0.002


def test_hold_zeroes_currents_and_brakes():
    plant = make('lab')
    plant.set_actuator_currents([1.0, 2.0, 3.0])
    plant.set_winch_command(WINCH_MODE_VOLTAGE, voltage=5.0)
    plant.hold()
    assert plant.currents_cmd == [0.0, 0.0, 0.0]
    assert plant.winch_feedback()['brake_engaged']

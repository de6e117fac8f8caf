"""Tests of the SINT16 <-> volts conversion (eq. 5.1, ERRATA 45)."""

import numpy as np
import pytest

from crane_estimation import adc


@pytest.mark.parametrize('count, volts', [
    (0, 0.0),
    (32767, 9.99984740978103),          # +rail: 20/65535 * 32767
    (-32768, -10.00015259021897),       # -rail: asymmetric, as printed (ERRATA 45)
    (1, 20.0 / 65535.0),
    (-1, -20.0 / 65535.0),
])
def test_counts_to_volts_eq_5_1(count, volts):
    np.testing.assert_allclose(adc.counts_to_volts(count), volts, rtol=0, atol=1e-12)


def test_counts_to_volts_accepts_numpy_integers():
    assert adc.counts_to_volts(np.int16(-32768)) == adc.counts_to_volts(-32768)


@pytest.mark.parametrize('volts, count', [
    (0.0, 0), (10.0, 32767), (-10.0, -32768), (12.0, 32767), (-50.0, -32768),
    (20.0 / 65535.0, 1), (-20.0 / 65535.0, -1), (0.49 * 20.0 / 65535.0, 0),
    (0.51 * 20.0 / 65535.0, 1), (2.5, 8192),
])
def test_volts_to_counts_rounds_and_clips(volts, count):
    assert adc.volts_to_counts(volts) == count


def test_round_trip_within_half_lsb():
    volts = np.linspace(-9.9998, 9.9998, 2001)
    back = np.array([adc.counts_to_volts(adc.volts_to_counts(v)) for v in volts])
    assert np.abs(back - volts).max() <= 0.5 * adc.VOLTS_PER_COUNT + 1e-12
    for count in (-32768, -32767, -1, 0, 1, 12345, 32767):
        assert adc.volts_to_counts(adc.counts_to_volts(count)) == count


@pytest.mark.parametrize('count, at_rail', [
    (32767, True), (-32768, True), (-32767, True), (32766, False), (-32766, False), (0, False),
])
def test_rail_detection(count, at_rail):
    assert adc.is_at_rail(count) is at_rail


def test_clipped_inputs_are_flagged_at_both_rails():
    assert adc.is_at_rail(adc.volts_to_counts(10.0))
    assert adc.is_at_rail(adc.volts_to_counts(-10.0))
    assert not adc.is_at_rail(adc.volts_to_counts(9.99))


@pytest.mark.parametrize('bad, match', [
    (32768, 'outside the int16 range'), (-32769, 'outside the int16 range'),
    (1.5, 'must be an integer'), ('7', 'must be an integer'), (True, 'must be an integer'),
])
def test_bad_counts_raise(bad, match):
    with pytest.raises(ValueError, match=match):
        adc.counts_to_volts(bad)


@pytest.mark.parametrize('bad', [float('nan'), float('inf'), -float('inf')])
def test_non_finite_volts_raise(bad):
    with pytest.raises(ValueError, match='finite'):
        adc.volts_to_counts(bad)


def test_decode_frame():
    frame = adc.decode_frame(['a', 'b', 'c'], [0, 32767, 8192])
    assert frame['a'] == (0.0, False)
    assert frame['b'][1] is True
    np.testing.assert_allclose(frame['c'][0], 8192 * 20.0 / 65535.0)
    numpy_frame = adc.decode_frame(['a', 'b', 'c'], np.array([0, 32767, 8192], np.int16))
    assert numpy_frame == frame


@pytest.mark.parametrize('names, counts, match', [
    (['a', 'b'], [0], 'has 2 channel names but 1 counts'),
    (['a', 'a'], [0, 1], 'duplicate ADC channel'),
    (['a'], [40000], 'outside the int16 range'),
    (['a', 'b'], [0, -32769], 'outside the int16 range'),
    (['a'], [True], 'must be an integer'),
    (['a'], [1.5], 'must be an integer'),
    (['a'], ['7'], 'must be an integer'),
])
def test_decode_frame_rejects_malformed(names, counts, match):
    with pytest.raises(ValueError, match=match):
        adc.decode_frame(names, counts)

"""Stamps and clocks going back: out of order (rejected) or a restarted source (issue 24.8)."""

import pytest

from crane_common.stamps import (classify_stamp, DEFAULT_RESTART_TOLERANCE_S, DUPLICATE,
                                 IN_ORDER, MonotonicTime, OUT_OF_ORDER, RESTART,
                                 SourceRestartDetector)

PERIOD_NS = 10000000          # the lab's 100 Hz PLC cycle


def _run(detector, stamps_ns):
    return [detector.classify(s) for s in stamps_ns]


def test_stamps_in_order_are_accepted():
    detector = SourceRestartDetector()
    assert _run(detector, [k * PERIOD_NS for k in range(1, 6)]) == [IN_ORDER] * 5
    assert detector.last_ns == 5 * PERIOD_NS
    assert (detector.restarts, detector.out_of_order, detector.duplicates) == (0, 0, 0)


def test_duplicate_is_counted_and_keeps_the_last_stamp():
    detector = SourceRestartDetector()
    kinds = _run(detector, [PERIOD_NS, PERIOD_NS, 2 * PERIOD_NS])
    assert kinds == [IN_ORDER, DUPLICATE, IN_ORDER]
    assert detector.duplicates == 1 and detector.last_ns == 2 * PERIOD_NS


def test_out_of_order_by_a_few_periods_is_rejected_not_a_restart():
    detector = SourceRestartDetector()
    _run(detector, [k * PERIOD_NS for k in range(1, 11)])
    # two periods late, and the tolerance exactly: out of order; the stream goes on
    assert detector.classify(8 * PERIOD_NS) == OUT_OF_ORDER
    assert detector.classify(10 * PERIOD_NS - 1000000000) == OUT_OF_ORDER
    assert detector.out_of_order == 2 and detector.restarts == 0
    assert detector.last_ns == 10 * PERIOD_NS
    assert detector.classify(11 * PERIOD_NS) == IN_ORDER


def test_jump_back_beyond_the_tolerance_is_a_restart_and_the_new_stamps_go_on():
    detector = SourceRestartDetector()
    _run(detector, [k * PERIOD_NS for k in range(0, 1201)])      # 0 .. 12 s
    assert detector.classify(0) == RESTART
    assert detector.restarts == 1 and detector.last_ns == 0
    assert detector.last_jump_ns == 1200 * PERIOD_NS
    # the second replay's samples are all taken (the bug: all 1201 were rejected)
    assert _run(detector, [k * PERIOD_NS for k in range(1, 1201)]) == [IN_ORDER] * 1200
    line = detector.describe_restart('io/adc')
    assert 'io/adc' in line and '12.000 s' in line and 'restarted' in line


def test_just_beyond_the_tolerance_is_a_restart():
    detector = SourceRestartDetector(tolerance_s=0.05)
    detector.classify(10 * PERIOD_NS)
    assert detector.classify(5 * PERIOD_NS) == OUT_OF_ORDER     # 50 ms: within
    assert detector.classify(5 * PERIOD_NS - 1) == RESTART      # 50 ms + 1 ns


def test_default_tolerance_and_seconds():
    assert DEFAULT_RESTART_TOLERANCE_S == 1.0
    detector = SourceRestartDetector()
    assert detector.tolerance_s == 1.0
    assert detector.classify_s(100.0) == IN_ORDER
    assert detector.classify_s(99.98) == OUT_OF_ORDER
    assert detector.classify_s(98.5) == RESTART


def test_zero_tolerance_takes_every_step_back_as_a_restart():
    detector = SourceRestartDetector(tolerance_s=0.0)
    detector.classify(2 * PERIOD_NS)
    assert detector.classify(2 * PERIOD_NS) == DUPLICATE
    assert detector.classify(PERIOD_NS) == RESTART


@pytest.mark.parametrize('bad', [-0.1, float('nan'), float('inf')])
def test_bad_tolerance_is_rejected(bad):
    with pytest.raises(ValueError, match='restart tolerance'):
        SourceRestartDetector(tolerance_s=bad)
    with pytest.raises(ValueError, match='restart tolerance'):
        MonotonicTime(tolerance_s=bad)


def test_reset_forgets_the_last_stamp():
    detector = SourceRestartDetector()
    detector.classify(5 * PERIOD_NS)
    detector.reset()
    assert detector.classify(PERIOD_NS) == IN_ORDER and detector.restarts == 0


def test_classify_stamp_function():
    assert classify_stamp(5, None, 0) == IN_ORDER
    assert classify_stamp(5, 5, 10) == DUPLICATE
    assert classify_stamp(3, 5, 10) == OUT_OF_ORDER
    assert classify_stamp(3, 50, 10) == RESTART


def test_monotonic_time_absorbs_a_clock_jump_back():
    """/clock back under use_sim_time: the node time runs on, ages stay continuous."""
    time = MonotonicTime(tolerance_s=1.0)
    assert time.now_s(100.0) == 100.0
    last_arrival = time.now_s(100.5)
    # the clock source restarted from 0: the node time continues from 100.5
    assert time.now_s(0.0) == pytest.approx(100.5)
    assert time.jumps == 1 and time.last_jump_s == pytest.approx(100.5)
    # a timeout of 0.1 s measured from the last arrival expires 0.1 s of clock later
    # (the bug: now - last_arrival = -100.4 s, never > 0.1 s until the clock caught up)
    assert time.now_s(0.2) - last_arrival == pytest.approx(0.2)


def test_monotonic_time_small_step_back_is_held_not_counted():
    time = MonotonicTime(tolerance_s=1.0)
    time.now_s(10.0)
    assert time.now_s(9.9) == 10.0
    assert time.jumps == 0
    assert time.now_s(10.2) == pytest.approx(10.2)         # the clock again


def test_monotonic_time_jump_callback_then_reading_counts_once():
    time = MonotonicTime(tolerance_s=1.0)
    time.now_s(50.0)
    # rclpy's post-jump callback comes first, with the delta; the next reading agrees
    assert time.jumped(-50.0)
    assert time.now_s(0.0) == pytest.approx(50.0)
    assert time.jumps == 1
    assert not time.jumped(5.0) and time.jumps == 1     # a forward jump is not absorbed

"""Checks on recorded fault-scenario windows: holds, current steps, stamp gaps.

Used by :mod:`crane_bringup.testing.faults` and ``test_fault_checks.py``; ROS-free (the
messages are the recorded ``(time, msg)`` pairs of
:class:`crane_bringup.testing.fault_lab.Recorder`).
"""

#: A drop to zero current counts as a hold when a holding status with a reason is
#: received this close to it (status and command leave the controller in one cycle) [s].
HOLD_STATUS_WINDOW_S = 0.2


def zero_currents(msg):
    """Return True if ActuatorCurrents ``msg`` commands zero current on every joint."""
    return len(msg.current) > 0 and all(c == 0.0 for c in msg.current)


def braking(msg):
    """Return True if WinchCommand ``msg`` is the brake (mode 0)."""
    return msg.mode == 0


def max_step(values):
    """Return the largest step between consecutive ``values``."""
    return max((abs(b - a) for a, b in zip(values, values[1:])), default=0.0)


def stamp_s(msg):
    """Return the header stamp of ``msg`` [s]."""
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def steps_outside_holds(window, statuses, joints=3):
    """Return (largest current step that is not a drop into a hold, drops, unexplained drops).

    ``window``: [(time, ActuatorCurrents)], ``statuses``: [(time, ControllerStatus)] (both
    reception times).  A step down to zero current on every joint is the controller's
    hold (stale joint_states, estop: issue 5's safe action), not a jump, when a status
    that reports holding with a reason arrives within HOLD_STATUS_WINDOW_S of it; every
    other step - above all the one out of a hold, which must fade in - counts.
    """
    largest, drops, unexplained = 0.0, 0, 0
    holds = [t for t, m in statuses if m.holding and m.hold_reason]
    for (_, a), (t_b, b) in zip(window, window[1:]):
        if zero_currents(b) and not zero_currents(a):
            drops += 1
            if any(t_b - HOLD_STATUS_WINDOW_S <= t <= t_b + HOLD_STATUS_WINDOW_S
                   for t in holds):
                continue
            unexplained += 1
        for j in range(min(joints, len(a.current), len(b.current))):
            largest = max(largest, abs(b.current[j] - a.current[j]))
    return largest, drops, unexplained


def resume_diagnosis(window, statuses=()):
    """Return a text on why currents stepped after a resume (re-holds, command gaps).

    ``window``: [(time, ActuatorCurrents)].  Counts the drops back to zero current
    (the loop opened again: joint_states stale) and the largest gap between the
    stamps of consecutive commands (a stalled estimator / controller process: the
    resume ramp, which runs on sample stamps, jumps over such a gap).  ``statuses``:
    [(time, ControllerStatus)] of the same window; the hold reasons that came after the
    first controlling status are named, with their time after it.
    """
    rehold = sum(1 for (_, a), (_, b) in zip(window, window[1:])
                 if zero_currents(b) and not zero_currents(a))
    gaps = [stamp_s(b) - stamp_s(a) for (_, a), (_, b) in zip(window, window[1:])]
    text = '%d drop(s) back to zero current (loop opened again); largest gap between ' \
        'command stamps %.3f s' % (rehold, max(gaps, default=0.0))
    controlling = [t for t, m in statuses if not m.holding]
    if controlling:
        reasons = []
        for t, m in statuses:
            if t > controlling[0] and m.holding and (not reasons or
                                                     reasons[-1][1] != m.hold_reason):
                reasons.append((t - controlling[0], m.hold_reason))
        if reasons:
            text += '; held again after resuming: %s' % ', '.join(
                '%.2f s %s' % item for item in reasons[:4])
    return text


def chain_gaps(lab, since):
    """Return the largest stamp gap of each stage's output after ``since`` (which stutters).

    sim/joint_states is the plant's, imu/lower_arm the sensor driver's (behind the fault
    relay), joint_states the estimator's; a gap first seen downstream was made there.
    """
    parts = []
    for topic in ('sim/joint_states', 'imu/lower_arm', 'joint_states'):
        stamps = [stamp_s(m) for _, m in lab.rec[topic].since(since)]
        gaps = [b - a for a, b in zip(stamps, stamps[1:])]
        parts.append('%s %s' % (topic, '%.3f s' % max(gaps) if gaps else 'no samples'))
    return 'largest stamp gap after the restart: ' + ', '.join(parts)

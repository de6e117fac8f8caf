"""Fault injection on the full simulated lab (the ``crane up`` graph), with reaction times.

Test support (:mod:`crane_bringup.testing`), used by ``test_fault_injection.py``,
``test_fault_checks.py`` and ``test_bare_joins.py``.

The scenarios run on :class:`crane_bringup.testing.fault_lab.FaultLab` (its module
docstring: the fault relay, what is measured); the checks of the recorded windows are
:mod:`crane_bringup.testing.fault_checks`.

Every scenario returns a :class:`FaultResult`: the fault, the expected reaction,
its deadline, the measured reaction time and pass/fail.

Script mode (writes the report from a real run)::

    python -m crane_bringup.testing.faults --report output/reliability.md
"""

import argparse
import math
import sys
import time

from crane_bringup.graph import load_graph
from crane_bringup.testing.fault_checks import (braking, chain_gaps, max_step,
                                                resume_diagnosis, steps_outside_holds,
                                                zero_currents)
from crane_bringup.testing.fault_lab import (ADC_RAIL, FaultLab, FaultResult,
                                             JOINT_NAMES, NAMESPACE, now,
                                             report_markdown, RESTART_DEADLINE_S,
                                             RESUME_JUMP_LIMIT_A, TRANSPORT_MARGIN_S)


# ----------------------------------------------------------------------------- scenarios
def scenario_estimator_kill_and_restart(lab):
    """Kill the estimator during a lift; restart it.  Returns two results."""
    params = lab.parameters('position_controller', ['state_timeout'])
    state_timeout = params['state_timeout']
    watchdog = min(0.05, state_timeout / 4.0)
    q = lab.joint('lower_arm_joint')
    lab.send_reference({'lower_arm_joint': q + math.radians(8.0)})
    time.sleep(0.6)                                    # lifting (ramp at <= 8 deg/s)

    def recent_currents():
        return [max(abs(c) for c in m.current)
                for _, m in lab.rec['io/actuator_currents'].since(now() - 0.2)]
    # the lift is the precondition, not what is measured: a parked arm resumes once the
    # reference has moved park_band and fades in over resume_ramp, in the lab's time,
    # which on a loaded host runs behind the wall clock.  Kill once the currents are
    # non-zero (at most 3 s more); else the result
    # fails with 'lifting at up to 0.00 A'.
    lab.wait_for(lambda: max(recent_currents() or [0.0]) > 0.0, 3.0)
    lifting = recent_currents()
    q_true_before = lab.joint('lower_arm_joint', truth=True)
    t_kill = lab.kill('estimator')
    deadline = state_timeout + watchdog + TRANSPORT_MARGIN_S
    t_hold = lab.wait_for(lambda: lab.rec['io/actuator_currents'].first_after(
        t_kill, zero_currents) is not None, 2.0)
    t_hold = lab.rec['io/actuator_currents'].first_after(t_kill, zero_currents) \
        if t_hold else None
    time.sleep(1.0)
    between = [t for t, m in lab.rec['io/actuator_currents'].since(t_kill)
               if t_hold is None or t < t_hold]
    after = [m for t, m in lab.rec['io/actuator_currents'].since(t_hold or t_kill)]
    nonzero_after = sum(1 for m in after if not zero_currents(m))
    sag = abs(lab.joint('lower_arm_joint', truth=True) - q_true_before)
    measured = None if t_hold is None else t_hold - t_kill
    hold = FaultResult(
        'estimator killed (SIGKILL) during a lift',
        'position_controller holds: zero current (self-locking actuators) within '
        'state_timeout %.3g s + watchdog %.3g s' % (state_timeout, watchdog),
        deadline, measured,
        measured is not None and measured <= deadline and nonzero_after == 0
        and max(lifting or [0.0]) > 0.0 and sag < math.radians(1.0),
        'lifting at up to %.2f A before; %d commands between the kill and the first zero '
        'one (last %s s after the kill); %d non-zero commands after the hold; arm moved '
        '%.3f deg in the 1 s after the kill' % (
            max(lifting or [0.0]), len(between),
            '%.3f' % (between[-1] - t_kill) if between else '-', nonzero_after,
            math.degrees(sag)))

    t_restart = lab.restart('estimator')
    t_js = lab.wait_for(lambda: lab.rec['joint_states'].first_after(
        t_restart, lambda m: True) is not None, RESTART_DEADLINE_S)
    t_js = lab.rec['joint_states'].first_after(t_restart, lambda m: True) if t_js else None
    t_resume = lab.wait_for(lambda: lab.rec['position_controller/status'].first_after(
        t_restart, lambda m: not m.holding) is not None, RESTART_DEADLINE_S)
    if t_resume is not None:
        t_resume = lab.rec['position_controller/status'].first_after(
            t_restart, lambda m: not m.holding)
        time.sleep(1.0)
    since = (t_resume or t_restart) - 0.05
    window = lab.rec['io/actuator_currents'].since(since)
    steps = [max_step([m.current[j] for _, m in window]) for j in range(3)] \
        if window else [float('inf')]
    worst = steps.index(max(steps)) if window else 0
    first = ', '.join('%.2f' % m.current[worst] for _, m in window[:8])
    measured = None if t_resume is None else t_resume - t_restart
    resume = FaultResult(
        'estimator restarted after the kill',
        'control resumes (controller not holding) without a jump in current '
        '(<= %.2g A per period)' % RESUME_JUMP_LIMIT_A,
        RESTART_DEADLINE_S, measured,
        measured is not None and max(steps) <= RESUME_JUMP_LIMIT_A,
        'first joint_states %s s after the restart; largest current step in the first '
        '1 s: %.3f A (base, lower, upper: %s); %s currents on resuming: %s A; %s' % (
            '%.2f' % (t_js - t_restart) if t_js else 'never', max(steps),
            ', '.join('%.3f' % s for s in steps), JOINT_NAMES[worst], first,
            resume_diagnosis(window, lab.rec['position_controller/status'].since(since))))
    lab.wait_for(lab.controlling, 5.0)
    return [hold, resume]


def scenario_adc_stuck_at_rail(lab, channel='accel_lower_arm'):
    """Force one ADC channel to the rail; returns three results (flag, predict, hold)."""
    est = lab.parameters('estimator', ['sensor_timeout'])['sensor_timeout']
    state_timeout = lab.parameters('position_controller', ['state_timeout'])['state_timeout']
    lab.wait_for(lab.controlling, 5.0)
    t0 = lab.set_faults(stuck_adc={channel: ADC_RAIL})
    arm = 'lower_arm' if 'lower' in channel else 'upper_arm'
    joint = arm + '_joint'

    def flagged(msg):
        cov = msg.linear_acceleration_covariance if channel.startswith('accel') \
            else msg.angular_velocity_covariance
        return cov[0] == -1.0

    def predict_only(msg):
        names = list(msg.joints)
        if joint not in names:
            return False
        i = names.index(joint)
        return msg.innovation[i] == 0.0

    time.sleep(est + state_timeout + 1.0)
    t_flag = lab.rec['imu/' + arm].first_after(t0, flagged) if arm == 'lower_arm' else None
    t_predict = lab.rec['estimator/state'].first_after(t0, predict_only)
    t_hold = lab.rec['io/actuator_currents'].first_after(t0, zero_currents)
    saturations = 0
    for _, array in lab.rec['/diagnostics'].since(t0):
        for status in array.status:
            if status.name == NAMESPACE + '/sensor_driver':
                for kv in status.values:
                    if kv.key == 'saturations':
                        saturations = int(kv.value)
    lab.set_faults(stuck_adc={})
    period = 0.01
    results = [
        FaultResult('ADC channel %s stuck at the rail (%d counts)' % (channel, ADC_RAIL),
                    'sensor_driver flags it saturated (imu covariance[0] = -1, '
                    'diagnostics saturations counter)', period + TRANSPORT_MARGIN_S,
                    None if t_flag is None else t_flag - t0,
                    t_flag is not None and t_flag - t0 <= period + TRANSPORT_MARGIN_S
                    and saturations > 0,
                    'sensor_driver saturations counter: %d' % saturations),
        FaultResult('  (same fault)', 'estimator predicts only for %s (innovation 0)' % joint,
                    period + TRANSPORT_MARGIN_S, None if t_predict is None else t_predict - t0,
                    t_predict is not None and t_predict - t0 <= period + TRANSPORT_MARGIN_S),
        FaultResult('  (same fault)', 'position_controller holds (zero current) after the '
                    'estimator sensor_timeout %.3g s + state_timeout %.3g s' % (
                        est, state_timeout),
                    est + state_timeout + 0.05 + TRANSPORT_MARGIN_S,
                    None if t_hold is None else t_hold - t0,
                    t_hold is not None and t_hold - t0 <= est + state_timeout + 0.05
                    + TRANSPORT_MARGIN_S),
    ]
    t_clear = now()
    t_back = lab.wait_for(lambda: lab.rec['position_controller/status'].first_after(
        t_clear, lambda m: not m.holding) is not None, 5.0)
    results[-1].detail = 'control resumed %s after the channel recovered' % (
        '%.3f s' % (t_back - t_clear) if t_back else 'NOT within 5 s')
    return results


def scenario_estop_during_soft_landing(lab, distance_m=0.3):
    """Estop while the winch pays out in a soft landing."""
    from action_msgs.msg import GoalStatus
    lab.publish_estop(False)
    handle = lab.start_soft_landing(distance_m)
    lab.wait_for(lambda: (lab.rec['io/winch'].last is not None
                          and lab.rec['io/winch'].last.wire_speed > 0.01), 5.0)
    paying = lab.rec['io/winch'].last.wire_speed
    t_estop = lab.publish_estop(True)
    t_brake = lab.wait_for(lambda: lab.rec['io/winch_command'].first_after(
        t_estop, braking) is not None, 2.0)
    t_brake = lab.rec['io/winch_command'].first_after(t_estop, braking) if t_brake else None
    result = lab.wait_future(handle.get_result_async(), 10.0, 'the SoftLand result')
    later = [m for _, m in lab.rec['io/winch_command'].since(t_brake or t_estop)]
    released_after = sum(1 for m in later if m.mode != 0)
    period = 0.01
    deadline = period + TRANSPORT_MARGIN_S
    measured = None if t_brake is None else t_brake - t_estop
    aborted = result.status == GoalStatus.STATUS_ABORTED and bool(result.result.message)
    lab.publish_estop(False)
    time.sleep(0.3)
    return [FaultResult(
        'estop during a soft landing (paying out at %.3f m/s)' % paying,
        'winch brakes within one control period (%.3g s); the action aborts with a reason'
        % period, deadline, measured,
        measured is not None and measured <= deadline and aborted and released_after == 0,
        'action status %d, message %r; %d non-brake commands after' % (
            result.status, result.result.message, released_after))]


def scenario_early_touchdown(lab, distance_m=2.0):
    """Raise the ground under the load during a soft landing: slack wire -> stop paying out.

    The winch controller pays out ``touchdown.landing_slack`` after a detected touchdown
    (a design choice of crane_winch) and then brakes: the bound is on the wire paid out
    after the slack flag (<= that slack + 2 mm) and the brake must be on; the time to
    the stop is reported.
    """
    slack_m = lab.parameters('winch_controller', ['touchdown.landing_slack'])[
        'touchdown.landing_slack']
    handle = lab.start_soft_landing(distance_m)
    lab.wait_for(lambda: (lab.rec['io/winch'].last is not None
                          and lab.rec['io/winch'].last.wire_speed > 0.01), 5.0,
                 'the winch paying out')
    time.sleep(0.3)
    load_z = lab.rec['sim/load'].last.point.z
    t_inject = now()
    lab.set_parameters('plant', {'ground_height': load_z - 0.005})
    lab.wait_for(lambda: lab.rec['io/winch'].first_after(
        t_inject, lambda m: m.slack_wire) is not None, 3.0)
    slack = [(t, m) for t, m in lab.rec['io/winch'].since(t_inject) if m.slack_wire]
    t_slack, at_slack = slack[0] if slack else (None, None)

    def stopped(msg):
        return msg.brake_engaged or abs(msg.wire_speed) <= 0.001
    t_stop = lab.wait_for(lambda: t_slack is not None and lab.rec['io/winch'].first_after(
        t_slack, stopped) is not None, 5.0)
    t_stop = lab.rec['io/winch'].first_after(t_slack, stopped) if t_stop else None
    try:
        result = lab.wait_future(handle.get_result_async(), 10.0, 'the SoftLand result')
        outcome = 'action status %d, landed %s, %r' % (
            result.status, result.result.landed, result.result.message)
    except TimeoutError:
        outcome = 'no action result within 10 s'
    time.sleep(0.5)
    last = lab.rec['io/winch'].last
    paid = None if at_slack is None else at_slack.wire_on_reel - last.wire_on_reel
    lab.set_parameters('plant', {'ground_height': 0.0})
    limit = slack_m + 0.002
    brake_after = None if t_stop is None or t_slack is None else t_stop - t_slack
    return [FaultResult(
        'load lands early (ground raised under it) during a soft landing of %.1f m'
        % distance_m,
        'winch stops paying out after the slack-wire flag: at most landing_slack %.3g m '
        '(+ 2 mm) more wire, then brake' % slack_m,
        limit, paid,
        paid is not None and paid <= limit and last.brake_engaged,
        'slack flagged %s after the injection; reel stopped / brake %s after the flag; '
        'brake engaged %s; %s' % ('%.3f s' % (t_slack - t_inject) if t_slack else 'never',
                                  '%.3f s' % brake_after if brake_after is not None
                                  else 'never', last.brake_engaged, outcome),
        unit='m')]


def scenario_stop_sensor_stuck_off(lab, joint='lower_arm_joint', which='lower'):
    """Stick a stop sensor 'off' while the reference drives past the joint's end stop."""
    from crane_description.parameters import load_parameters
    crane = load_parameters('lab')['crane']
    index = JOINT_NAMES.index(joint)
    limits = crane['joint_%s_limits_deg' % which]
    hard_stop = math.radians(limits[index])
    margin = lab.parameters('position_controller', ['limit_margin'])['limit_margin'][index]
    channel = '%s/%s_stop' % (joint, which)
    lab.set_faults(stuck_digital={channel: False})
    q_start = lab.joint(joint)
    beyond = hard_stop + (-1 if which == 'lower' else 1) * math.radians(10.0)
    t0 = lab.send_reference({joint: beyond})
    travel = abs(q_start - hard_stop) / math.radians(8.0) + 2.0
    time.sleep(travel)

    def settled():
        status = lab.rec['position_controller/status'].last
        q = lab.joint(joint)
        return (status is not None and q is not None
                and abs(abs(status.reference[index] - hard_stop) - margin) < math.radians(0.05)
                and abs(status.reference[index] - q) < math.radians(0.3)
                and abs(status.reference_velocity[index]) < 1e-3)
    t_settled = lab.wait_for(settled, 20.0)
    time.sleep(0.5)
    travel = now() - t0
    positions = [dict(zip(m.name, m.position))[joint]
                 for _, m in lab.rec['sim/joint_states'].since(t0)]
    closest = min(abs(p - hard_stop) for p in positions) if positions else None
    estimated = [dict(zip(m.name, m.position)).get(joint)
                 for _, m in lab.rec['joint_states'].since(t0)]
    estimated = [p for p in estimated if p is not None]
    closest_estimate = min(abs(p - hard_stop) for p in estimated) if estimated else None
    references = [m.reference[index] for _, m in lab.rec['position_controller/status'].since(t0)]
    closest_reference = min(abs(r - hard_stop) for r in references) if references else None
    lab.set_faults(stuck_digital={})
    lab.send_reference({joint: q_start})
    time.sleep(abs(q_start - hard_stop) / math.radians(8.0) + 1.5)
    # The case must have driven towards the stop: the reference reached its clamp and the
    # joint covered most of the way there (with the lab's self-locking friction it may
    # stop short of the clamped reference, which is fine for this check).
    drove = (closest_reference is not None and closest is not None
             and abs(closest_reference - margin) < math.radians(0.05)
             and abs(q_start - hard_stop) - closest >= 0.5 * (abs(q_start - hard_stop)
                                                              - margin))
    return [FaultResult(
        'stop sensor %s stuck off while the reference drives %.0f deg past the end stop'
        % (channel, 10.0),
        'software joint limits keep the joint >= limit_margin %.2f deg from the hard stop '
        '(%.1f deg)' % (math.degrees(margin), limits[index]),
        math.degrees(margin) * 0.95, None if closest is None else math.degrees(closest),
        closest is not None and closest >= 0.95 * margin and drove,
        'closest approach to the hard stop: true %s deg, estimated %s deg, controller '
        'reference %s deg (%.1f s of driving%s%s)' % tuple(
            ['%.2f' % math.degrees(v) if v is not None else '?'
             for v in (closest, closest_estimate, closest_reference)] + [
                travel, '' if t_settled else '; stopped short of the clamped reference',
                '' if drove else '; DID NOT drive towards the stop']),
        unit='deg', at_least=True)]


def scenario_plant_kill_and_restart(lab):
    """Kill the plant (the lab I/O vanishes), then restart it."""
    state_timeout = lab.parameters('position_controller', ['state_timeout'])['state_timeout']
    feedback_timeout = lab.parameters('winch_controller', ['feedback_timeout'])[
        'feedback_timeout']
    watchdog = min(0.05, state_timeout / 4.0)
    lab.wait_for(lab.controlling, 5.0)
    before = lab.rec['io/winch_command'].last
    already = before is not None and braking(before)
    t_kill = lab.kill('plant')
    time.sleep(max(state_timeout, feedback_timeout) + 0.5)
    t_hold = lab.rec['io/actuator_currents'].first_after(t_kill, zero_currents)
    t_brake = lab.rec['io/winch_command'].first_after(t_kill, braking)
    hold_deadline = state_timeout + watchdog + TRANSPORT_MARGIN_S
    brake_deadline = feedback_timeout + 0.05 + TRANSPORT_MARGIN_S
    results = [FaultResult(
        'plant killed (SIGKILL): no io/* any more',
        'position_controller holds (zero current) within state_timeout; winch_controller '
        'brakes within feedback_timeout %.3g s' % feedback_timeout, hold_deadline,
        None if t_hold is None else t_hold - t_kill,
        t_hold is not None and t_hold - t_kill <= hold_deadline and t_brake is not None
        and t_brake - t_kill <= brake_deadline,
        'winch brake command after %s (deadline %.3f s%s)' % (
            '%.3f s' % (t_brake - t_kill) if t_brake else 'never', brake_deadline,
            '; the winch was already braking before the kill, so this only shows it '
            'stayed braked' if already else ''))]
    # the hardware does not teleport: restart the simulated crane where it stopped
    pose = list(lab.rec['sim/joint_states'].last.position)
    wire = lab.rec['io/winch'].last.wire_on_reel
    process = lab.process('plant')
    argv = list(process.argv)
    process.argv = argv + ['-p', 'initial_positions:=[%s]' % ','.join(repr(float(v))
                                                                      for v in pose),
                           '-p', 'initial_wire_on_reel:=%r' % float(wire)]
    t_restart = lab.restart('plant')
    process.argv = argv
    t_resume = lab.wait_for(lambda: lab.rec['position_controller/status'].first_after(
        t_restart, lambda m: not m.holding) is not None, RESTART_DEADLINE_S)
    t_resume = lab.rec['position_controller/status'].first_after(
        t_restart, lambda m: not m.holding) if t_resume else None
    if t_resume:
        time.sleep(1.0)
    since = (t_resume or t_restart) - 0.05
    window = lab.rec['io/actuator_currents'].since(since)
    statuses = lab.rec['position_controller/status'].since(since)
    largest, drops, unexplained = steps_outside_holds(window, statuses) if window \
        else (float('inf'), 0, 0)
    results.append(FaultResult(
        'plant restarted (at the pose where it stopped)',
        'the loop closes again (io/* -> joint_states -> controller not holding); no '
        'current jump: every resume fades in (<= %.2g A per period), a drop to zero only '
        'as a hold reported with its reason' % RESUME_JUMP_LIMIT_A,
        RESTART_DEADLINE_S, None if t_resume is None else t_resume - t_restart,
        t_resume is not None and largest <= RESUME_JUMP_LIMIT_A and unexplained == 0,
        'largest current step in the first 1 s outside holds: %.3f A; %d drop(s) into a '
        'hold, %d without a holding status; %s; %s' % (
            largest, drops, unexplained, resume_diagnosis(window, statuses),
            chain_gaps(lab, t_restart))))
    return results


SCENARIOS = (scenario_estimator_kill_and_restart, scenario_adc_stuck_at_rail,
             scenario_estop_during_soft_landing, scenario_early_touchdown,
             scenario_stop_sensor_stuck_off, scenario_plant_kill_and_restart)


def run_scenarios(scenarios=SCENARIOS, log_dir=None, output=None, lags=None):
    """Start a :class:`FaultLab`, run ``scenarios`` in order; return [FaultResult].

    ``lags`` (a list) receives each recorder's largest callback lag behind the DDS
    reception [s].
    """
    missing = [name for name in ('plant', 'sensor_driver', 'estimator', 'position_controller',
                                 'winch_controller')
               if name not in [node.name for node in load_graph().nodes]]
    if missing:
        raise RuntimeError('nodes.yaml lacks %s: the fault scenarios need the whole lab'
                           % ', '.join(missing))
    lab = FaultLab(log_dir=log_dir, output=output)
    results = []
    try:
        lab.start()
        for scenario in scenarios:
            try:
                results.extend(scenario(lab))
            except Exception as error:  # noqa: BLE001 - report it as a failed scenario
                results.append(FaultResult(scenario.__name__, 'scenario runs', None, None,
                                           False, '%s: %s' % (type(error).__name__, error)))
            dead = [n for n in lab.dead()]
            if dead:
                results.append(FaultResult('after %s' % scenario.__name__,
                                           'every node alive', None, None, False,
                                           'dead: %s' % ', '.join(dead)))
                for name in dead:
                    lab.restart(name)
                lab.wait_for(lab.controlling, RESTART_DEADLINE_S)
    finally:
        if lags is not None:
            lags.extend(recorder.max_lag_s for recorder in lab.rec.values())
        lab.close()
    return results


def main(argv=None):
    """``python -m crane_bringup.testing.faults [--report PATH]``: run and print every scenario."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--report', help='write the markdown report to this file')
    args = parser.parse_args(argv)
    started = time.strftime('%Y-%m-%d %H:%M:%S', time.gmtime())
    t0 = time.monotonic()
    lags = []
    results = run_scenarios(lags=lags)
    table = report_markdown(results)
    print(table)
    if args.report:
        with open(args.report, 'w') as stream:
            stream.write(REPORT_TEMPLATE % {
                'date': started, 'duration': time.monotonic() - t0, 'table': table,
                'lag': 1000.0 * max(lags, default=0.0),
                'passed': sum(r.passed for r in results), 'total': len(results)})
    return 0 if all(r.passed for r in results) else 1


REPORT_TEMPLATE = """# Reliability report: fault injection on the simulated lab

Generated by `python -m crane_bringup.testing.faults --report output/reliability.md`
(crane_bringup/crane_bringup/testing/faults.py) on %(date)s UTC; run time %(duration).0f s.
%(passed)d of %(total)d checks passed.

Setup: the `crane up` graph (crane_bringup/config/nodes.yaml, preset `lab`, real time,
6 kg load) in a private ROS domain; the plant's `io/adc` and `io/digital` pass through
the man-in-the-middle node `fault_relay`
(crane_bringup/crane_bringup/test_nodes/fault_relay.py, a process of its own), which
corrupts frames while a fault is set through its parameters `stuck_adc` /
`stuck_digital` (SetParameters from the test process).  Middleware:
rmw_fastrtps with `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`; every node takes the lab's
Fast DDS settings at start-up (crane_common/dds_transport.py: UDPv4 only, as with
the shared-memory transport a joining participant - the restarted plant - stalled every
publisher for ~0.33 s; module doc of fault_lab.py).

What is measured: the time from the injection (kill signal, estop publish, the
SetParameters request to the relay or the plant) to the DDS reception, in the test
process, of the first message that shows the reaction. The reception time is the
middleware's `received_timestamp` of the sample (system clock, as the injection time),
not the moment the busy test process' Python executor ran the callback (which lagged by
up to %(lag).0f ms in this run); it includes the node's own reaction, its publish and one
DDS hop (two through the relay). TRANSPORT_MARGIN_S = 50 ms is granted on top of each
node's own deadline. Deadlines come from the nodes' parameters (position_controller
`state_timeout`, estimator `sensor_timeout`, winch_controller `feedback_timeout`) read
at run time. Current steps are between consecutive recorded commands (recorders are
RELIABLE with depth 1000, so none is lost).

%(table)s
The same scenarios run in the test suite (crane_bringup/test/test_fault_injection.py),
each case asserting its reaction and deadline.
"""


if __name__ == '__main__':
    sys.exit(main())

"""Bare participants join the running lab (real time): nothing stalls, nothing aborts.

The lab is the ``crane up`` graph in real time
(:class:`crane_bringup.testing.fault_lab.FaultLab`, 6 kg; its nodes get no profile
variables and take their Fast DDS settings themselves, ``crane_common.dds_transport``). 20
bare participants join during a soft landing and 20 during the sine of eq. 4.17 (ERRATA
22): processes with nothing but ``ROS_DOMAIN_ID`` and
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (``crane_bringup.domains.start_bare_joiner``),
what ``ros2 topic echo`` / ``ros2 param get`` in a plain shell are; each subscribes, asks
the position controller for a parameter, and then exits (even ones) or is SIGKILLed (odd
ones).

Checked: every joiner received data and an answer (the joins happened); while they
joined, the position controller never held on stale joint_states
(``position_controller/status``), no node reported stale feedback (``/diagnostics``),
the soft landing did not abort; and no lab process mapped a Fast DDS shared-memory port
(``/proc/PID/maps``), i.e. no lab writer can wait for a shared-memory channel to a
joiner.  The largest gap in ``io/actuator_currents`` (DDS reception stamps) is printed.
"""

import math
import os
import signal
import threading
import time

from crane_bringup.domains import start_bare_joiner
from crane_bringup.testing.fault_lab import FaultLab, now
import pytest

pytestmark = [pytest.mark.ros, pytest.mark.realtime, pytest.mark.slow]

JOINS = 20
#: Joiner starts [s] apart: one Python process with rclpy costs about a second of CPU to
#: start, so closer starts would load this 2-core host more than DDS does.
SPACING_S = 0.8
#: The soft landing's speed limit [m/s]: its ~0.9 m of fall outlast the 20 joins.
LANDING_SPEED = 0.03
STALE_HOLD = 'joint_states stale'           # crane_control.safety.HOLD_STALE


@pytest.fixture(scope='module')
def lab(tmp_path_factory):
    fault_lab = FaultLab(load_mass_kg=6.0, log_dir=str(tmp_path_factory.mktemp('joins')))
    print('\nnode logs: %s' % os.path.join(fault_lab.log_dir, 'lab.log'))
    try:
        fault_lab.start()
        yield fault_lab
    finally:
        fault_lab.close()


def _shared_memory_ports(pid):
    with open('/proc/%d/maps' % pid) as maps:
        return sorted(set(line.split()[-1] for line in maps if 'fastrtps_port' in line))


def _join(lab, joins=JOINS, spacing_s=SPACING_S):
    """Start ``joins`` bare joiners ``spacing_s`` apart; return their join times, ports.

    Each ends once it has joined and lived 0.5 s more: an even one by itself (SIGINT, as
    Ctrl-C), an odd one by SIGKILL.  While they run, the lab's processes are checked for
    shared-memory ports (returned as {node: ports}).
    """
    running, joined, mapped = [], [], {}
    lock = threading.Lock()

    def watch(index, process):
        for line in process.stdout:
            if line.strip() == 'joined':
                with lock:
                    joined.append(now())
                time.sleep(0.5)
                process.send_signal(signal.SIGKILL if index % 2 else signal.SIGINT)
                break

    def check_lab():
        for process in lab.processes():
            if process.alive():
                ports = _shared_memory_ports(process.pid)
                if ports:
                    mapped[process.node.name] = len(ports)

    try:
        for index in range(joins):
            process = start_bare_joiner(lab.domain_id, '/crane', 30.0)
            thread = threading.Thread(target=watch, args=(index, process), daemon=True)
            thread.start()
            running.append((process, thread))
            time.sleep(spacing_s)
            check_lab()
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and any(p.poll() is None for p, _ in running):
            check_lab()
            time.sleep(0.1)
    finally:
        for process, thread in running:
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGKILL)
            process.wait(5.0)
            thread.join(5.0)
    return sorted(joined), mapped


def _largest_gaps_ms(lab, t0, t1):
    """Return the largest gaps of io/actuator_currents: reception here, header stamps [ms]."""
    window = [(t, msg) for t, msg in lab.rec['io/actuator_currents'].since(t0) if t <= t1]
    stamps = [msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9 for _, msg in window]
    times = [t for t, _ in window]
    return tuple(1000.0 * max((b - a for a, b in zip(x, x[1:])), default=float('inf'))
                 for x in (times, stamps))


def _stale_reports(lab, t0):
    holds = [msg.hold_reason for _, msg in lab.rec['position_controller/status'].since(t0)
             if msg.holding and msg.hold_reason == STALE_HOLD]
    diagnostics = sorted(set(
        '%s: %s' % (status.name, status.message)
        for _, array in lab.rec['/diagnostics'].since(t0) for status in array.status
        if 'stale' in status.message))
    return holds, diagnostics


def _problems(lab, what, t0, joined, mapped, t1=None):
    """Print the phase's figures; return what went wrong in it (a list of strings)."""
    t1 = t1 or now()
    joined = len([t for t in joined if t <= t1])
    holds, diagnostics = _stale_reports(lab, t0)
    received_ms, stamped_ms = _largest_gaps_ms(lab, t0, t1)
    print('\n%s: %d of %d bare joiners joined within its %.1f s; largest io/actuator_currents '
          'gap %.1f ms received here (DDS reception stamps), %.1f ms between header stamps; '
          'stale holds %d; stale diagnostics %s; shared-memory ports in lab processes %s; '
          'load average %.1f' % (what, joined, JOINS, t1 - t0, received_ms, stamped_ms,
                                 len(holds), diagnostics or 'none', mapped or 'none',
                                 os.getloadavg()[0]))
    problems = []
    if joined != JOINS:
        problems.append('only %d of %d joiners received data and a parameter answer' % (
            joined, JOINS))
    if mapped:
        problems.append('lab processes mapped shared-memory ports: %s' % mapped)
    if holds:
        problems.append('%d stale holds of the position controller' % len(holds))
    if diagnostics:
        problems.append('stale diagnostics %s' % diagnostics)
    if lab.dead():
        problems.append('dead nodes %s' % lab.dead())
    return ['%s: %s' % (what, problem) for problem in problems]


def _soft_landing_phase(lab):
    """Let bare participants join during a slow soft landing; return the problems."""
    from action_msgs.msg import GoalStatus
    from crane_msgs.action import SoftLand
    lab.publish_estop(False)
    lab.wait_for(lambda: lab.soft_land.server_is_ready(), 10.0, 'the soft_land server')
    t0 = now()
    handle = lab.wait_future(lab.soft_land.send_goal_async(
        SoftLand.Goal(distance=3.0, max_speed=LANDING_SPEED)), 10.0, 'the goal response')
    assert handle.accepted
    result_future = handle.get_result_async()
    ended = []
    result_future.add_done_callback(lambda future: ended.append(now()))
    joined, mapped = _join(lab)
    result = lab.wait_future(result_future, 90.0, 'the SoftLand result')
    lab.wait_for(lambda: ended, 5.0, 'the SoftLand result callback')
    print('\nsoft landing: status %d, landed %s, %r, %.1f s'
          % (result.status, result.result.landed, result.result.message, result.result.duration))
    problems = _problems(lab, 'soft landing', t0, joined, mapped, t1=ended[0])
    if result.status == GoalStatus.STATUS_ABORTED or 'stale' in result.result.message:
        problems.append('soft landing: aborted, %r' % result.result.message)
    return problems


def _sine_phase(lab):
    """Let bare participants join while the arms follow q0 + 5 deg sin(pi t / 4)."""
    from crane_bringup.metric_specs import ARMS
    from crane_bringup.scenarios import A2_POSE
    from crane_control.reference import SineReference
    from crane_description.crane_model import JOINT_NAMES
    source = SineReference(A2_POSE, (0.0, 5.0 * math.pi / 180.0, 5.0 * math.pi / 180.0),
                           math.pi / 4.0, t0=time.monotonic())
    done = threading.Event()

    def stream():
        while not done.is_set():
            sample = source(time.monotonic())
            lab.send_reference({JOINT_NAMES[i]: sample.position[i] for i in ARMS})
            time.sleep(0.02)
    streamer = threading.Thread(target=stream, daemon=True)
    streamer.start()
    try:
        time.sleep(2.0)                    # the arms follow the sine
        t0 = now()
        joined, mapped = _join(lab)
    finally:
        done.set()
        streamer.join(2.0)
    return _problems(lab, 'sine', t0, joined, mapped)


def test_bare_joins_during_a_soft_landing_and_the_sine(lab):
    """The landing first (its fall depends on the pose the sine would leave), then the sine."""
    problems = _soft_landing_phase(lab) + _sine_phase(lab)
    assert not problems, problems

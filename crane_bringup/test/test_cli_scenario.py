"""``crane scenario`` over ROS with two loads run at once (``--jobs 2``).

Each load runs in its own process and leased domain; the test checks the command's
result (no failed run, one metric table and one report section per load, one run folder
each) and that the two runs really overlapped in time (the first node log line of the
second run is older than the last of the first), not wall-clock speed.
"""

import os
import re
import signal
import subprocess
import sys

from crane_bringup.testing import kill_process_groups_of, processes_with_environment
import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

STAMP = re.compile(r'^\[\w+\] \[[A-Z]+\] \[(\d+\.\d+)\]', re.MULTILINE)


def _log_span(path):
    with open(path, encoding='utf-8', errors='replace') as stream:
        stamps = [float(s) for s in STAMP.findall(stream.read())]
    assert stamps, 'no timestamped node log lines in %s' % path
    return min(stamps), max(stamps)


def test_two_loads_run_at_once_and_report_both(tmp_path):
    output = tmp_path / 'heave'
    env = dict(os.environ)
    env.pop('ROS_DOMAIN_ID', None)            # every run leases its own domain
    proc = subprocess.Popen(
        [sys.executable, '-m', 'crane_bringup.cli', 'scenario', 'heave', '--preset',
         'thesis', '--load', '16', '--load', '6', '--jobs', '2', '--quiet',
         '--output', str(output)],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        start_new_session=True)
    try:
        stdout, _ = proc.communicate(timeout=300)
    except subprocess.TimeoutExpired:
        # Ctrl-C of the command's own group (the runs stop their node groups), then kill
        os.killpg(proc.pid, signal.SIGINT)
        try:
            stdout, _ = proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            stdout, _ = proc.communicate()
        pytest.fail('crane scenario did not end within 300 s:\n%s' % stdout[-4000:])
    print(stdout[-4000:])
    # exit 1 = a metric outside its bound (the thesis heave bounds are set for 16 kg; the
    # 6 kg run may miss one); a failed run prints 'failed' and has no table
    assert proc.returncode in (0, 1), stdout[-4000:]
    assert 'failed' not in stdout and 'Traceback' not in stdout, stdout[-4000:]
    for load in ('16', '6'):
        assert 'heave (thesis, %s kg)' % load in stdout
    report = (output / 'report.md').read_text()
    assert 'heave, preset thesis, 16 kg' in report and 'heave, preset thesis, 6 kg' in report
    spans = [_log_span(str(output / 'runs' / ('heave_thesis_%skg' % load) / 'nodes.log'))
             for load in ('16', '6')]
    (start_a, end_a), (start_b, end_b) = spans
    assert start_b < end_a and start_a < end_b, 'the runs did not overlap: %s' % spans


def test_scenario_over_ros_in_the_composed_lab(tmp_path):
    """``crane scenario --composed``: the same run with every node in one container."""
    output = tmp_path / 'sine'
    env = dict(os.environ)
    env.pop('ROS_DOMAIN_ID', None)
    proc = subprocess.run(
        [sys.executable, '-m', 'crane_bringup.cli', 'scenario', 'sine', '--preset', 'thesis',
         '--composed', '--quiet', '--output', str(output)],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=300,
        start_new_session=True)
    print(proc.stdout[-4000:])
    assert proc.returncode == 0, proc.stdout[-4000:]      # every metric as documented
    assert 'sine (thesis, 16 kg)' in proc.stdout
    log = (output / 'runs' / 'sine_thesis_16kg' / 'nodes.log').read_text()
    assert '[container] ' in log and '[plant] ' not in log    # one process hosted them


@pytest.mark.parametrize('loads', [['6'], ['6', '16']])
def test_sigterm_stops_every_node_of_the_run(tmp_path, loads):
    """``kill PID`` of ``crane scenario`` (a CI time limit, ``timeout``) leaves no node behind.

    The node processes are in their own process groups, so only the command can stop
    them; by Python's default the SIGTERM ended it at once and left all of them running.
    """
    import time
    import uuid
    name, value = 'CRANE_SIGTERM_TEST', uuid.uuid4().hex
    env = dict(os.environ, **{name: value})
    env.pop('ROS_DOMAIN_ID', None)
    argv = [sys.executable, '-m', 'crane_bringup.cli', 'scenario', 'lab_day', '--quiet',
            '--output', str(tmp_path)]
    for load in loads:
        argv += ['--load', load]
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, start_new_session=True)
    try:
        # every run's five node processes are up (the command has more: workers, forkserver)
        nodes = 5 * len(loads)
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and proc.poll() is None:
            running = [pid for pid in processes_with_environment(name, value) if pid != proc.pid]
            if len(running) >= nodes + (2 * len(loads) if len(loads) > 1 else 0):
                break
            time.sleep(0.2)
        assert proc.poll() is None, 'crane scenario ended early:\n%s' % proc.stdout.read()
        time.sleep(3.0)                       # the runs are under way
        proc.send_signal(signal.SIGTERM)      # the command's process only, as `kill PID`
        stdout, _ = proc.communicate(timeout=60)
        assert proc.returncode != 0, stdout[-3000:]
        if 'did not end within' in stdout:
            # the bounded clean-up (launcher.exit_on_sigterm, cli.join_or_kill) had to cut
            # a hung one short: still no node may be left, but show where it hung
            import warnings
            warnings.warn('the clean-up after SIGTERM hung and was cut short:\n%s'
                          % stdout[-8000:])
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline and processes_with_environment(name, value):
            time.sleep(0.2)
        assert processes_with_environment(name, value) == [], \
            'processes left behind:\n%s' % stdout[-3000:]
    finally:
        kill_process_groups_of(processes_with_environment(name, value))   # ours only
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()

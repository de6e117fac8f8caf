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

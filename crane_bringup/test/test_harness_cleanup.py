"""The test harness stops what it started when pytest itself is stopped by SIGTERM.

A CI time limit or ``timeout`` sends SIGTERM; by Python's default that ended pytest at
once, the ``ros_graph`` fixture never tore down, and its node processes (each in its own
process group, so no signal reaches them but the harness's) kept running on a shared
host.  ``crane_bringup.testing`` makes SIGTERM a KeyboardInterrupt, so pytest tears the
fixtures down.  Checked on a pytest run in a subprocess, on a marker in the environment
(only the processes this test started).
"""

import os
import signal
import subprocess
import sys
import textwrap
import time
import uuid

from crane_bringup.testing import kill_process_groups_of, processes_with_environment
import pytest

pytestmark = pytest.mark.ros

INNER_TEST = textwrap.dedent('''
    import time


    def test_holds_a_node(ros_graph):
        from crane_bringup.launcher import executable_path
        ros_graph.start_process([executable_path('crane_sim', 'plant')], label='plant')
        print('NODE STARTED', flush=True)
        time.sleep(120)
''')


def test_sigterm_to_pytest_stops_the_nodes_of_its_ros_graph(tmp_path):
    (tmp_path / 'test_inner.py').write_text(INNER_TEST)
    name, value = 'CRANE_HARNESS_TEST', uuid.uuid4().hex
    env = dict(os.environ, **{name: value})
    env.pop('ROS_DOMAIN_ID', None)
    proc = subprocess.Popen(
        [sys.executable, '-m', 'pytest', '-q', '-s', '-p', 'no:cacheprovider', '-p',
         'crane_bringup.testing', str(tmp_path / 'test_inner.py')], cwd=str(tmp_path),
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        start_new_session=True)
    try:
        lines = []
        deadline = time.monotonic() + 60.0
        for line in proc.stdout:             # until the node runs
            lines.append(line)
            if 'NODE STARTED' in line or time.monotonic() > deadline:
                break
        nodes = [pid for pid in processes_with_environment(name, value) if pid != proc.pid]
        assert nodes, 'the inner test started no node:\n%s' % ''.join(lines)
        proc.send_signal(signal.SIGTERM)     # pytest's process only, as `kill PID`
        rest, _ = proc.communicate(timeout=60)
        text = ''.join(lines) + rest
        assert proc.returncode != 0, text
        assert 'KeyboardInterrupt' in text, text
        assert [pid for pid in processes_with_environment(name, value) if pid != proc.pid] == [], \
            'node processes left behind:\n%s' % text
    finally:
        kill_process_groups_of(processes_with_environment(name, value))   # ours only
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()

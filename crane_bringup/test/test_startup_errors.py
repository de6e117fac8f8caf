"""Start-up and command-line errors are one line a user can act on (issue 24, item 5).

A malformed ``crane_parameters`` YAML or an invalid ``preset`` ended a node with a Python
traceback.  Now every such error is one line on stderr naming the node (or command), the
cause and the fix, with a non-zero exit code and no traceback; ``CRANE_DEBUG=1`` (the
nodes) or ``crane --debug`` adds the traceback.
"""

import os
import subprocess
import sys

from crane_bringup.domains import DomainLease, ros_environment
from crane_bringup.launcher import executable_path
import pytest

#: The lab's node executables that read a preset and a crane-parameter file.
NODES = [('crane_sim', 'plant'), ('crane_estimation', 'sensor_driver'),
         ('crane_estimation', 'estimator'), ('crane_control', 'position_controller'),
         ('crane_winch', 'winch_controller'), ('crane_control', 'teleop')]


@pytest.fixture(scope='module')
def env():
    """Yield a leased domain's environment (the nodes that do start meet no others)."""
    lease = DomainLease()
    try:
        yield ros_environment(lease.domain_id)
    finally:
        lease.release()


def _error_lines(stderr):
    """Return the lines of ``stderr`` that are not ROS log lines (``[INFO] [...]``)."""
    return [line for line in stderr.splitlines()
            if line.strip() and not line.startswith(('[INFO]', '[DEBUG]'))]


def _run(argv, env, timeout=60):
    return subprocess.run(argv, env=env, capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL, start_new_session=True)


def _assert_one_line(result, *words):
    assert result.returncode not in (0, None), result.stdout + result.stderr
    assert 'Traceback' not in result.stderr, result.stderr
    lines = _error_lines(result.stderr)
    assert len(lines) == 1, result.stderr
    for word in words:
        assert word in lines[0], (word, lines[0])
    return lines[0]


@pytest.mark.ros
@pytest.mark.parametrize('package, executable', NODES)
def test_a_malformed_crane_parameters_file_is_one_line(tmp_path, env, package, executable):
    bad = tmp_path / 'crane.yaml'
    bad.write_text('crane: {masses_kg: [1, 2\n')          # an unclosed flow sequence
    result = _run([executable_path(package, executable), '--ros-args', '-r', '__ns:=/crane',
                   '-p', 'crane_parameters:=%s' % bad], env)
    _assert_one_line(result, '/crane/%s' % executable, str(bad), 'no valid YAML',
                     'line 2', 'fix:')


@pytest.mark.ros
@pytest.mark.parametrize('package, executable', NODES)
def test_an_invalid_preset_is_one_line(env, package, executable):
    result = _run([executable_path(package, executable), '--ros-args', '-r', '__ns:=/crane',
                   '-p', 'preset:=moon'], env)
    _assert_one_line(result, '/crane/%s' % executable, 'preset', "'moon'",
                     'fix: give a valid value with -p preset:=VALUE')


@pytest.mark.ros
@pytest.mark.parametrize('content, cause', [
    ('crane:\n  masses_kgs: [1.0, 2.0, 3.0]\n', 'unknown key crane.masses_kgs'),
    ('- 1\n- 2\n', 'holds a list'),
    ('winch: 5\n', 'winch must be a section'),
    ('base_preset: moon\n', 'base_preset must be one of'),
])
def test_a_crane_parameters_file_of_the_wrong_layout_is_one_line(tmp_path, env, content,
                                                                 cause):
    bad = tmp_path / 'crane.yaml'
    bad.write_text(content)
    result = _run([executable_path('crane_sim', 'plant'), '--ros-args',
                   '-p', 'crane_parameters:=%s' % bad], env)
    _assert_one_line(result, 'plant', cause, 'fix:')


@pytest.mark.ros
def test_ros_arguments_rcl_refuses_are_one_line(tmp_path, env):
    bad = tmp_path / 'params.yaml'
    bad.write_text('x: [\n')
    for path in (str(tmp_path / 'missing.yaml'), str(bad)):
        result = _run([executable_path('crane_estimation', 'estimator'), '--ros-args',
                       '--params-file', path], env)
        line = _assert_one_line(result, 'estimator', 'rcl refused the ROS arguments', path,
                                'fix: correct the --ros-args')
        assert '/project/src' not in line         # rcl's C source locations are left out
    result = _run([executable_path('crane_bringup', 'container'), '--ros-args',
                   '--params-file', str(tmp_path / 'missing.yaml')], env)
    _assert_one_line(result, 'container', 'rcl refused the ROS arguments')


@pytest.mark.ros
def test_crane_debug_shows_the_traceback(env):
    result = _run([executable_path('crane_estimation', 'estimator'), '--ros-args',
                   '-p', 'preset:=moon'], dict(env, CRANE_DEBUG='1'))
    assert result.returncode == 1
    assert 'Traceback' in result.stderr and 'start-up failed' in result.stderr


@pytest.mark.ros
def test_a_node_of_the_container_that_cannot_start_is_one_line(env):
    spec = '[["plant", "crane_sim.plant_node:PlantNode", ["--ros-args", "-p", "preset:=moon"]]]'
    result = _run([executable_path('crane_bringup', 'container'), '--spec', spec], env)
    _assert_one_line(result, 'container: node plant', "'moon'", 'fix:')


def _crane(*arguments, env=None):
    return _run([sys.executable, '-m', 'crane_bringup.cli'] + list(arguments),
                dict(os.environ if env is None else env))


@pytest.mark.parametrize('argv, words', [
    (['up', '--preset', 'moon'], ['crane up: error: argument --preset', 'crane up --help']),
    (['sweep', '--masses'], ['crane sweep: error: argument --masses', 'crane sweep --help']),
    (['fly'], ['crane: error:', "'fly'", 'crane --help']),
    (['--graph', '/nonexistent/nodes.yaml', 'nodes'],
     ['crane nodes:', '/nonexistent/nodes.yaml', 'fix:']),
    (['scenario', 'lift', '--inprocess', '--load', '1e9'],
     ['crane scenario:', 'load_mass', 'fix:']),
])
def test_crane_errors_are_one_line(argv, words):
    result = _crane(*argv)
    _assert_one_line(result, *words)


def test_crane_debug_flag_shows_the_traceback():
    result = _crane('--debug', '--graph', '/nonexistent/nodes.yaml', 'nodes')
    assert result.returncode == 2
    assert 'Traceback' in result.stderr and 'crane nodes:' in result.stderr

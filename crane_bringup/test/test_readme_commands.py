"""The commands of the READMEs run as written (issue 24.7).

Every ``crane ...`` line of a README's code blocks (also as ``ros2 run crane_bringup crane
...``) parses with the real ``crane`` argument parser, so a renamed or removed flag fails
here; every ``ros2 launch crane_bringup`` line passes only arguments its launch file
declares; and every ``ros2 run`` of a lab node starts it in a namespace (``-r __ns:=``),
as ``crane nodes`` does: at the root namespace it would meet none of the lab.
"""

import glob
import os
import re
import shlex

from crane_bringup import cli
from crane_bringup.graph import load_graph
from crane_bringup.parameter_docs import lab_schemas
import pytest

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), '..', '..'))
READMES = sorted([os.path.join(ROOT, 'README.md')]
                 + glob.glob(os.path.join(ROOT, 'crane_*', 'README.md')))
LAUNCH_DIR = os.path.join(ROOT, 'crane_bringup', 'launch')
FENCE = re.compile(r'^```[^\n]*\n(.*?)^```', re.M | re.S)
INLINE = re.compile(r'`([^`\n]+)`')


def _block_commands(text):
    """Return the command lines of the fenced code blocks of ``text`` (continuations joined)."""
    lines = []
    for block in FENCE.findall(text):
        pending = ''
        for line in block.splitlines():
            if line.rstrip().endswith('\\'):
                pending += line.rstrip()[:-1] + ' '
                continue
            lines.append((pending + line).strip())
            pending = ''
    return lines


def _argv(line):
    """Return ``line`` split as a shell does (comments dropped), or None if it is no command.

    A line with a ``...`` argument is an elided form in prose (``ros2 run PKG EXE ...``),
    not a command.
    """
    first = line.split(None, 1)[0] if line.split() else ''
    if first not in ('crane', 'ros2'):
        return None
    argv = shlex.split(line, comments=True)
    return None if '...' in argv else argv


def _commands(kind):
    """Return ``(readme, line, argv)`` of every command of ``kind`` in the READMEs."""
    found = []
    for path in READMES:
        with open(path) as stream:
            text = stream.read()
        lines = _block_commands(text)
        if kind == 'ros2 run':             # a node's command line in prose or tables too
            lines += [span.strip() for span in INLINE.findall(text)]
        for line in lines:
            argv = _argv(line)
            if argv is None:
                continue
            if argv[:3] == ['ros2', 'run', 'crane_bringup'] and argv[3:4] == ['crane']:
                argv = argv[3:]
            if kind == 'crane' and argv[0] == 'crane':
                found.append((os.path.relpath(path, ROOT), line, argv))
            elif kind == 'ros2 run' and argv[:2] == ['ros2', 'run'] and len(argv) >= 4:
                found.append((os.path.relpath(path, ROOT), line, argv))
            elif kind == 'ros2 launch' and argv[:2] == ['ros2', 'launch']:
                found.append((os.path.relpath(path, ROOT), line, argv))
    return found


def _ids(commands):
    return ['%s: %s' % (readme, line[:60]) for readme, line, _ in commands]


LAB_NODES = {(node.package, node.executable) for node in load_graph().nodes}
LAB_NODES.add(('joy', 'joy_node'))       # the teleop's joystick, in the lab's namespace too
CRANE = _commands('crane')
LAUNCHES = _commands('ros2 launch')
RUNS = [(readme, line, argv) for readme, line, argv in _commands('ros2 run')
        if (argv[2], argv[3]) in LAB_NODES]


def test_the_readmes_have_commands_to_check():
    """The extraction finds what the READMEs show (so an empty list cannot pass)."""
    subcommands = {argv[1] for _, _, argv in CRANE}
    assert {'up', 'nodes', 'scenario', 'sweep', 'record', 'plot', 'replay'} <= subcommands
    assert any('--load' in argv for _, _, argv in CRANE if argv[1] == 'up')
    assert any('--namespace' in argv for _, _, argv in CRANE if argv[1] == 'up')
    assert {argv[3] for _, _, argv in LAUNCHES} == {'sim.launch.py', 'hardware.launch.py'}
    assert {argv[2] for _, _, argv in RUNS} >= {'crane_sim', 'crane_winch', 'crane_control'}


@pytest.mark.parametrize('readme, line, argv', CRANE, ids=_ids(CRANE))
def test_crane_command_parses_with_the_real_parser(readme, line, argv, capsys):
    try:
        args = cli.parse_arguments(argv[1:])
    except SystemExit as exit_info:
        pytest.fail('%s: %r does not parse (exit %s): %s' % (
            readme, line, exit_info.code, capsys.readouterr().err.strip()))
    assert args.command == argv[1]


def _declared_launch_arguments():
    names = set()
    for path in glob.glob(os.path.join(LAUNCH_DIR, '*.py')):
        with open(path) as stream:
            names.update(re.findall(r"DeclareLaunchArgument\(\s*'(\w+)'", stream.read()))
    return names


@pytest.mark.parametrize('readme, line, argv', LAUNCHES, ids=_ids(LAUNCHES))
def test_launch_command_passes_declared_arguments(readme, line, argv):
    assert argv[2] == 'crane_bringup', line
    assert os.path.isfile(os.path.join(LAUNCH_DIR, argv[3])), line
    declared = _declared_launch_arguments()
    for item in argv[4:]:
        name, sep, _ = item.partition(':=')
        assert sep and name in declared, '%s: %r: %s is no launch argument of %s (%s)' % (
            readme, line, item, argv[3], sorted(declared))


@pytest.mark.parametrize('readme, line, argv', RUNS, ids=_ids(RUNS))
def test_a_lab_node_run_alone_joins_the_lab_namespace(readme, line, argv):
    assert '--ros-args' in argv, '%s: %r starts at the root namespace' % (readme, line)
    ros_args = argv[argv.index('--ros-args') + 1:]
    remaps = [ros_args[i + 1] for i, a in enumerate(ros_args[:-1]) if a in ('-r', '--remap')]
    assert any(r.startswith('__ns:=/') for r in remaps), (
        '%s: %r starts the node at the root namespace, where nothing of the lab is; '
        'add -r __ns:=/crane (crane nodes prints the full command line)' % (readme, line))


@pytest.mark.parametrize('composed', [False, True])
def test_the_hint_for_a_dead_node_starts_it_in_the_lab_namespace(composed):
    """``crane up``'s line for a node that died names a command that joins its lab."""
    from crane_bringup import launcher
    lines = []
    lab = launcher.Lab(load_graph(namespace='/crane_b'), output=lines.append,
                       composed=composed)

    class Dead:
        node = launcher.CONTAINER if composed else lab.nodes[0]
        popen = type('Popen', (), {'returncode': 1})()
        restarts = 0

        def alive(self):
            return False

    lab.processes = [Dead()]
    lab.watch(duration=0.05, poll=0.01)
    [line] = lines
    alone = line.split('start it alone with: ', 1)[1].split(',', 1)[0]
    argv = shlex.split(alone)
    if composed:
        assert argv == ['ros2', 'run', 'crane_bringup', 'container', '--namespace',
                        '/crane_b'], line
    else:
        assert argv[:4] == ['ros2', 'run', lab.nodes[0].package, lab.nodes[0].executable]
        assert argv[4:] == ['--ros-args', '-r', '__ns:=/crane_b'], line


def _parameter_names(node):
    """Return the parameter names the lab node ``node`` declares (its schema)."""
    [schema] = [schema for entry, schema in lab_schemas() if entry.name == node]
    return set(schema.names())


def _param_commands():
    found = []
    for path in READMES:
        with open(path) as stream:
            text = stream.read()
        for line in _block_commands(text) + [s.strip() for s in INLINE.findall(text)]:
            argv = _argv(line)
            if argv and argv[:2] == ['ros2', 'param'] and len(argv) >= 4 \
                    and argv[2] in ('set', 'get', 'describe', 'dump'):
                found.append((os.path.relpath(path, ROOT), line, argv))
    return found


PARAMS = _param_commands()


@pytest.mark.parametrize('readme, line, argv', PARAMS, ids=_ids(PARAMS))
def test_ros2_param_command_names_a_lab_node_and_its_parameter(readme, line, argv):
    graph = load_graph()
    namespace, _, node = argv[3].rpartition('/')
    assert namespace == graph.namespace, '%s: %r: no lab node in %s' % (readme, line, namespace)
    assert node in {entry.name for entry in graph.nodes}, (readme, line)
    if argv[2] in ('set', 'get', 'describe'):
        assert len(argv) >= 5 and argv[4] in _parameter_names(node), (
            '%s: %r: %s has no parameter %s' % (readme, line, argv[3], argv[4:5]))

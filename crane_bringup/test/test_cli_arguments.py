"""``crane`` rejects bad numbers as usage errors: the option named, exit code 2, no traceback."""

import argparse

import pytest

from crane_bringup import arguments, cli


@pytest.mark.parametrize('argv, option, reason', [
    (['sweep', '--masses', '6', '-3'], '--masses', 'must be >= 0'),
    (['sweep', '--masses', 'nan'], '--masses', 'must be finite'),
    (['sweep', '--processes', '0'], '--processes', 'must be >= 1'),
    (['scenario', 'lift', '--load', '-1', '--inprocess'], '--load', 'must be >= 0'),
    (['scenario', 'lift', '--load', 'heavy'], '--load', 'not a number'),
    (['scenario', 'lift', '--seed', '-1'], '--seed', 'must be >= 0'),
    (['scenario', 'lift', '--jobs', '-2'], '--jobs', 'must be >= 0'),
    (['up', '--duration', '0'], '--duration', 'must be > 0'),
    (['record', '--duration', 'inf'], '--duration', 'must be finite'),
    (['replay', 'run1', '--rate', '-1'], '--rate', 'must be > 0'),
    (['replay', 'run1', '--wait-for-subscribers', '-1'], '--wait-for-subscribers',
     'must be >= 0'),
])
def test_bad_numbers_are_usage_errors(capsys, argv, option, reason):
    with pytest.raises(SystemExit) as exit_info:
        cli.main(argv)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert 'argument %s' % option in err and reason in err
    assert 'Traceback' not in err


def test_good_numbers_pass_through():
    args = cli.build_parser().parse_args(['sweep', '--masses', '0', '6.5', '--processes',
                                          '2', '--seed', '3'])
    assert args.masses == [0.0, 6.5] and args.processes == 2 and args.seed == 3
    args = cli.build_parser().parse_args(['scenario', 'lift', '--load', '0', '--jobs', '0'])
    assert args.load == [0.0] and args.jobs == 0


@pytest.mark.parametrize('convert, good, bad', [
    (arguments.non_negative_float, ('0', '2.5'), ('-0.1', 'inf', 'x')),
    (arguments.positive_float, ('0.5',), ('0', '-1', 'nan')),
    (arguments.non_negative_int, ('0', '7'), ('-1', '1.5')),
    (arguments.positive_int, ('1',), ('0', 'two')),
])
def test_argument_types(convert, good, bad):
    for text in good:
        assert convert(text) == float(text)
    for text in bad:
        with pytest.raises(argparse.ArgumentTypeError):
            convert(text)


@pytest.mark.parametrize('terminal', [False, True])
def test_inprocess_progress_on_a_terminal_only(capsys, monkeypatch, terminal):
    """Issue 7 "Feel": progress on a terminal, nothing of it in a CI log (stderr a file)."""
    import sys
    monkeypatch.setattr(sys.stderr, 'isatty', lambda: terminal)
    assert cli.main(['scenario', 'lift', '--load', '0', '--inprocess']) == 0
    captured = capsys.readouterr()
    assert 'final error by 10 s after the ramp' in captured.out
    if terminal:
        assert '\r[crane] lift 0 kg:  21.0 / 22.0 s' in captured.err
    else:
        assert '[crane] lift' not in captured.err and '\r' not in captured.err


def test_plot_specs_after_an_option_are_specs():
    """``crane plot REC A -o OUT B``: B was an 'unrecognized argument' (argparse's '*')."""
    args = cli.parse_arguments(['plot', 'run1', 'io/winch:wire_on_reel', '-o', 'out.png',
                                '/crane/joint_states:position[lower_arm_joint]'])
    assert args.specs == ['io/winch:wire_on_reel',
                          '/crane/joint_states:position[lower_arm_joint]']
    assert args.output == 'out.png'
    with pytest.raises(SystemExit) as exit_info:      # an unknown option is still an error
        cli.parse_arguments(['plot', 'run1', 'a:b', '--bogus'])
    assert exit_info.value.code == 2

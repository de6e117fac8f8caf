"""report.py: report.md with the metric table and the thesis-style PNGs."""

import os

import pytest

from crane_bringup import metrics, report, scenarios
from crane_bringup.inprocess import InProcessLab

PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


@pytest.fixture(scope='module')
def landing_run():
    scenario = scenarios.build('soft_landing', 'lab')
    log = InProcessLab('lab').run(scenario)
    return scenario, log, metrics.evaluate(scenario, log)


def test_report_writes_markdown_and_pngs(tmp_path, landing_run):
    scenario, log, results = landing_run
    path = report.write_report(log, results, str(tmp_path), scenario)
    assert os.path.basename(path) == 'report.md'
    text = open(path).read()
    assert '# Scenario report: soft_landing' in text
    for r in results:
        assert '| %s |' % r.name in text
    names = report.figure_names(log)
    assert names == ['soft_landing_lab_6kg_%s.png' % n
                     for n in ('joints', 'errors', 'tip', 'currents', 'winch', 'filters')]
    for name in names:
        file = tmp_path / name
        assert file.stat().st_size > 10000, name
        assert file.read_bytes()[:8] == PNG_MAGIC
        assert '](%s)' % name in text


def test_report_of_several_runs_and_without_winch(tmp_path):
    runs = []
    for preset in ('thesis', 'lab'):
        scenario = scenarios.build('heave', preset)
        log = InProcessLab(preset).run(scenario, duration_s=2.0)
        runs.append((scenario, log, metrics.evaluate(scenario, log)))
    path = report.write_report([r[1] for r in runs], [r[2] for r in runs], str(tmp_path),
                               [r[0] for r in runs])
    text = open(path).read()
    assert text.count('## heave') == 2
    # metrics whose window lies beyond the shortened run are reported, not crashed on
    assert 'error: empty metric window' in text
    for _, log, _ in runs:
        names = report.figure_names(log)
        assert not any(n.endswith('winch.png') for n in names)
        for name in names:
            assert (tmp_path / name).stat().st_size > 10000


def test_table_marks_known_misses_and_failures(landing_run):
    _, _, results = landing_run
    bad = metrics.MetricResult('x', 2.0, (None, 1.0), 'm', None, 'test')
    known = metrics.MetricResult('y', 2.0, (None, 1.0), 'm', 'documented', 'test')
    assert (bad.status, bad.ok) == ('FAIL', False)
    assert (known.status, known.ok) == ('KNOWN MISS', True)
    text = report.markdown_table(list(results) + [bad, known])
    assert '**FAIL**' in text and 'known miss: documented' in text
    assert 'FAIL' in metrics.table([bad])


def test_a_value_without_a_bound_is_reported_not_judged():
    shown = metrics.MetricResult('z', 1.3, (None, None), 'A', None, 'a 16 kg figure')
    broken = metrics.MetricResult('w', float('nan'), (None, None), 'A', None, 'test')
    assert (shown.status, shown.ok) == ('reported', True)
    assert shown.formatted() == ('1.3', '-')
    assert (broken.status, broken.ok) == ('FAIL', False)   # no value is still a failure


def test_write_report_checks_its_arguments(tmp_path, landing_run):
    scenario, log, results = landing_run
    with pytest.raises(ValueError, match='one metric list'):
        report.write_report([log, log], [results], str(tmp_path), scenario)

"""Fault injection on the full simulated lab (the ``crane up`` graph, real time).

The scenarios of :mod:`crane_bringup.testing.faults` run once per module on one
:class:`~crane_bringup.testing.fault_lab.FaultLab` (starting the lab costs seconds); each
reaction is then one test case asserting the reaction and its deadline.  The table
is printed (``python -m crane_bringup.testing.faults --report output/reliability.md`` writes it
as a report).
"""

from crane_bringup.graph import load_graph
from crane_bringup.testing import faults
import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.realtime]

NEEDED = ('plant', 'sensor_driver', 'estimator', 'position_controller', 'winch_controller')

#: (test id, substring of the FaultResult.fault / expected text that identifies it)
CASES = [
    ('estimator_kill_holds', 'estimator killed'),
    ('estimator_restart_resumes_without_jump', 'estimator restarted'),
    ('adc_rail_flagged_saturated', 'sensor_driver flags it saturated'),
    ('adc_rail_estimator_predicts_only', 'estimator predicts only'),
    ('adc_rail_controller_holds_after_timeout', 'holds (zero current) after the estimator'),
    ('estop_during_soft_landing_brakes_and_aborts', 'estop during a soft landing'),
    ('early_touchdown_stops_paying_out', 'load lands early'),
    ('stuck_stop_sensor_software_limits', 'stop sensor'),
    ('plant_kill_holds_and_brakes', 'plant killed'),
    ('plant_restart_closes_the_loop', 'plant restarted'),
]


@pytest.fixture(scope='module')
def fault_results(tmp_path_factory):
    """Run every fault scenario once; return the list of FaultResult."""
    names = [node.name for node in load_graph().nodes]
    missing = [name for name in NEEDED if name not in names]
    if missing:
        pytest.skip('nodes.yaml lacks %s' % ', '.join(missing))
    results = faults.run_scenarios(log_dir=str(tmp_path_factory.mktemp('faults')),
                                   output=None)
    print('\n' + faults.report_markdown(results))
    return results


#: Cases that do not pass reliably on this 2-core host, and why (issue 9 stays open for
#: them).  They still run and print their measurement; xfail is not strict, so a pass is
#: reported as XPASS.  Removed once they passed every run: the ADC-rail flag /
#: predict-only cases and the estimator- and plant-kill holds (3 of 3 runs once the relay
#: had its own process and reaction times used the DDS reception stamp); the estimator
#: restart and the stuck stop sensor (each passed 8 of 8 runs on 2026-12-14, after the
#: controller resume ramp moved to advancing per command; the stuck-sensor failure seen
#: once before - true joint at the hard stop, reference 2 deg away - was never explained,
#: so it may come back: its report line names true, estimated and reference approach);
#: the plant restart (failed 3-5 of 17 runs: Fast DDS's shared-memory transport stalled
#: every publisher for ~0.33 s when the new plant joined, the controller held on the
#: stale joint_states and the check counted the drop as a jump; with user data on UDP
#: and the check telling a hold from a jump: 14 of 14 isolated
#: restarts without a hold and 4 of 4 module runs passed on 2026-12-14 23:45-00:00, faults.py doc).
UNRELIABLE = {}


@pytest.mark.parametrize('case', [
    pytest.param(c, marks=pytest.mark.xfail(strict=False, reason=UNRELIABLE[c]))
    if c in UNRELIABLE else c for c, _ in CASES])
def test_fault_reaction_within_deadline(fault_results, case):
    key = dict(CASES)[case]
    matching = [r for r in fault_results if key in r.fault or key in r.expected]
    assert matching, 'scenario %s did not report (results: %s)' % (case, fault_results)
    result = matching[0]
    assert result.passed, '%s: expected %s within %s, measured %s (%s)' % (
        result.fault, result.expected, result.deadline_s, result.measured_s, result.detail)


def test_no_scenario_crashed_and_every_node_survived(fault_results):
    broken = [r for r in fault_results if r.expected in ('scenario runs', 'every node alive')]
    assert not broken, '\n'.join('%s: %s' % (r.fault, r.detail) for r in broken)

"""One load mass, set once (issue 24.3): the nodes agree, ``--load`` sets them all, 0 kg lands.

The plant's true ``load_mass`` and the assumption of the position and winch controllers
agree in each preset (their schemas' defaults, the thesis preset files);
``crane up --load KG`` / ``crane nodes --load KG``
give all three the same value.  A soft landing of the empty hook reports its touchdown:
the plant's ``slack_wire`` says the hook rests on the ground (WinchFeedback.msg), also
when there is no tension to lose.
"""


from crane_bringup import cli, metrics, scenarios
from crane_bringup.graph import load_graph
from crane_bringup.inprocess import InProcessLab
from crane_bringup.parameter_docs import lab_schemas
import pytest

LOADED = ('plant', 'position_controller', 'winch_controller')


def _load_masses(preset):
    """Return ``{node: load_mass}`` of the three nodes: schema default, then preset file."""
    graph = load_graph()
    return {entry.name: schema.values(files=graph.preset_files(entry.name, preset)).load_mass
            for entry, schema in lab_schemas(graph) if entry.name in LOADED}


@pytest.mark.parametrize('preset, load_kg', [('lab', 0.0), ('thesis', 16.0)])
def test_every_node_assumes_the_true_load_in_each_preset(preset, load_kg):
    """lab: the empty hook; thesis: Table 3.1's 16 kg m_l."""
    assert _load_masses(preset) == {name: load_kg for name in LOADED}


def test_the_graph_names_exactly_the_nodes_with_a_load():
    graph = load_graph()
    assert sorted(node.name for node in graph.nodes if node.load_mass) == sorted(LOADED)
    assert graph.load_mass_parameters(None) == {}
    assert graph.load_mass_parameters(6) == {name: {'load_mass': 6.0} for name in LOADED}
    # the hardware: the plant is the real crane, only the controllers are told
    assert sorted(graph.load_mass_parameters(6, simulation=False)) == [
        'position_controller', 'winch_controller']


@pytest.mark.parametrize('argv, loaded', [
    (['nodes', '--load', '6.5'], LOADED),
    (['nodes', '--load', '6.5', '--hardware'], LOADED[1:]),
    (['nodes', '--load', '16', '--preset', 'thesis'], LOADED),
])
def test_crane_nodes_gives_every_loaded_node_the_load(capsys, argv, loaded):
    assert cli.main(argv) == 0
    mass = float(argv[argv.index('--load') + 1])
    lines = dict(line.split(': ', 1) for line in capsys.readouterr().out.splitlines())
    for name, command in lines.items():
        assert ('load_mass:=%s' % mass in command) is (name in loaded), (name, command)
    assert cli.main(['nodes']) == 0
    assert 'load_mass:=' not in capsys.readouterr().out


def test_crane_up_gives_the_load_to_the_lab(monkeypatch):
    """``crane up --load 6``: the Lab it starts carries 6 kg for the three nodes."""
    from crane_bringup import launcher
    started = {}

    class FakeLab:
        def __init__(self, graph, **kwargs):
            started.update(kwargs, namespace=graph.namespace)
            self.nodes = graph.select(kwargs['simulation'])

        def start(self):
            raise KeyboardInterrupt

        def stop(self):
            return {}

    monkeypatch.setattr(launcher, 'Lab', FakeLab)
    assert cli.main(['up', '--load', '6', '--namespace', 'crane_b']) == 0
    assert started['extra_parameters'] == {name: {'load_mass': 6.0} for name in LOADED}
    assert started['namespace'] == '/crane_b'
    monkeypatch.undo()               # the real Lab's command lines
    lab = launcher.Lab(load_graph(namespace='/crane_b'),
                       extra_parameters=started['extra_parameters'])
    for node in lab.nodes:
        command = lab.command(node)
        assert '__ns:=/crane_b' in command
        assert ('load_mass:=6.0' in command) is (node.name in LOADED), command


@pytest.mark.parametrize('argv, option, reason', [
    (['up', '--load', '-1'], '--load', 'load mass must be in [0, 200]'),
    (['up', '--load', '250'], '--load', 'load mass must be in [0, 200]'),
    (['nodes', '--load', 'heavy'], '--load', 'load mass must be a number'),
    (['up', '--namespace', '9lives'], '--namespace', 'namespace must be a ROS namespace'),
    (['scenario', 'lift', '--namespace', 'a b'], '--namespace',
     'namespace must be a ROS namespace'),
    (['replay', 'run1', '--namespace', '/a//b'], '--namespace',
     'namespace must be a ROS namespace'),
])
def test_a_bad_load_or_namespace_is_a_usage_error(capsys, argv, option, reason):
    with pytest.raises(SystemExit) as exit_info:
        cli.main(argv)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert 'argument %s' % option in err and reason in err


def test_the_empty_hook_hanging_is_taut_and_on_the_ground_slack():
    """WinchFeedback.slack_wire: the load rests on the ground, whatever it weighs."""
    from crane_sim.plant import Plant
    hanging = Plant('lab', load_mass_kg=0.0, initial_wire_on_reel=99.0)
    assert not hanging.landed and not hanging.winch_feedback()['slack_wire']
    grounded = Plant('lab', load_mass_kg=0.0, ground_height=1.0)
    assert grounded.landed and grounded.winch_feedback()['slack_wire']


@pytest.mark.parametrize('load', [0.0, 6.0, 16.0])
def test_a_soft_landing_reports_its_touchdown_at_every_load(load):
    """In-process lab (plant, winch core): landed, at the speed the plant saw."""
    scenario = scenarios.build('soft_landing', 'lab', load)
    log = InProcessLab('lab').run(scenario)
    [result] = log.landing_results
    assert result['state'] == 'succeeded' and result['landed'], result
    assert 'touchdown at' in result['message'], result
    [(_, plant_speed)] = log.touchdowns
    assert result['touchdown_speed'] == pytest.approx(plant_speed, abs=1e-3)
    assert 0.0 < result['touchdown_speed'] <= 0.02
    assert metrics.all_ok(metrics.evaluate(scenario, log))

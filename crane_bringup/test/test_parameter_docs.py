"""Each lab node's parameters are written once: its schema (issue 25).

The README tables are generated from the schemas (scripts/parameter_tables), the preset
files only override parameters the schema declares, with valid values.
"""

import os

from crane_bringup.graph import load_graph
from crane_bringup.parameter_docs import lab_schemas, readme_tables
from crane_common.parameter_schema import read_params_file
import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
GRAPH = load_graph()
SCHEMAS = lab_schemas(GRAPH)


def test_every_lab_node_has_a_schema():
    assert {entry.name for entry, _ in SCHEMAS} == {entry.name for entry in GRAPH.nodes}
    for entry, schema in SCHEMAS:
        assert schema.node == entry.name and schema.parameters, entry.name


@pytest.mark.parametrize('path, text', sorted(readme_tables(ROOT, GRAPH).items()))
def test_readme_parameter_tables_are_generated_from_the_schemas(path, text):
    with open(path) as stream:
        assert stream.read() == text, (
            '%s: a parameter table is stale; run scripts/parameter_tables' % path)


@pytest.mark.parametrize('entry, schema', SCHEMAS, ids=[e.name for e, _ in SCHEMAS])
def test_preset_files_override_only_declared_parameters_with_valid_values(entry, schema):
    for preset in ('lab', 'thesis'):
        for path in GRAPH.preset_files(entry.name, preset):
            values = read_params_file(path, entry.name)
            assert values, '%s has no block for %s' % (path, entry.name)
            schema.values(files=[path])     # raises for an unknown name or a bad value
            assert all(schema.by_name[name].default != value
                       for name, value in schema.check(values).items()), (
                '%s repeats a default' % path)

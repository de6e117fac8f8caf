"""The package READMEs' parameter tables, generated from the node schemas.

Each lab node's parameters are written once, in its schema
(``<package>/<package>/<node>_parameters.yaml``, :mod:`crane_common.parameter_schema`).
Its package README holds the table generated from it, with a column of the thesis
preset's overrides (``<node>_thesis.yaml`` next to the schema), between the markers of
:func:`crane_common.parameter_schema.readme_table_markers`.  ``scripts/parameter_tables``
rewrites the tables; ``test_parameter_docs`` fails when one is stale.
"""

import os

from crane_bringup.graph import load_graph
from crane_common.parameter_schema import package_schema, replace_readme_table


def lab_schemas(graph=None):
    """Return ``[(entry, schema)]`` of every lab node (hardware included)."""
    graph = graph or load_graph()
    return [(entry, package_schema(entry.package, entry.name)) for entry in graph.nodes]


def readme_tables(root, graph=None):
    """Return ``{readme path: text with every table regenerated}`` under source ``root``."""
    graph = graph or load_graph()
    texts = {}
    for entry, schema in lab_schemas(graph):
        path = os.path.join(root, entry.package, 'README.md')
        if path not in texts:
            with open(path) as stream:
                texts[path] = stream.read()
        table = schema.markdown_table('thesis', graph.preset_files(entry.name, 'thesis'))
        texts[path] = replace_readme_table(texts[path], schema, table)
    return texts

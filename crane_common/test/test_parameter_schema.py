"""The generate_parameter_library-format schema reader (crane_common.parameter_schema)."""

from crane_common.parameter_schema import (Parameter, Params, read_params_file,
                                           replace_readme_table, Schema, SchemaError)
import pytest


def _with(type_, default, validation):
    return Parameter('p', {'type': type_, 'default_value': default, 'description': 'x [-]',
                           'validation': validation})


@pytest.mark.parametrize('type_, default, validation, good, bad', [
    ('double', 1.0, {'bounds<>': [0.0, 2.0]}, [0.0, 2.0], [-0.1, 2.1]),
    ('double', 1.0, {'gt<>': [0.0]}, [1e-12], [0.0, -1.0]),
    ('double', 1.0, {'gt_eq<>': [0.0]}, [0.0], [-1e-12]),
    ('double', 1.0, {'lt<>': [2.0]}, [1.999], [2.0]),
    ('double', 1.0, {'lt_eq<>': [2.0]}, [2.0], [2.001]),
    ('double_array', [1.0], {'element_bounds<>': [0.0, 2.0]}, [[0.0, 2.0]], [[0.0, 2.5]]),
    ('double_array', [1.0], {'lower_element_bounds<>': [0.0]}, [[0.0]], [[-1.0, 1.0]]),
    ('double_array', [1.0], {'upper_element_bounds<>': [2.0]}, [[2.0]], [[1.0, 3.0]]),
    ('double_array', [1.0, 2.0], {'fixed_size<>': [2]}, [[3.0, 4.0]], [[1.0], [1.0] * 3]),
    ('int_array', [1, 2], {'size_gt<>': [1]}, [[1, 2]], [[1]]),
    ('int_array', [1], {'size_lt<>': [2]}, [[1]], [[1, 2]]),
    ('string_array', ['a'], {'not_empty<>': []}, [['b']], [[]]),
    ('string_array', ['a'], {'unique<>': None}, [['a', 'b']], [['a', 'a']]),
    ('string', 'lab', {'one_of<>': [['lab', 'thesis']]}, ['thesis'], ['other']),
    ('string_array', ['a'], {'subset_of<>': [['a', 'b']]}, [['b', 'a']], [['c']]),
    ('double_array', [1.0], {'crane_common::validators::elements_gt': [0.0]}, [[1e-9]],
     [[0.0], [1.0, -1.0]]),
    ('string', '', {'crane_common::validators::existing_file_or_empty': []}, [''],
     ['/no/such/file']),
])
def test_each_validator_accepts_and_refuses(type_, default, validation, good, bad):
    param = _with(type_, default, validation)
    for value in good:
        assert param.validate(param.coerce(value)) is None, value
    for value in bad:
        reason = param.validate(param.coerce(value))
        assert reason is not None and reason.startswith('p'), (value, reason)


@pytest.mark.parametrize('type_, value', [
    ('double', float('nan')), ('double', float('inf')), ('double_array', [1.0, float('nan')])])
def test_nan_and_inf_are_refused_for_every_number(type_, value):
    param = _with(type_, [1.0] if type_.endswith('array') else 1.0, {})
    assert 'finite' in param.validate(param.coerce(value))


def test_types_are_coerced_and_checked():
    assert _with('double', 1.0, {}).coerce(2) == 2.0
    assert isinstance(_with('double', 1.0, {}).coerce(2), float)
    assert _with('double_array', [1.0], {}).coerce((1, 2)) == [1.0, 2.0]
    with pytest.raises(ValueError, match='must be double'):
        _with('double', 1.0, {}).coerce(True)
    with pytest.raises(ValueError, match='must be bool'):
        _with('bool', True, {}).coerce(1)
    with pytest.raises(ValueError, match='must be int'):
        _with('int', 1, {}).coerce(1.5)
    with pytest.raises(ValueError, match='list'):
        _with('int_array', [1], {}).coerce(1)


@pytest.mark.parametrize('entry, message', [
    ({'type': 'float', 'default_value': 1.0, 'description': 'x'}, 'type must be'),
    ({'type': 'double', 'default_value': 1.0}, 'description'),
    ({'type': 'double', 'description': 'x'}, 'default_value'),
    ({'type': 'double', 'default_value': 1.0, 'description': 'x', 'units': 's'},
     'unknown fields'),
    ({'type': 'double', 'default_value': 1.0, 'description': 'x',
      'validation': {'positive<>': []}}, 'unknown validator'),
    ({'type': 'double', 'default_value': -1.0, 'description': 'x',
      'validation': {'gt<>': [0.0]}}, 'default is invalid'),
])
def test_a_malformed_entry_is_a_schema_error(entry, message):
    with pytest.raises(SchemaError, match=message):
        Parameter('p', entry)


@pytest.mark.parametrize('type_, default, validation, expected', [
    ('double', 1.0, {'bounds<>': [0.0, 2.0]}, (0.0, 2.0, '0 to 2')),
    ('double', 1.0, {'gt<>': [0.0], 'lt_eq<>': [2.0]}, (None, None, '> 0; <= 2')),
    ('int', 1, {'gt<>': [0], 'lt<>': [10]}, (1, 9, '> 0; < 10')),
    ('double', 1.0, {'gt_eq<>': [0.0]}, (None, None, '>= 0')),
    ('double_array', [1.0, 1.0], {'fixed_size<>': [2], 'element_bounds<>': [0.0, 3.0]},
     (0.0, 3.0, '2 elements; each 0 to 3')),
    ('string', 'a', {'one_of<>': [['a', 'b']]}, (None, None, 'one of a, b')),
])
def test_the_descriptor_range_is_what_a_set_accepts(type_, default, validation, expected):
    param = _with(type_, default, validation)
    assert param.numeric_range() == expected
    low, high, _ = expected
    if low is not None:
        assert param.accepts(low) and param.accepts(high)


SCHEMA = '''
node_a:
  rate:
    type: double
    default_value: 1.0
    description: "rate [Hz]"
    validation:
      bounds<>: [0.1, 10.0]
  gains:
    p:
      type: double_array
      default_value: [1.0, 2.0]
      description: "p gains [-]"
      read_only: true
'''


def test_groups_give_dotted_names_and_a_typed_view():
    schema = Schema.from_yaml(SCHEMA)
    assert schema.node == 'node_a' and schema.names() == ['rate', 'gains.p']
    params = schema.values()
    assert params.rate == 1.0 and params.gains.p == [1.0, 2.0] and params['gains.p'][1] == 2.0
    assert set(params) == {'rate', 'gains.p'} and list(params.gains) == ['p']
    with pytest.raises(AttributeError):
        params.rate = 2.0
    with pytest.raises(AttributeError):
        params.missing
    params.update({'rate': 3.0})
    assert params.rate == 3.0


def test_params_files_override_the_defaults_and_are_validated(tmp_path):
    schema = Schema.from_yaml(SCHEMA)
    path = tmp_path / 'thesis.yaml'
    path.write_text('/**/node_a:\n  ros__parameters:\n    gains:\n      p: [3, 4]\n'
                    '/**/node_b:\n  ros__parameters:\n    rate: 99.0\n')
    assert read_params_file(str(path), 'node_a') == {'gains.p': [3, 4]}
    assert read_params_file(str(path), 'node_b') == {'rate': 99.0}
    params = schema.values(files=[str(path)], overrides={'rate': 2})
    assert params.as_dict() == {'rate': 2.0, 'gains.p': [3.0, 4.0]}
    with pytest.raises(ValueError, match='rate'):
        schema.values(overrides={'rate': 99.0})
    with pytest.raises(ValueError, match='no parameter'):
        schema.values(overrides={'rat': 1.0})
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/crane/node_a:\n  ros__parameters:\n    rate: 0.0\n')
    with pytest.raises(ValueError, match='rate'):
        schema.values(files=[str(bad)])


def test_the_readme_table_is_generated_between_its_markers():
    schema = Schema.from_yaml(SCHEMA)
    table = schema.markdown_table()
    assert '| `rate` | `double` | `1` | rate [Hz] | 0.1 to 10 |' in table
    with_preset = schema.markdown_table('thesis', [])
    assert with_preset.startswith('| Parameter | Type | Default (lab) | thesis |')
    assert '| `gains.p` | `double_array` | `[1, 2]` | p gains [-] | read-only |' in table
    text = ('intro\n<!-- parameters node_a: generated from the schema, '
            'scripts/parameter_tables -->\nold\n<!-- end parameters node_a -->\nrest\n')
    new = replace_readme_table(text, schema)
    assert new.startswith('intro\n') and new.endswith('<!-- end parameters node_a -->\nrest\n')
    assert 'old' not in new and table in new
    with pytest.raises(ValueError, match='marker'):
        replace_readme_table('no markers', schema)


def test_params_view_of_a_plain_dict():
    view = Params({'a.b': 1, 'c': 2})
    assert view.a.b == 1 and view.c == 2 and view.get('x', 5) == 5 and len(view) == 2


def test_a_key_given_twice_is_a_schema_error():
    with pytest.raises(SchemaError, match='twice'):
        Schema.from_yaml('node_a:\n  g:\n    a: {type: int, default_value: 1, description: x}\n'
                         '  g:\n    b: {type: int, default_value: 1, description: x}\n')


def test_a_schema_part_and_start_up_defaults():
    schema = Schema.from_yaml(SCHEMA)
    assert schema.select(['rate']).names() == ['rate']
    assert schema.select(['rate'], keep=False).names() == ['gains.p']
    moved = schema.with_defaults({'rate': 2})
    assert moved.defaults() == {'rate': 2.0, 'gains.p': [1.0, 2.0]}
    assert schema.defaults()['rate'] == 1.0          # the original is unchanged
    with pytest.raises(ValueError, match='rate'):
        schema.with_defaults({'rate': 99.0})

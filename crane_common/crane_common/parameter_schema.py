"""Node parameter schemas in the YAML format of generate_parameter_library.

Each node's parameters are written once, in ``<package>/<package>/<node>_parameters.yaml``,
in the format ros2_controllers use (generate_parameter_library, "gpl")::

    position_controller:              # the node name
      control_period:
        type: double                  # bool, int, double, string, or <type>_array
        default_value: 0.01
        description: "nominal joint_states period [s]"
        read_only: false              # optional (false)
        validation:                   # optional
          bounds<>: [1.0e-4, 1.0]
      gains:                          # a group: a mapping without ``type``
        p1:
          type: double_array
          default_value: [0.1, 0.01, 0.001]
          description: "diagonal of P1 (eq. 4.7) [-]"
          validation:
            fixed_size<>: [3]
            element_bounds<>: [1.0e-9, 1.0e6]

The library itself is not installable here; this module reads that format (the subset
above), validates values against it and renders the README table.  Validators:
``bounds<>``, ``gt<>``, ``gt_eq<>``, ``lt<>``, ``lt_eq<>``, ``element_bounds<>``,
``lower_element_bounds<>``, ``upper_element_bounds<>``, ``fixed_size<>``, ``size_gt<>``,
``size_lt<>``, ``not_empty<>``, ``unique<>``, ``one_of<>``, ``subset_of<>``, and a custom
validator named ``package::module::function`` (gpl's spelling), called as
``function(value, *args)`` and returning the reason a value is refused, or None; its
``describe(*args)`` attribute, if any, gives the text of the descriptor.  NaN and Inf are
refused for every number.  Rules between parameters live in each package's
``validators`` module and are passed to the node's declaration.

ROS-free (PyYAML only): the in-process lab and the README generator use it without rclpy;
:mod:`crane_common.ros_params` declares a schema on a node.
"""

import array
import copy
import functools
import importlib.resources
import math
import os

import yaml

from crane_common.schema_validators import arguments, DESCRIBE, validator, VALIDATORS

SCALAR_TYPES = {'bool': bool, 'int': int, 'double': float, 'string': str}
TYPES = tuple(SCALAR_TYPES) + tuple(name + '_array' for name in SCALAR_TYPES)
_FIELDS = {'type', 'default_value', 'description', 'read_only', 'validation'}


class SchemaError(ValueError):
    """A schema file that does not follow the format (names the file and the entry)."""


class _UniqueKeyLoader(yaml.SafeLoader):
    """A YAML loader that refuses a key given twice in one mapping (PyYAML keeps the last)."""

    def construct_mapping(self, node, deep=False):
        keys = [self.construct_object(key, deep=deep) for key, _ in node.value]
        twice = sorted({k for k in keys if keys.count(k) > 1})
        if twice:
            raise SchemaError('%s: key(s) %s given twice in one mapping' % (
                node.start_mark, ', '.join(map(str, twice))))
        return super().construct_mapping(node, deep=deep)


def _kind(value):
    return 'bool' if isinstance(value, bool) else type(value).__name__


class Parameter:
    """One parameter of a schema: name (dotted for groups), type, default, validation."""

    def __init__(self, name, entry, where='schema'):
        """Read the entry ``{type, default_value, description, ...}`` of ``name``."""
        unknown = set(entry) - _FIELDS
        if unknown:
            raise SchemaError('%s: %s: unknown fields %s' % (where, name, sorted(unknown)))
        self.name = name
        self.type = entry.get('type')
        if self.type not in TYPES:
            raise SchemaError('%s: %s: type must be one of %s, got %r' % (
                where, name, ', '.join(TYPES), self.type))
        self.is_array = self.type.endswith('_array')
        self.element_type = SCALAR_TYPES[self.type.replace('_array', '')]
        self.description = str(entry.get('description', '')).strip()
        if not self.description:
            raise SchemaError('%s: %s: a description (with its unit) is required' % (
                where, name))
        self.read_only = bool(entry.get('read_only', False))
        self.validations = [(key, arguments(args)) for key, args in
                            (entry.get('validation') or {}).items()]
        for key, _ in self.validations:
            if key not in VALIDATORS and '::' not in key:
                raise SchemaError('%s: %s: unknown validator %r' % (where, name, key))
        if 'default_value' not in entry:
            raise SchemaError('%s: %s: default_value is required' % (where, name))
        self.default = self.coerce(entry['default_value'])
        reason = self.validate(self.default)
        if reason is not None:
            raise SchemaError('%s: %s: the default is invalid: %s' % (where, name, reason))

    def coerce(self, value):
        """Return ``value`` as this parameter's Python type (int -> float for doubles).

        Raises ValueError for a value of another type (a bool is no number, a number no
        string).
        """
        if self.is_array:
            if isinstance(value, array.array):
                value = list(value)
            if not isinstance(value, (list, tuple)):
                raise ValueError('%s must be a list of %s, got %s' % (
                    self.name, self.type[:-6], _kind(value)))
            return [self._coerce_element(element) for element in value]
        return self._coerce_element(value)

    def _coerce_element(self, value):
        want = self.element_type
        if want is float and isinstance(value, int) and not isinstance(value, bool):
            return float(value)
        if isinstance(value, bool) != (want is bool) or not isinstance(value, want):
            raise ValueError('%s must be %s, got %s %r' % (
                self.name, self.type.replace('_array', ' elements'), _kind(value), value))
        return value

    def validate(self, value):
        """Return None if ``value`` (of this parameter's type) is acceptable, else why not."""
        values = value if self.is_array else [value]
        if self.element_type in (int, float):
            for element in values:
                if not math.isfinite(element):
                    return '%s must be finite, got %r' % (self.name, element)
        for key, args in self.validations:
            reason = validator(key)(self, value, *args)
            if reason is not None:
                return reason
        return None

    def numeric_range(self):
        """Return ``(from, to, text)`` for the ``ParameterDescriptor``.

        ``from``/``to`` are the inclusive ends of the range a set accepts (of the value, or
        of every element of an array), None where the validation sets none or where an end
        is exclusive (a float range cannot hold it).  ``text`` is the rule for the
        description where the range does not say it all ('' otherwise).
        """
        if self.element_type not in (int, float):
            return None, None, self.rule_text()
        low = high = None
        low_open = high_open = False
        for key, args in self.validations:
            if key in ('bounds<>', 'element_bounds<>'):
                low, high = args[0], args[1]
            elif key in ('gt_eq<>', 'lower_element_bounds<>'):
                low = args[0]
            elif key in ('lt_eq<>', 'upper_element_bounds<>'):
                high = args[0]
            elif key == 'gt<>':
                low, low_open = args[0], True
            elif key == 'lt<>':
                high, high_open = args[0], True
        if self.element_type is int:
            if low_open:
                low, low_open = int(math.floor(low)) + 1, False
            if high_open:
                high, high_open = int(math.ceil(high)) - 1, False
        text = self.rule_text()
        if low is None or high is None or low_open or high_open:
            return None, None, text
        return self.element_type(low), self.element_type(high), text

    def rule_text(self):
        """Return the validation as text (the README's column, the descriptor's constraints)."""
        parts = []
        for key, args in self.validations:
            describe = DESCRIBE.get(key)
            if describe is None and '::' in key:
                describe = getattr(validator(key), 'describe', None)
                text = describe(*args) if describe is not None else key
            elif describe is not None:
                text = describe(*args)
            else:
                continue
            if text:
                parts.append(text)
        return '; '.join(parts)

    def table_row(self, preset_values=None):
        """Return the README table row: name, type, default, [preset value], description, rule.

        ``preset_values``: a preset's overrides (flat dict), for a column of its own.
        """
        rule = self.rule_text()
        if self.read_only:
            rule = ('read-only; ' + rule) if rule else 'read-only'
        cells = ['`%s`' % self.name, '`%s`' % self.type, '`%s`' % _text(self.default)]
        if preset_values is not None:
            cells.append('`%s`' % _text(preset_values[self.name])
                         if self.name in preset_values else '')
        cells += [self.description.replace('|', '\\|'), rule.replace('|', '\\|')]
        return '| %s |' % ' | '.join(cells)

    def accepts(self, element):
        """Return True if a set of ``element`` (every element, for an array) is accepted."""
        value = [element] * len(self.default) if self.is_array else element
        try:
            return self.validate(self.coerce(value)) is None
        except ValueError:
            return False


def _text(value):
    """Return a value as the README shows it (YAML spelling, %g for floats)."""
    if isinstance(value, str):
        return '"%s"' % value
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, list):
        return '[%s]' % ', '.join(_text(v) for v in value)
    if isinstance(value, float):
        return '%g' % value
    return str(value)


class Schema:
    """The parameters of one node, in file order (see the module docstring)."""

    def __init__(self, node, parameters, path=None):
        """Hold ``parameters`` (:class:`Parameter`) of ``node`` read from ``path``."""
        self.node = node
        self.parameters = list(parameters)
        self.path = path
        self.by_name = {p.name: p for p in self.parameters}

    @classmethod
    def from_yaml(cls, text, where='schema'):
        """Parse a schema document: one top-level key, the node name."""
        document = yaml.load(text, Loader=_UniqueKeyLoader)
        if not isinstance(document, dict) or len(document) != 1:
            raise SchemaError('%s: one top-level key (the node name) expected' % where)
        [(node, tree)] = document.items()
        parameters = []
        _collect(tree or {}, '', parameters, where)
        return cls(node, parameters, where)

    @classmethod
    def load(cls, path):
        """Read the schema file at ``path``."""
        with open(path) as stream:
            return cls.from_yaml(stream.read(), path)

    def names(self):
        """Return the parameter names in file order."""
        return [p.name for p in self.parameters]

    def select(self, names, keep=True):
        """Return a schema of the parameters in ``names`` (``keep=False``: all others)."""
        names = set(names)
        return Schema(self.node, [p for p in self.parameters if (p.name in names) == keep],
                      self.path)

    def with_defaults(self, defaults):
        """Return a copy whose parameters in ``defaults`` (name -> value) default to them.

        For defaults that come from elsewhere at start-up (the sensor driver's
        calibration from crane.yaml); each is coerced and validated (ValueError).
        """
        parameters = []
        for param in self.parameters:
            if param.name in defaults:
                param = copy.copy(param)
                param.default = param.coerce(defaults[param.name])
                reason = param.validate(param.default)
                if reason is not None:
                    raise ValueError(reason)
            parameters.append(param)
        return Schema(self.node, parameters, self.path)

    def defaults(self):
        """Return a fresh dict name -> default value (the lab preset)."""
        return {p.name: _copy(p.default) for p in self.parameters}

    def check(self, values):
        """Coerce and validate a dict name -> value; return the coerced dict (ValueError)."""
        checked = {}
        for name, value in values.items():
            param = self.by_name.get(name)
            if param is None:
                raise ValueError('%s has no parameter %r' % (self.node, name))
            value = param.coerce(value)
            reason = param.validate(value)
            if reason is not None:
                raise ValueError(reason)
            checked[name] = value
        return checked

    def values(self, overrides=None, files=()):
        """Return :class:`Params`: the defaults, then each ROS params file, then ``overrides``.

        ``files`` are ROS 2 parameter files (``/**/<node>: ros__parameters: ...``); only
        this node's blocks are read.  Every value is coerced and validated (ValueError).
        """
        values = self.defaults()
        for path in files:
            values.update(self.check(read_params_file(path, self.node)))
        values.update(self.check(dict(overrides or {})))
        return Params(values)

    def markdown_table(self, preset=None, preset_files=()):
        """Return the README table of the parameters (generated; see scripts/parameter_tables).

        With ``preset`` and its parameter files, a column shows that preset's overrides.
        """
        head = ['Parameter', 'Type', 'Default (lab)'] + ([preset] if preset else []) + [
            'Description', 'Valid']
        overrides = {}
        for path in preset_files:
            overrides.update(self.check(read_params_file(path, self.node)))
        lines = ['| %s |' % ' | '.join(head), '|%s' % ('---|' * len(head))]
        lines += [p.table_row(overrides if preset else None) for p in self.parameters]
        return '\n'.join(lines) + '\n'


def _collect(tree, prefix, parameters, where):
    if not isinstance(tree, dict):
        raise SchemaError('%s: %s: a group or a parameter entry expected' % (where, prefix))
    for key, entry in tree.items():
        name = prefix + str(key)
        if not isinstance(entry, dict):
            raise SchemaError('%s: %s: a group or a parameter entry expected' % (where, name))
        if 'type' in entry:
            parameters.append(Parameter(name, entry, where))
        else:
            _collect(entry, name + '.', parameters, where)


def _copy(value):
    return list(value) if isinstance(value, list) else value


@functools.lru_cache(maxsize=None)
def package_schema(package, node):
    """Return the schema ``<package>/<node>_parameters.yaml`` shipped in the Python package.

    Parsed once per process (pure-Python YAML is slow); the schema is not to be changed
    (:meth:`Schema.with_defaults` and :meth:`Schema.select` return new ones).
    """
    resource = importlib.resources.files(package) / ('%s_parameters.yaml' % node)
    return Schema.from_yaml(resource.read_text(), '%s/%s_parameters.yaml' % (package, node))


def preset_file(package, node, preset):
    """Return the path of ``<package>/<node>_<preset>.yaml`` (a preset's overrides) or None.

    The lab preset is the schema defaults; the thesis preset of a node whose settings
    differ is ``<node>_thesis.yaml`` next to its schema (installed also to
    ``share/<package>/config/``).
    """
    resource = importlib.resources.files(package) / ('%s_%s.yaml' % (node, preset))
    return str(resource) if resource.is_file() else None


def node_parameters(package, node, preset='lab', overrides=None):
    """Return the :class:`Params` a node starts with for ``preset`` (as bringup starts it).

    The schema defaults, the preset's file (:func:`preset_file`) and ``overrides``; a node
    with a ``preset`` parameter gets ``preset`` too (bringup's ``-p preset:=``).
    """
    schema = package_schema(package, node)
    path = preset_file(package, node, preset)
    values = {'preset': preset} if 'preset' in schema.by_name else {}
    values.update(overrides or {})
    return schema.values(overrides=values, files=[path] if path else [])


def _flatten(tree, prefix=''):
    flat = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            flat.update(_flatten(value, '%s%s.' % (prefix, key)))
        else:
            flat[prefix + str(key)] = value
    return flat


def _matches(key, node):
    """Return True if the params-file key ``key`` applies to node ``node`` (any namespace)."""
    key = key.strip('/')
    return key in (node, '**', '**/' + node) or key.endswith('/' + node)


def read_params_file(path, node):
    """Return the flat ``ros__parameters`` of ``node`` in the ROS 2 params file ``path``."""
    return {name: copy.deepcopy(value)
            for name, value in _params_file_blocks(path, os.stat(path).st_mtime_ns, node)}


@functools.lru_cache(maxsize=64)
def _params_file_blocks(path, mtime_ns, node):
    """Return ``((name, value), ...)`` of ``node`` in ``path`` (parsed once per version)."""
    with open(path) as stream:
        document = yaml.safe_load(stream) or {}
    flat = {}
    for key, block in document.items():
        if _matches(str(key), node):
            flat.update(_flatten((block or {}).get('ros__parameters') or {}))
    return tuple(flat.items())


class Params:
    """Typed view of a node's parameter values: ``params.gains.p1`` or ``params['gains.p1']``.

    The node keeps one instance and :meth:`update` applies an accepted set in place, so
    every holder sees the new values.
    """

    def __init__(self, values, prefix=''):
        """Wrap the flat dict ``values`` (shared, not copied) below ``prefix``."""
        object.__setattr__(self, '_values', values)
        object.__setattr__(self, '_prefix', prefix)

    def __getattr__(self, name):
        key = self._prefix + name
        values = self._values
        if key in values:
            return values[key]
        group = key + '.'
        if any(k.startswith(group) for k in values):
            return Params(values, group)
        raise AttributeError('no parameter %r' % key)

    def __setattr__(self, name, value):
        raise AttributeError('parameters are set through the node (ros2 param set)')

    def __getitem__(self, key):
        return self._values[self._prefix + key]

    def __contains__(self, key):
        return self._prefix + key in self._values

    def __iter__(self):
        return (k[len(self._prefix):] for k in self._values if k.startswith(self._prefix))

    def __len__(self):
        return sum(1 for _ in self)

    def keys(self):
        """Return the names below this group."""
        return list(self)

    def items(self):
        """Return ``(name, value)`` pairs below this group."""
        return [(k, self[k]) for k in self]

    def get(self, key, default=None):
        """Return the value of ``key`` or ``default``."""
        return self[key] if key in self else default

    def as_dict(self):
        """Return a copy of the values as a flat dict."""
        return dict(self.items())

    def update(self, changed):
        """Apply accepted values (flat names) in place."""
        self._values.update(changed)

    def __repr__(self):
        return 'Params(%r)' % (self.as_dict(),)


def readme_table_markers(node):
    """Return the begin/end comment lines around the generated table of ``node``."""
    return ('<!-- parameters %s: generated from the schema, scripts/parameter_tables -->'
            % node, '<!-- end parameters %s -->' % node)


def replace_readme_table(text, schema, table=None):
    """Return README ``text`` with the table of ``schema.node`` (generated) put in place."""
    begin, end = readme_table_markers(schema.node)
    head, found, rest = text.partition(begin)
    if not found:
        raise ValueError('no %r marker' % begin)
    _, found, tail = rest.partition(end)
    if not found:
        raise ValueError('no %r marker' % end)
    table = schema.markdown_table() if table is None else table
    return head + begin + '\n' + table + end + tail

"""Parameters of the ``estimator`` node (thesis §5.2, §6.1): its schema, read once.

The parameters are written once, in ``estimator_parameters.yaml`` (the format of
generate_parameter_library, :mod:`crane_common.parameter_schema`), which also gives the
reasons of the lab's departures from Tables 6.1/6.2.
:class:`crane_estimation.estimator.EstimatorCore` maps the filter settings onto
:class:`~crane_estimation.joint_estimator.JointEstimator`.

Units: SI, radians.
"""

from crane_common.parameter_schema import package_schema

ARMS = ('lower_arm', 'upper_arm')
"""The two arms, in the order of every per-arm list (estimator/state, parameters)."""

MODEL_PARAMETERS = ('preset', 'crane_parameters')
"""The node parameters that select the crane model; the others are filter settings."""

_SCHEMA = []


def estimator_schema():
    """Return the node's :class:`~crane_common.parameter_schema.Schema` (parsed once)."""
    if not _SCHEMA:
        _SCHEMA.append(package_schema('crane_estimation', 'estimator'))
    return _SCHEMA[0]


def estimator_defaults():
    """Return the filter settings' defaults (name -> value), the schema's without the model."""
    return {name: value for name, value in estimator_schema().defaults().items()
            if name not in MODEL_PARAMETERS}


def check_estimator_settings(changed):
    """Return ``changed`` filter settings coerced and validated (ValueError if any is bad)."""
    schema = estimator_schema()
    unknown = [name for name in changed
               if name in MODEL_PARAMETERS or name not in schema.by_name]
    if unknown:
        raise ValueError('unknown estimator setting(s) %s' % unknown)
    return schema.check(changed)

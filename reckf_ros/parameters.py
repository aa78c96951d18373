"""The parameters of :mod:`reckf_ros.param_table` as the code uses them (no ROS imports).

- typed configs: :func:`config_class` makes a frozen dataclass of a node's
  parameters (or of those a :class:`Rebuild` flag names), :func:`config` fills
  one, :func:`rebuilds` says what a change of config rebuilds;
- values: :func:`defaults`, :func:`coerce` (a ``--set`` string or a YAML value
  to the parameter's type), :func:`validate`, :func:`validate_together`,
  :func:`resolve` (defaults updated with validated overrides);
- files: :func:`load_params_file` and :func:`params_yaml` (ROS 2 params files).

``validate(name, value)`` returns ``None`` for an acceptable value and a
human-readable reason otherwise; it is what ``ros2 param set`` answers with.
The table's names (``PARAMS``, ``MASS``, ``CG``, ``Rebuild``, ...) are
re-exported here: ``parameters.PARAMS`` is the table.
"""
from __future__ import annotations

import dataclasses
import math
from functools import lru_cache
from typing import Any, Mapping

from .param_table import (ALGORITHMS, BOTH, CG, DEFAULT_WHEEL_JOINTS, EXECUTORS, FILTER, MASS,
                          NODE_ONLY, PARAMS, PITCH_SOURCES, TYRE, WHEELS, ParamSpec, Rebuild,
                          _TABLE)

__all__ = ['ALGORITHMS', 'BOTH', 'CG', 'DEFAULT_WHEEL_JOINTS', 'EXECUTORS', 'FILTER', 'MASS',
           'NODE_ONLY', 'PARAMS', 'PITCH_SOURCES', 'TYRE', 'WHEELS', 'ParamSpec', 'Rebuild',
           'CgNodeConfig', 'MassNodeConfig', 'WheelConditioning', 'coerce', 'config',
           'config_class', 'defaults', 'load_params_file', 'names_for', 'params_yaml',
           'rebuilds', 'resolve', 'validate', 'validate_together']



# ---------------------------------------------------------------- typed configs
def _field_type(spec: ParamSpec) -> type:
    return tuple if spec.kind is list else spec.kind


def _frozen(value: Any) -> Any:
    return tuple(value) if isinstance(value, list) else value


def config_class(node: str | None = None, rebuild: Rebuild | None = None,
                 name: str | None = None) -> type:
    """A frozen dataclass with one typed field per parameter, generated from the table.

    The parameters of ``node`` (all when None) whose ``rebuild`` includes
    ``rebuild`` (all when None), in table order; a list parameter is a
    tuple field. One class per argument set (cached), so two configs of
    the same parameters compare field by field. The estimators read their
    parameters once into one (:func:`config`) and use attributes
    (``cfg.wheel_radius``), never a name looked up at run time.
    """
    return _config_class(node, rebuild, name)


@lru_cache(maxsize=None)
def _config_class(node, rebuild, name) -> type:
    specs = [p for p in _TABLE if (node is None or node in p.nodes)
             and (rebuild is None or rebuild & p.rebuild)]
    cls_name = name or ''.join(w.title() for w in (node or 'all').split('_')) + 'Config'
    cls = dataclasses.make_dataclass(cls_name, [(p.name, _field_type(p)) for p in specs],
                                     frozen=True, slots=True)
    cls.__module__ = __name__
    which = f' flagged {rebuild.name}' if rebuild else ''
    cls.__doc__ = f'The parameters of {node or "every node"}{which}, typed and frozen (the table).'
    globals().setdefault(cls_name, cls)     # found by name (pickle) when made at import
    return cls


def config(cls: type, values: Any):
    """An instance of the config class ``cls`` from ``values``: a mapping of names (the
    resolved parameters) or another config that has every field of ``cls``."""
    get = values.__getitem__ if isinstance(values, Mapping) else values.__getattribute__
    return cls(**{f.name: _frozen(get(f.name)) for f in dataclasses.fields(cls)})


def rebuilds(old, new) -> Rebuild:
    """What changing the config ``old`` into ``new`` (same class) rebuilds: the union of
    the ``rebuild`` flags of the parameters that differ."""
    out = Rebuild.NONE
    for f in dataclasses.fields(new):
        if getattr(old, f.name) != getattr(new, f.name):
            out |= PARAMS[f.name].rebuild
    return out


#: the configs the estimators read (made here, at import, so that they pickle)
MassNodeConfig = config_class(MASS)
CgNodeConfig = config_class(CG)
WheelConditioning = config_class(rebuild=WHEELS, name='WheelConditioning')


def names_for(node: str) -> list[str]:
    """Parameter names a node declares, in table order."""
    return [p.name for p in _TABLE if node in p.nodes]


def defaults(node: str | None = None) -> dict[str, Any]:
    """Default values (copies) of one node's parameters, or of all."""
    return {p.name: (list(p.default) if isinstance(p.default, list) else p.default)
            for p in _TABLE if node is None or node in p.nodes}


def coerce(name: str, value: Any) -> Any:
    """Convert a value (e.g. a ``--set`` string or a YAML int) to the parameter's type.

    Raises ``KeyError`` for an unknown name, ``ValueError`` for a value that
    cannot be converted or fails :func:`validate`.
    """
    if name not in PARAMS:
        raise KeyError(f'unknown parameter {name!r}; known: {", ".join(PARAMS)}')
    spec = PARAMS[name]
    try:
        if spec.kind is list:
            if value is None:              # rcl reads an empty YAML list as 'not set'
                value = []
            if isinstance(value, str):
                value = [v.strip() for v in value.strip('[]').split(',') if v.strip()]
            value = [str(v) for v in value]
        elif spec.kind is float:
            value = float(value)
        elif spec.kind is int:
            if isinstance(value, float) and not value.is_integer():
                raise ValueError(f'{name} must be an integer, got {value}')
            value = int(value)
        elif spec.kind is str:
            value = str(value)
    except (TypeError, ValueError) as err:
        raise ValueError(f'{name}: cannot use {value!r}: {err}') from None
    reason = validate(name, value)
    if reason:
        raise ValueError(reason)
    return value


def validate(name: str, value: Any) -> str | None:
    """``None`` if ``value`` is admissible for ``name``, else the reason."""
    spec = PARAMS.get(name)
    if spec is None:
        return f'unknown parameter {name!r}'
    if spec.kind is list and name == 'steering_joints':
        if (not isinstance(value, (list, tuple)) or len(value) not in (0, 2)
                or not all(isinstance(v, str) and v for v in value)
                or len(set(value)) != len(value)):
            return f'{name} must be empty or 2 different non-empty joint names (FL, FR)'
        return None
    if spec.kind is list:
        if (not isinstance(value, (list, tuple)) or len(value) != 4
                or not all(isinstance(v, str) and v for v in value)):
            return f'{name} must be 4 non-empty joint names (FL, FR, RL, RR)'
        if len(set(value)) != 4:
            return f'{name} must name 4 different joints'
        return None
    if spec.kind is str:
        if name == 'algorithm' and value not in ALGORITHMS:
            return f"algorithm must be one of {ALGORITHMS}, got {value!r}"
        if name == 'pitch_source' and value not in PITCH_SOURCES:
            return f"pitch_source must be one of {PITCH_SOURCES}, got {value!r}"
        if name == 'executor' and value not in EXECUTORS:
            return f"executor must be one of {EXECUTORS}, got {value!r}"
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return f'{name} must be a number, got {value!r}'
    v = float(value)
    if math.isnan(v) or (math.isinf(v) and not (spec.high == math.inf and v > 0)):
        return f'{name} must be finite, got {value}'
    if spec.low is not None:
        if spec.low_open and not v > spec.low:
            return f'{name} must be > {spec.low} {spec.unit}'.rstrip() + f', got {value}'
        if not spec.low_open and v < spec.low:
            return f'{name} must be >= {spec.low} {spec.unit}'.rstrip() + f', got {value}'
    if spec.high is not None and v > spec.high:
        return f'{name} must be <= {spec.high} {spec.unit}'.rstrip() + f', got {value}'
    return None


def validate_together(values: Mapping[str, Any]) -> str | None:
    """Checks that involve more than one parameter (e.g. a inside the wheelbase)."""
    L = values.get('wheelbase')
    a0 = values.get('initial_front_axle_distance')
    if L is not None and a0 is not None and not 0.0 < a0 < L:
        return (f'initial_front_axle_distance ({a0} m) must lie strictly inside '
                f'the wheelbase (0, {L}) m')
    lo, hi = values.get('min_slip'), values.get('max_slip')
    if lo is not None and hi is not None and not lo < hi:
        return f'min_slip ({lo}) must be below max_slip ({hi})'
    return None


def resolve(node: str, overrides: Mapping[str, Any] | None = None,
            ignore_unknown: bool = False) -> dict[str, Any]:
    """Defaults for ``node`` updated with validated ``overrides``.

    Keys of other nodes are ignored (a shared params file); unknown keys raise
    ``KeyError`` unless ``ignore_unknown``.
    """
    values = defaults(node)
    for name, value in (overrides or {}).items():
        if name not in PARAMS:
            if ignore_unknown:
                continue
            raise KeyError(f'unknown parameter {name!r}')
        if node not in PARAMS[name].nodes:
            continue
        values[name] = coerce(name, value)
    reason = validate_together(values)
    if reason:
        raise ValueError(reason)
    return values


def load_params_file(path, node: str) -> dict[str, Any]:
    """The ``ros__parameters`` of ``node`` in a standard ROS 2 params file.

    Accepts the node name with or without a leading slash and the ``/**``
    wildcard section; later sections override earlier ones.
    """
    import yaml
    # libyaml's parser when PyYAML has it (15 x faster than the pure-Python one;
    # the same safe constructor either way)
    loader = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)
    with open(path, encoding='utf-8') as fh:
        doc = yaml.load(fh, Loader=loader) or {}
    out: dict[str, Any] = {}
    for key in ('/**', node, '/' + node):
        section = doc.get(key) or {}
        out.update(section.get('ros__parameters') or {})
    return out


def params_yaml(values_by_node: Mapping[str, Mapping[str, Any]],
                header: str = '') -> str:
    """A commented ROS 2 params file: one section per node, every key explained."""
    lines = [f'# {line}' if line else '#' for line in header.splitlines()]
    for node, values in values_by_node.items():
        lines.append(f'{node}:')
        lines.append('  ros__parameters:')
        for name in names_for(node):
            if name not in values:
                continue
            spec = PARAMS[name]
            unit = f' [{spec.unit}]' if spec.unit else ''
            lines.append(f'    # {spec.description}{unit}; default {_yaml_value(spec.default)}')
            lines.append(f'    {name}: {_yaml_value(values[name])}')
    return '\n'.join(lines) + '\n'


def _yaml_value(v: Any) -> str:
    if isinstance(v, str):
        return f"'{v}'"
    if isinstance(v, (list, tuple)):
        return '[' + ', '.join(_yaml_value(x) for x in v) + ']'
    if isinstance(v, float):
        if math.isinf(v):
            return '.inf' if v > 0 else '-.inf'
        return repr(v)
    return str(v)

"""The parameters an offline run starts from: a params file, ``--set`` overrides, the protocol.

The spec's evaluation protocol, for ``evaluate`` and every outside check:
``initial_mass`` = :data:`PROTOCOL_INITIAL_MASS` and
``initial_front_axle_distance`` = wheelbase / 2, whatever the params file
says; all else from the file. ``estimate`` starts from the file's own
initial values (``protocol=False``).
"""
from __future__ import annotations

import argparse
from typing import Any, Mapping, Optional, Sequence

from .. import parameters

PROTOCOL_INITIAL_MASS = 800.0

#: file keys that are ROS's own, not estimator parameters (silently ignored)
_ROS_KEYS = {'use_sim_time', 'qos_overrides', 'start_type_description_service'}


class EvaluateError(Exception):
    """A usage problem (bad parameter, missing file): exit code 2."""


def cli_parser(prog: str, description: str, params_help: str) -> argparse.ArgumentParser:
    """The command line of an offline tool (``evaluate``, ``estimate``), with the
    ``--params FILE`` both read through :func:`build_params`."""
    p = argparse.ArgumentParser(prog=prog, description=description)
    p.add_argument('--params', metavar='FILE', help=params_help)
    return p


def parse_sets(items: Sequence[str]) -> dict[str, Any]:
    """``name=value`` strings to validated values (YAML syntax: ``.inf``, lists).

    Raises :class:`EvaluateError` naming the parameter for an unknown name or
    a refused value.
    """
    import yaml
    out: dict[str, Any] = {}
    for item in items or ():
        name, sep, text = item.partition('=')
        name = name.strip()
        if not sep or not name:
            raise EvaluateError(f'--set {item!r}: expected name=value')
        if name not in parameters.PARAMS:
            raise EvaluateError(f'--set {item}: unknown parameter {name!r} (known: '
                                f'{", ".join(n for n in parameters.PARAMS if n != "algorithm")})')
        if name == 'algorithm':
            raise EvaluateError(f'--set {item}: choose the filter with --algorithm')
        try:
            parsed = yaml.safe_load(text)
        except yaml.YAMLError:
            parsed = text
        try:
            out[name] = parameters.coerce(name, parsed)
        except ValueError as err:
            try:
                out[name] = parameters.coerce(name, text)
            except ValueError:
                raise EvaluateError(f'--set {item}: {err}') from None
    return out


def build_params(params_file, sets: Optional[Mapping[str, Any]] = None,
                 warn=None, protocol: bool = True) -> tuple[dict, dict]:
    """(mass_node params, cg_node params) under the evaluation protocol.

    ``sets`` are already-validated overrides (see :func:`parse_sets`). Keys
    of the file that are no estimator parameter are dropped (reported through
    ``warn``); refused file values raise :class:`EvaluateError`. With
    ``protocol=False`` (``estimate``) the initial values are the file's own;
    ``params_file=None`` is the defaults.
    """
    sets = dict(sets or {})
    out = []
    for node in parameters.BOTH:
        try:
            raw = parameters.load_params_file(params_file, node) if params_file else {}
        except (OSError, ValueError) as err:
            raise EvaluateError(f'cannot read params file {params_file}: {err}') from None
        values = {}
        for name, value in raw.items():
            if name in parameters.PARAMS:
                if node in parameters.PARAMS[name].nodes:
                    values[name] = value
            elif name not in _ROS_KEYS and warn:
                warn(f'{params_file}: {node}: ignoring {name!r} (not an estimator parameter)')
        if node == parameters.MASS and protocol:
            values['initial_mass'] = PROTOCOL_INITIAL_MASS
        values.update({k: v for k, v in sets.items() if node in parameters.PARAMS[k].nodes})
        if node == parameters.CG and protocol and 'initial_front_axle_distance' not in sets:
            try:
                wheelbase = parameters.coerce('wheelbase', values.get(
                    'wheelbase', parameters.PARAMS['wheelbase'].default))
            except ValueError as err:
                raise EvaluateError(f'{params_file}: {node}: {err}') from None
            values['initial_front_axle_distance'] = wheelbase / 2.0
        try:
            out.append(parameters.resolve(node, values))
        except (KeyError, ValueError) as err:
            raise EvaluateError(f'{params_file}: {node}: {err}') from None
    return out[0], out[1]

"""The nodes' command line, as ``ros2 run`` and ``ros2 launch`` pass it.

Everything between ``--ros-args`` and ``--`` (or the end) belongs to ROS
(rclpy's ``remove_ros_args``, i.e. rcl's own parser, tells the two apart);
launch_ros appends ``--ros-args -r __node:=NAME --params-file FILE ... -r
FROM:=TO`` to every node it starts. The rest is the node's own: ``-h`` /
``--help``, and nothing else. An unknown option there, or an unknown ROS
argument, is refused with one line on stderr and exit 2 (argparse's
convention) instead of being ignored.

``--help`` prints the node module's docstring as plain text (:func:`plain`
drops the reST markup the docstrings keep for the API docs) and the node's
parameters from the one table.
"""
from __future__ import annotations

import argparse
import ast
import inspect
import os
import re
import sys
from typing import Optional

from rclpy._rclpy_pybind11 import RCLError, UnknownROSArgsError
from rclpy.utilities import remove_ros_args

from .. import parameters

_ROLE = re.compile(r':[a-z]+(?::[a-z]+)?:`(~?)([^`]+)`')
_LITERAL = re.compile(r'``([^`]+)``')


def plain(text: str) -> str:
    """``text`` without reST markup: ````x```` is x, ``:class:`~a.b.C``` is C
    (``~`` keeps the last component, as Sphinx shows it), ``:mod:`a.b``` is a.b."""
    text = _ROLE.sub(lambda m: m.group(2).rsplit('.', 1)[-1] if m.group(1) else m.group(2),
                     text)
    return _LITERAL.sub(r'\1', text)


class _Parser(argparse.ArgumentParser):
    """argparse with its error in one line (its own prints the usage too)."""

    def error(self, message):
        self.exit(2, f'{self.prog}: {message} (ROS arguments go after --ros-args; '
                     f'see {self.prog} --help)\n')


def parser(node_class, name: str) -> argparse.ArgumentParser:
    """The node's own options (``-h`` only); its help text is the module doc
    and the parameter table, in plain text."""
    doc = inspect.getdoc(sys.modules[node_class.__module__]) or name
    lines = ['parameters (name [unit], default: meaning), set with -p NAME:=VALUE:']
    for pname in parameters.names_for(name):
        spec = parameters.PARAMS[pname]
        unit = f' [{spec.unit}]' if spec.unit else ''
        lines.append(f'  {pname}{unit}, {parameters._yaml_value(spec.default)}: '
                     f'{plain(spec.description)}')
    return _Parser(
        prog=name, allow_abbrev=False, formatter_class=argparse.RawDescriptionHelpFormatter,
        usage=(f'ros2 run reckf_ros {name} [-h] [--ros-args [-p NAME:=VALUE] '
               '[--params-file FILE] [-r FROM:=TO] ...]'),
        description=plain(doc), epilog='\n'.join(lines))


def help_text(node_class, name: str) -> str:
    """What ``<node> --help`` prints."""
    return parser(node_class, name).format_help()


def ros_args_problem(argv) -> Optional[str]:
    """What is wrong with the ``--ros-args`` part, in one sentence, or ``None``.

    Checked before rcl parses them (its parser logs its own error lines and
    raises): a ``-p``/``--param`` without ``NAME:=VALUE``, a ``--params-file``
    that is missing or unreadable, an option without its value.
    """
    inside, i = False, 0
    while i < len(argv):
        a = argv[i]
        i += 1
        if a in ('--ros-args', '--'):
            inside = a == '--ros-args'
            continue
        if not inside or a not in ('-p', '--param', '--params-file', '-r', '--remap'):
            continue
        if i >= len(argv) or argv[i].startswith('-'):
            return f'{a} needs a value'
        value = argv[i]
        i += 1
        if a in ('-p', '--param') and ':=' not in value:
            return f"bad parameter '{a} {value}': write {a} NAME:=VALUE"
        if a in ('-r', '--remap') and ':=' not in value:
            return f"bad remapping '{a} {value}': write {a} FROM:=TO"
        if a == '--params-file':
            if not os.path.isfile(value):
                return f'params file not found: {value}'
            if not os.access(value, os.R_OK):
                return f'params file not readable: {value}'
    return None


def rcl_reason(err: Exception) -> str:
    """The first sentence of an rcl error, without the C source locations."""
    text = str(err).replace('failed to initialize rcl: ', '')
    text = re.split(r'(?:\. Error: |, at /)', text, maxsplit=1)[0].strip().rstrip('.')
    if 'parameter override rule' in text:
        text += " (write -p NAME:=VALUE)"
    return text


def _unknown_ros_args(err: UnknownROSArgsError) -> str:
    try:
        names = ' '.join(ast.literal_eval(str(err)))
    except (ValueError, SyntaxError, TypeError):
        names = str(err)
    return f'unknown ROS argument: {names}'


def check(node_class, name: str, args=None) -> Optional[int]:
    """The exit code when the command line ends the node before it starts, else None.

    ``args`` is a full ``argv`` (program name first; ``sys.argv`` when None), as
    ``rclpy.init`` takes it. ``--help`` prints :func:`help_text` (0); malformed or
    unknown ROS arguments and unknown node options print one line (2).
    """
    argv = list(sys.argv if args is None else args)
    problem = ros_args_problem(argv[1:])
    own = None
    if problem is None:
        try:
            own = remove_ros_args(argv)[1:]
        except UnknownROSArgsError as err:
            problem = _unknown_ros_args(err)
        except RCLError as err:
            problem = rcl_reason(err)
    if problem:
        print(f'{name}: cannot start: {problem}', file=sys.stderr)
        return 2
    try:
        parser(node_class, name).parse_args(own)
    except SystemExit as stop:         # --help (0) or an unknown option (2)
        return stop.code
    return None

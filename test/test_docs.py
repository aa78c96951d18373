"""The docs tell the truth: docs/parameters.md is the table's, the README's links
resolve, and every command of the README runs.

The README's commands are taken from its ``bash`` code blocks and from its
inline code that starts with one of the package's programs. The cheap ones run
for real, from a scratch directory that sees the repository's ``bags/`` and
``config/`` (the console scripts through their entry points, with this
checkout on the path); the ones that cannot run here (``ros2``, ``colcon``,
``dask``, ``scripts/demo``, ``scripts/test``, a simulation, a cluster, a node)
are checked for what they name: the executable, script, file, launch
argument, option and parameter (name and value) must exist.
"""
from __future__ import annotations

import concurrent.futures
import os
import pathlib
import re
import shlex
import subprocess
import sys

import pytest

from reckf_ros import parameters as P

from load_file import module_from_file

TOP = pathlib.Path(__file__).resolve().parents[1]
README = (TOP / 'README.md').read_text()
DOCS = sorted((TOP / 'docs').glob('*.md'))
TIMEOUT = 60.0                    # s for any one command (the whole test takes ~15 s)


def _param_table():
    return module_from_file('param_table', TOP / 'scripts' / 'param_table.py')


# -- the parameter table ---------------------------------------------------------------

def test_parameters_doc_is_the_table():
    assert (TOP / 'docs' / 'parameters.md').read_text() == _param_table().document(), \
        'regenerate: python scripts/param_table.py > docs/parameters.md'


def test_parameters_doc_lists_every_parameter_once():
    text = (TOP / 'docs' / 'parameters.md').read_text()
    for name in P.PARAMS:
        assert text.count(f'| `{name}` |') == 1, name


# -- the README's shape and links --------------------------------------------------------

def test_readme_is_short_and_points_into_docs():
    assert len(README.splitlines()) <= 250
    for page in ('equations', 'estimators', 'validation', 'simulator', 'benchmarks',
                 'parameters'):
        assert f'(docs/{page}.md)' in README, page
    # the spec: the distributed engine behind `estimate --scheduler` is named
    assert 'Dask distributed' in README


def _links(path: pathlib.Path):
    for target in re.findall(r'\]\(([^)\s]+)\)', path.read_text()):
        if not re.match(r'[a-z]+://', target):
            yield target


@pytest.mark.parametrize('path', [TOP / 'README.md', TOP / 'NOTES.md'] + DOCS,
                         ids=lambda p: p.name)
def test_relative_links_resolve(path):
    for target in _links(path):
        file, _, anchor = target.partition('#')
        dest = (path.parent / file) if file else path
        assert dest.exists(), f'{path.name}: broken link {target}'
        if anchor and dest.suffix == '.md':
            slugs = {re.sub(r'[^\w\- ]', '', h.strip().lower()).replace(' ', '-')
                     for h in re.findall(r'^#+ (.*)$', dest.read_text(), re.M)}
            assert anchor in slugs, f'{path.name}: no heading for #{anchor} in {dest.name}'


def test_validation_links_every_figure():
    text = (TOP / 'docs' / 'validation.md').read_text()
    for png in (TOP / 'docs').glob('*.png'):
        assert f'({png.name})' in text, png.name


# -- the README's commands ---------------------------------------------------------------

def _entry_points() -> dict:
    """console script name -> (module, function), from setup.py."""
    text = (TOP / 'setup.py').read_text()
    return {n: (m, f) for n, m, f in re.findall(r"'(\w+) = ([\w.]+):(\w+)'", text)}


CONSOLE = _entry_points()
PROGRAMS = set(CONSOLE) | {'ros2', 'colcon', 'dask'}


def _commands() -> list:
    """Every command of the README, as token lists (comments dropped)."""
    lines = []
    for block in re.findall(r'```bash\n(.*?)```', README, re.S):
        lines += block.splitlines()
    # inline code that is a command, not a synopsis (`evaluate BAG [--params FILE]`)
    for span in re.findall(r'`([^`\n]+)`', README):
        first = span.split()[0] if span.split() else ''
        words = len(span.split())
        if (first in PROGRAMS or first.startswith('scripts/')) \
                and words >= (4 if first == 'ros2' else 2) \
                and not re.search(r'\[|\.\.\.|…|\b[A-Z]{3,}\b', span):
            lines.append(span)
    commands, seen = [], set()
    for line in lines:
        tokens = shlex.split(line, comments=True)
        if tokens and tuple(tokens) not in seen:
            seen.add(tuple(tokens))
            commands.append((tokens, line))
    return commands


def _synopses() -> list:
    """The README's synopses (`evaluate BAG [--params FILE] ...`): program, options."""
    out = []
    for span in re.findall(r'`([^`\n]+)`', README):
        words = span.split()
        if words and words[0] in CONSOLE and '[' in span:
            out.append((words[0], re.findall(r'--[\w-]+', span)))
    return out


COMMANDS = _commands()


def _program_argv(name: str, args) -> list:
    module, func = CONSOLE[name]
    code = (f'import sys; from {module} import {func} as main; sys.argv[0] = {name!r}; '
            f'sys.exit(main())')
    return [sys.executable, '-c', code, *args]


def _env() -> dict:
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join([str(TOP)] + [p for p in [env.get('PYTHONPATH')] if p])
    return env


def _run(argv, cwd) -> subprocess.CompletedProcess:
    return subprocess.run(argv, cwd=cwd, env=_env(), capture_output=True, text=True,
                          timeout=TIMEOUT)


def _options(tokens) -> dict:
    """`--name value` / `--name=value` / flags of a command, as name -> [values]."""
    opts, i = {}, 1
    while i < len(tokens):
        tok = tokens[i]
        if tok.startswith('--'):
            name, eq, value = tok.partition('=')
            if not eq and i + 1 < len(tokens) and not tokens[i + 1].startswith('-'):
                value, i = tokens[i + 1], i + 1
            opts.setdefault(name, []).append(value)
        i += 1
    return opts


def _cheap(tokens) -> bool:
    """Runs here in a few seconds: evaluate and estimate on existing bags without plots
    or a cluster, simulate's lists. Not the nodes, play_bag (real time), a simulation."""
    name, opts = tokens[0], _options(tokens)
    positional = [t for t in tokens[1:] if not t.startswith('-')
                  and t not in sum(opts.values(), [])]
    if name == 'simulate':
        return set(opts) <= {'--list', '--list-effects'}
    if name in ('evaluate', 'estimate'):
        return ('--plots' not in opts and '--scheduler' not in opts
                and all((TOP / p).is_dir() for p in positional))
    return False


@pytest.fixture(scope='module')
def scratch(tmp_path_factory):
    d = tmp_path_factory.mktemp('readme')
    for name in ('bags', 'config'):
        (d / name).symlink_to(TOP / name)
    return d


@pytest.fixture(scope='module')
def helps(scratch) -> dict:
    """`--help` of every console script that is not a node, run for real."""
    names = [n for n in CONSOLE if not n.endswith('_node')]
    with concurrent.futures.ThreadPoolExecutor(len(names)) as pool:
        done = dict(zip(names, pool.map(lambda n: _run(_program_argv(n, ['--help']), scratch),
                                        names)))
    for name, proc in done.items():
        assert proc.returncode == 0, f'{name} --help: {proc.stderr[-2000:]}'
    return {name: proc.stdout for name, proc in done.items()}


@pytest.fixture(scope='module')
def ran(scratch) -> dict:
    """The cheap commands, run for real (two at a time): line -> CompletedProcess."""
    cheap = [(tokens, line) for tokens, line in COMMANDS if tokens[0] in CONSOLE
             and _cheap(tokens)]
    with concurrent.futures.ThreadPoolExecutor(2) as pool:
        procs = pool.map(lambda c: _run(_program_argv(c[0][0], c[0][1:]), scratch), cheap)
        return {line: proc for (_, line), proc in zip(cheap, procs)}


def test_the_readme_has_commands_to_check():
    names = {tokens[0] for tokens, _ in COMMANDS}
    assert {'scripts/demo', 'scripts/test', 'ros2', 'evaluate', 'estimate', 'simulate',
            'play_bag'} <= names, names


def test_the_cheap_commands_run(ran, scratch):
    assert len(ran) >= 4, list(ran)
    for line, proc in ran.items():
        assert proc.returncode == 0, f'{line}\n{proc.stdout[-1500:]}\n{proc.stderr[-1500:]}'
    estimates = list(scratch.glob('**/summary.json'))
    assert estimates, 'no estimate command wrote a summary'


def test_the_synopses_name_real_options(helps):
    for name, options in _synopses():
        for opt in options:
            assert re.search(rf'{re.escape(opt)}\b', helps[name]), f'{name} has no {opt}'


def _check_set(value):
    name, _, v = value.partition('=')
    P.coerce(name, v)            # KeyError: unknown; ValueError: refused


_LISTS = {}


def _simulate_lists(scratch):
    """`simulate --list` and `--list-effects` (run once)."""
    if not _LISTS:
        for opt in ('--list', '--list-effects'):
            _LISTS[opt] = _run(_program_argv('simulate', [opt]), scratch).stdout
    return _LISTS['--list'], _LISTS['--list-effects']


def _check_console(tokens, helps, scratch):
    name, opts = tokens[0], _options(tokens)
    for opt in opts:
        assert re.search(rf'{re.escape(opt)}\b', helps[name]), f'{name} has no {opt}'
    for value in opts.get('--set', []):
        _check_set(value)
    if name == 'simulate':
        listed, effects = _simulate_lists(scratch)
        for scenario in opts.get('--scenario', []):
            assert re.search(rf'^{scenario}\s', listed, re.M), f'no scenario {scenario}'
        for key in ('--effects', '--with', '--without'):
            for effect in sum((v.split(',') for v in opts.get(key, [])), []):
                assert re.search(rf'^\s*{effect}\s', effects, re.M) or effect in ('all', 'none'), \
                    f'no effect {effect}'
    if name == 'play_bag':
        for bag in [t for t in tokens[1:2] if not t.startswith('-')]:
            assert (TOP / bag / 'metadata.yaml').exists(), bag


def _check_ros2(tokens):
    verb = tokens[1]
    if verb == 'run':
        assert tokens[2] == 'reckf_ros' and tokens[3] in CONSOLE, tokens
        args = tokens[4:]
        assert not args or args[0] == '--ros-args', tokens
        for flag, value in zip(args, args[1:]):
            if flag == '--params-file':
                assert (TOP / value).exists(), value
            elif flag == '-p':
                name, _, v = value.partition(':=')
                P.coerce(name, v)
                assert tokens[3] in P.PARAMS[name].nodes, f'{name} is not on {tokens[3]}'
            elif flag == '-r':
                assert ':=' in value, value
    elif verb == 'launch':
        assert tokens[2] == 'reckf_ros', tokens
        launch = (TOP / 'launch' / tokens[3]).read_text()
        for arg in tokens[4:]:
            key, _, value = arg.partition(':=')
            assert f"DeclareLaunchArgument('{key}'" in launch, key
            if key == 'params_file':
                assert (TOP / value).exists(), value
    elif verb == 'param':
        assert tokens[2] == 'set', tokens
        node, name, value = tokens[3].lstrip('/'), tokens[4], tokens[5]
        assert node in P.PARAMS[name].nodes, f'{name} is not on {node}'
        return name, value
    elif verb == 'service':
        node, _, service = tokens[3].lstrip('/').partition('/')
        assert node in P.BOTH and service == 'reset', tokens
        assert "'~/reset'" in (TOP / 'reckf_ros' / 'nodes' / 'node_common.py').read_text()
    else:
        raise AssertionError(f'unknown ros2 verb in {tokens}')
    return None


def test_the_other_commands_name_what_exists(helps, scratch):
    checked = 0
    for tokens, line in COMMANDS:
        name = tokens[0]
        if name in CONSOLE and _cheap(tokens):
            continue                                    # run for real above
        checked += 1
        if name in CONSOLE:
            _check_console(tokens, helps, scratch)
        elif name == 'ros2':
            param = _check_ros2(tokens)
            if param:
                refused = 'refused' in line.partition('#')[2]
                try:
                    P.coerce(*param)
                    ok = True
                except ValueError:
                    ok = False
                assert ok != refused, f'{line}: accepted={ok}'
        elif name == 'colcon':
            assert tokens[1:] == ['build']
            assert (TOP / 'package.xml').exists()
            assert 'install_scripts=$base/lib/reckf_ros' in (TOP / 'setup.cfg').read_text()
        elif name == 'dask':
            assert "'distributed" in (TOP / 'setup.py').read_text()
            assert tokens[1] in ('scheduler', 'worker'), tokens
        elif name.startswith('scripts/'):
            script = TOP / name
            assert script.is_file() and os.access(script, os.X_OK), name
            if name == 'scripts/demo':
                demo = (TOP / 'scripts' / 'demo.py').read_text()
                for opt, values in _options(tokens).items():
                    assert f"'{opt}'" in demo, opt
                    for bag in values:
                        assert (TOP / bag / 'metadata.yaml').exists() \
                            or (TOP / 'bags' / bag / 'metadata.yaml').exists(), bag
            for arg in tokens[1:]:
                if arg.startswith('test/'):
                    assert (TOP / arg).exists(), arg
        else:
            raise AssertionError(f'a command the test does not know: {line}')
    assert checked >= 10

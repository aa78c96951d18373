"""launch/reckf.launch.py: its params-file check and its shutdown on a node's exit.

Neither ``launch`` nor ``launch_ros`` is installable here (no PyPI wheel of
ros-jazzy-launch or ros-jazzy-launch-ros), and neither is ``ros2 launch``. The
first tests import the launch file with fake ``launch``, ``launch_ros`` and
``ament_index_python`` modules in ``sys.modules`` that record what it builds,
and check that: the params-file check raises before any node is made (launch
reports an exception of an OpaqueFunction and exits non-zero), and every node
has an OnProcessExit handler that emits Shutdown with its name in the reason.

The ``test_real_launch_*`` tests run the file with the real launch and
launch_ros (ros2launch's LaunchService calls, without ros2cli) and are skipped
where those are not importable, as in CI. They passed once by hand with the
Jazzy branches' sources of ros2/launch and ros2/launch_ros on PYTHONPATH
(composition_interfaces, which only composable nodes use, stubbed); a run
with the ``ros2 launch`` command itself has not been possible here.
"""
import importlib.util
import os
import signal
import subprocess
import sys
import types
from pathlib import Path

import pytest

LAUNCH_FILE = Path(__file__).resolve().parents[1] / 'launch' / 'reckf.launch.py'


class Recorded:
    """A launch class that keeps what it was built with."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


def _class(name):
    return type(name, (Recorded,), {})


class LaunchConfiguration(Recorded):
    def perform(self, context):
        return context.launch_configurations[self.args[0]]


@pytest.fixture
def launch_file(monkeypatch, tmp_path):
    """The launch file's module, imported against the stand-ins; ``share`` is the
    package share directory they report."""
    share = tmp_path / 'share' / 'reckf_ros'
    fakes = {
        'ament_index_python': {},
        'ament_index_python.packages': {'get_package_share_directory': lambda pkg: str(share)},
        'launch': {'LaunchDescription': _class('LaunchDescription')},
        'launch.actions': {n: _class(n) for n in ('DeclareLaunchArgument', 'EmitEvent',
                                                  'OpaqueFunction', 'RegisterEventHandler')},
        'launch.event_handlers': {'OnProcessExit': _class('OnProcessExit')},
        'launch.events': {'Shutdown': _class('Shutdown')},
        'launch.substitutions': {'LaunchConfiguration': LaunchConfiguration},
        'launch_ros': {},
        'launch_ros.actions': {'Node': _class('Node')},
    }
    for name, attrs in fakes.items():
        module = types.ModuleType(name)
        module.__dict__.update(attrs)
        monkeypatch.setitem(sys.modules, name, module)
    spec = importlib.util.spec_from_file_location('reckf_launch', LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.share = share
    return module


def _context(**configs):
    values = {'params_file': '', 'joint_states': '', 'use_sim_time': 'false'}
    values.update(configs)
    return types.SimpleNamespace(launch_configurations=values)


def _opaque_actions(launch_file, context):
    """What the launch description's OpaqueFunction returns for ``context``."""
    [description] = launch_file.generate_launch_description().args
    [opaque] = [a for a in description if type(a).__name__ == 'OpaqueFunction']
    return opaque.kwargs['function'](context)


def _registration(actions, handler):
    """The RegisterEventHandler action of ``handler``."""
    [action] = [a for a in actions
                if type(a).__name__ == 'RegisterEventHandler' and a.args[0] is handler]
    return action


def test_missing_params_file_stops_the_launch_before_any_node(launch_file, tmp_path):
    """launch_ros would only warn and start the nodes on the package configs."""
    missing = tmp_path / 'no_such_vehicle.yaml'
    with pytest.raises(RuntimeError, match=str(missing)):
        _opaque_actions(launch_file, _context(params_file=str(missing)))


def test_existing_params_file_goes_to_both_nodes(launch_file, tmp_path):
    vehicle = tmp_path / 'vehicle.yaml'
    vehicle.write_text('mass_node:\n  ros__parameters: {}\n')
    actions = _opaque_actions(launch_file, _context(params_file=str(vehicle)))
    nodes = [a for a in actions if type(a).__name__ == 'Node']
    assert [n.kwargs['name'] for n in nodes] == ['mass_node', 'cg_node']
    for node in nodes:
        config = str(launch_file.share / 'config' / f"{node.kwargs['name']}.yaml")
        assert node.kwargs['parameters'][:2] == [config, str(vehicle)]


def test_each_node_exit_shuts_the_launch_down(launch_file):
    """One OnProcessExit handler per node, registered before the node's start; on
    the node's exit it emits Shutdown with the node's name and code in the reason
    (so cg_node does not run on after mass_node failed)."""
    actions = _opaque_actions(launch_file, _context())
    nodes = [a for a in actions if type(a).__name__ == 'Node']
    handlers = [a.args[0] for a in actions if type(a).__name__ == 'RegisterEventHandler']
    assert len(nodes) == 2 and len(handlers) == 2
    for node in nodes:
        name = node.kwargs['name']
        [handler] = [h for h in handlers if h.kwargs['target_action'] is node]
        assert type(handler).__name__ == 'OnProcessExit'
        assert actions.index(_registration(actions, handler)) < actions.index(node)
        event = types.SimpleNamespace(returncode=1, action=node)
        [emit] = handler.kwargs['on_exit'](event, _context())
        assert type(emit).__name__ == 'EmitEvent'
        shutdown = emit.kwargs['event']
        assert type(shutdown).__name__ == 'Shutdown'
        assert name in shutdown.kwargs['reason'] and 'code 1' in shutdown.kwargs['reason']


# ----------------------------------------------------- with launch installed
RUN_LAUNCH = '''
import sys
from launch import LaunchService
from launch.actions import IncludeLaunchDescription
from launch.launch_description_sources import AnyLaunchDescriptionSource
path, *args = sys.argv[1:]
service = LaunchService(argv=args, noninteractive=True)
service.include_launch_description(IncludeLaunchDescription(
    AnyLaunchDescriptionSource(path), launch_arguments=[tuple(a.split(':=', 1)) for a in args]))
sys.exit(service.run())
'''


def _real_launch(tmp_path, *args, timeout=30):
    """``ros2 launch reckf_ros reckf.launch.py ARGS`` without ros2cli (ros2launch's
    own LaunchService calls), against an ament prefix of this source tree."""
    pytest.importorskip('launch')
    pytest.importorskip('launch_ros')
    repo = LAUNCH_FILE.parents[1]
    prefix = tmp_path / 'prefix'
    (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages').mkdir(parents=True)
    (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / 'reckf_ros').touch()
    (prefix / 'share' / 'reckf_ros').mkdir()
    (prefix / 'share' / 'reckf_ros' / 'config').symlink_to(repo / 'config')
    (prefix / 'lib' / 'reckf_ros').mkdir(parents=True)
    for node in ('mass_node', 'cg_node'):
        script = prefix / 'lib' / 'reckf_ros' / node
        script.write_text(f'#!/bin/sh\nexec {sys.executable} -m reckf_ros.nodes.{node} "$@"\n')
        script.chmod(0o755)
    env = dict(os.environ, AMENT_PREFIX_PATH=str(prefix), PYTHONUNBUFFERED='1',
               PYTHONPATH=os.pathsep.join([str(repo), os.environ.get('PYTHONPATH', '')]))
    proc = subprocess.Popen([sys.executable, '-c', RUN_LAUNCH, str(LAUNCH_FILE), *args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env, start_new_session=True)
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)         # launch and the nodes it started
        out, _ = proc.communicate()
        pytest.fail(f'the launch ran on for {timeout} s:\n{out}')
    return proc.returncode, out


def test_real_launch_refuses_a_missing_params_file(tmp_path):
    """Skipped where launch and launch_ros are not installed (as here, in CI)."""
    missing = tmp_path / 'no_such_vehicle.yaml'
    rc, out = _real_launch(tmp_path, f'params_file:={missing}')
    assert rc != 0 and str(missing) in out, out
    assert 'process started' not in out, out


def test_real_launch_ends_when_mass_node_dies_at_start(tmp_path):
    """mass_node refuses its start parameters: cg_node is stopped, the launch ends."""
    bad = tmp_path / 'bad.yaml'
    bad.write_text('mass_node:\n  ros__parameters:\n    wheel_radius: -0.31\n')
    _rc, out = _real_launch(tmp_path, f'params_file:={bad}')
    assert 'process has died' in out and 'exit code 1' in out, out     # (launch does not
    assert "sending signal 'SIGINT' to process[cg_node" in out, out     # print the reason)

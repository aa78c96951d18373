"""launch/reckf.launch.py loaded with stand-ins for ``launch`` and ``launch_ros``.

Neither ``launch`` nor ``launch_ros`` is installable here (no PyPI wheel of
ros-jazzy-launch or ros-jazzy-launch-ros), so a real ``ros2 launch`` run was
not possible: these tests import the launch file with fake ``launch``,
``launch_ros`` and ``ament_index_python`` modules in ``sys.modules`` that record
what it builds, and check what it builds: the params-file check raises before
any node is made (launch reports an exception of an OpaqueFunction and exits
non-zero), and every node has an OnProcessExit handler that emits Shutdown with
its name in the reason. What launch then does with them is launch's own code,
not run here.
"""
import importlib.util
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

"""colcon build into a temporary workspace; the installed mass_node runs and stops cleanly.

What a ROS user does (``colcon build`` + ``ros2 run reckf_ros mass_node --ros-args
--params-file .../config/mass_node.yaml``), minus the ``ros2`` CLI: the
installed executable is started directly with the environment the
workspace's setup script would give it (PYTHONPATH, AMENT_PREFIX_PATH).
"""
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import reap, sigint_as_from_a_terminal

pytestmark = [pytest.mark.slow, pytest.mark.ros]

REPO = Path(__file__).resolve().parents[1]
EXECUTABLES = ('mass_node', 'cg_node', 'play_bag', 'simulate', 'evaluate', 'estimate')


def colcon_command():
    beside = Path(sys.executable).parent / 'colcon'
    if beside.exists():
        return [str(beside)]
    found = shutil.which('colcon')
    if found:
        return [found]
    pytest.skip('colcon is not installed (pip install colcon-core colcon-ros)')


@pytest.fixture(scope='module')
def workspace(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('colcon')
    cmd = colcon_command() + [
        '--log-base', str(tmp / 'log'), 'build',
        '--base-paths', str(REPO),
        '--build-base', str(tmp / 'build'), '--install-base', str(tmp / 'install')]
    env = dict(os.environ, COLCON_HOME=str(tmp / 'colcon_home'))
    proc = subprocess.run(cmd, cwd=tmp, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return tmp / 'install'


def test_install_layout(workspace):
    prefix = workspace / 'reckf_ros'
    for name in EXECUTABLES:
        exe = prefix / 'lib' / 'reckf_ros' / name
        assert exe.is_file(), exe
        assert os.access(exe, os.X_OK), exe
    index = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / 'reckf_ros'
    assert index.is_file()
    assert (prefix / 'share' / 'reckf_ros' / 'package.xml').is_file()
    configs = sorted(p.name for p in (prefix / 'share' / 'reckf_ros' / 'config').glob('*.yaml'))
    assert configs == ['cg_node.yaml', 'mass_node.yaml']
    assert (prefix / 'share' / 'reckf_ros' / 'launch' / 'reckf.launch.py').is_file()
    for name in ('acceleration', 'deceleration'):
        if (REPO / 'bags' / name / 'metadata.yaml').exists():
            assert (prefix / 'share' / 'reckf_ros' / 'bags' / name / 'metadata.yaml').is_file()


def installed_env(install: Path) -> dict:
    """What ``source install/setup.sh`` adds for this package."""
    prefix = install / 'reckf_ros'
    site = next((prefix / 'lib').glob('python3*/site-packages'))
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    env['PYTHONPATH'] = os.pathsep.join(filter(None, [str(site), env.get('PYTHONPATH')]))
    env['AMENT_PREFIX_PATH'] = os.pathsep.join(
        filter(None, [str(prefix), env.get('AMENT_PREFIX_PATH')]))
    return env


def test_installed_package_is_the_one_imported(workspace):
    env = installed_env(workspace)
    out = subprocess.run([sys.executable, '-c', 'import reckf_ros; print(reckf_ros.__file__)'],
                         env=env, cwd=workspace, capture_output=True, text=True, timeout=60)
    assert str(workspace) in out.stdout, out.stdout + out.stderr


def test_installed_mass_node_runs_with_installed_config_and_stops_on_sigint(workspace, ros):
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.node import Node
    from rclpy.qos import QoSProfile
    from std_msgs.msg import Float64

    prefix = workspace / 'reckf_ros'
    config = prefix / 'share' / 'reckf_ros' / 'config' / 'mass_node.yaml'
    cmd = [str(prefix / 'lib' / 'reckf_ros' / 'mass_node'), '--ros-args', '--params-file',
           str(config)]
    listener = ros.node(Node, 'colcon_listener')
    seen = []
    listener.create_subscription(
        DiagnosticArray, '/diagnostics',
        lambda m: seen.extend(s.name for s in m.status if s.name.startswith('mass_node')),
        QoSProfile(depth=10))
    listener.create_subscription(Float64, 'mass', lambda m: seen.append('mass'),
                                 QoSProfile(depth=10))
    proc = subprocess.Popen(cmd, env=installed_env(workspace), cwd=workspace,
                            stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True,
                            preexec_fn=sigint_as_from_a_terminal)
    try:
        up = ros.spin_until(lambda: bool(seen) or proc.poll() is not None, timeout=30.0)
        alive = proc.poll() is None
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=15.0)
    finally:
        reap(proc)
    out = proc.stdout.read()
    assert up and alive and seen, out
    assert rc == 0, out


def test_launch_file_is_valid_python_with_a_launch_description():
    """ros2 launch is not installable here: check what can be checked without it."""
    import ast
    tree = ast.parse((REPO / 'launch' / 'reckf.launch.py').read_text())
    functions = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert 'generate_launch_description' in functions
    text = (REPO / 'launch' / 'reckf.launch.py').read_text()
    for name in ('mass_node', 'cg_node'):
        assert name in text

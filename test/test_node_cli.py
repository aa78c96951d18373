"""The nodes' command line as ROS users meet it, run for real in a subprocess.

Both ways a node is started: the installed console script (what ``ros2 run``
executes) and ``python -m reckf_ros.nodes.<node>``. The arguments of the
running cases are the shapes ``ros2 run`` and launch_ros pass: launch_ros
appends ``--ros-args -r __node:=NAME --params-file FILE ... -r FROM:=TO``.
The process inherits the test run's ROS_DOMAIN_ID and
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (conftest).
"""
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from conftest import reap, sigint_as_from_a_terminal

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[1]
NODES = ('mass_node', 'cg_node')


def _argv(how: str, node: str) -> list:
    if how == 'module':
        return [sys.executable, '-m', f'reckf_ros.nodes.{node}']
    script = Path(sys.executable).parent / node
    if not script.exists():
        pytest.skip(f'no installed console script {script}')
    return [str(script)]


def _run(argv, timeout=30):
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    return subprocess.run(argv, capture_output=True, text=True, env=env, timeout=timeout,
                          cwd=REPO)


@pytest.mark.parametrize('how', ['script', 'module'])
@pytest.mark.parametrize('node', NODES)
def test_help_is_plain_text(how, node):
    """No reST markup in ``--help`` (the docstrings keep it for the API docs)."""
    proc = _run(_argv(how, node) + ['--help'])
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert '`' not in out, [line for line in out.splitlines() if '`' in line]
    assert not re.search(r':[a-z]+:', out.replace('NAME:=', '').replace('FROM:=', '')), out
    assert out.startswith('usage: ros2 run reckf_ros ' + node)
    assert f'{node}: online' in out and '-p NAME:=VALUE' in out


@pytest.mark.parametrize('args, words', [
    (['--bogus-flag'], ['unrecognized arguments: --bogus-flag', '--ros-args']),
    (['--bogus-flag', '--ros-args', '-p', 'initial_mass:=900.0'], ['--bogus-flag']),
    (['--ros-args', '-p', 'initial_mass:=900.0', '--', '--bogus-flag'], ['--bogus-flag']),
    (['--ros-args', '--bogus-flag'], ['unknown ROS argument: --bogus-flag']),
])
@pytest.mark.parametrize('how', ['script', 'module'])
def test_unknown_option_one_line_on_stderr_exit_2(how, args, words):
    """An option the node does not know, outside or inside ``--ros-args``, is refused
    at once: argparse's exit 2 with one line on stderr, no traceback (before, the
    first ran on ignoring it, the last died in a traceback)."""
    proc = _run(_argv(how, 'mass_node') + args, timeout=20)
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    assert proc.stdout == ''
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('mass_node: '), proc.stderr
    for word in words:
        assert word in lines[0]


def _start_and_stop(argv, expect: str, timeout=30.0, again=None):
    """Run ``argv`` until its output shows ``expect``, then Ctrl-C (with ``again``:
    0.5 s later, the node spinning by then, and once more ``again`` s after the
    first); (rc, output)."""
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env, cwd=REPO, preexec_fn=sigint_as_from_a_terminal)
    lines = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True)
    reader.start()
    deadline = time.monotonic() + timeout
    try:
        while (not any(expect in line for line in lines) and proc.poll() is None
               and time.monotonic() < deadline):
            time.sleep(0.05)
        if again is not None:
            time.sleep(0.5)       # the log line comes before the executor is made
        up = proc.poll() is None
        proc.send_signal(signal.SIGINT)
        if again is not None:
            time.sleep(again)
            proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=15.0)
    finally:
        reap(proc)
    reader.join(timeout=5.0)
    out = ''.join(lines)
    assert up and expect in out, out
    return rc, out


@pytest.mark.parametrize('how', ['script', 'module'])
def test_ros_arguments_still_reach_ros(how, tmp_path):
    """``ros2 run``'s shape: every ROS argument between ``--ros-args`` and the end
    is ROS's, and the node runs with them (the name, the override, the file)."""
    params = tmp_path / 'f.yaml'
    params.write_text("/**:\n  ros__parameters:\n    wheel_joints: [fl, fr, rl, rr]\n")
    rc, out = _start_and_stop(
        _argv(how, 'mass_node') + ['--ros-args', '-p', 'initial_mass:=900.0', '-r', 'imu:=/x',
                                   '--params-file', str(params), '-r', '__node:=renamed'],
        expect="starting from 900.0 kg; joints ['fl', 'fr', 'rl', 'rr']")
    assert rc == 0 and '[renamed]' in out, out


@pytest.mark.parametrize('node', NODES)
def test_launch_ros_command_line_runs(node, tmp_path):
    """What launch_ros runs for reckf.launch.py's Node actions: the package config,
    the user's file and a generated one, the name and the remappings."""
    extra = tmp_path / 'vehicle.yaml'
    extra.write_text(f'{node}:\n  ros__parameters:\n    wheel_radius: 0.3\n')
    generated = tmp_path / 'launch_params_x'
    generated.write_text('/**:\n  ros__parameters:\n    use_sim_time: false\n')
    rc, out = _start_and_stop(
        _argv('module', node) + ['--ros-args', '-r', f'__node:={node}', '--params-file',
                                 str(REPO / 'config' / f'{node}.yaml'), '--params-file',
                                 str(extra), '--params-file', str(generated),
                                 '-r', 'wheel_torque:=/joint_states',
                                 '-r', 'wheel_speed:=/joint_states'],
        expect='joints [')
    assert rc == 0 and f'[{node}]' in out, out


@pytest.mark.parametrize('executor', ['events', 'single_threaded'])
@pytest.mark.parametrize('node', NODES)
@pytest.mark.parametrize('again', [0.002, 0.005, 0.02])
def test_ctrl_c_from_ros2_launch_twice_exits_0(node, again, executor):
    """Ctrl-C in a terminal running ``ros2 launch`` reaches each node twice: the
    terminal's SIGINT to the process group, then launch's own a few ms later.
    The second must not break the clean-up (before: a KeyboardInterrupt in
    destroy_node, exit -2, seen in a launch run)."""
    rc, out = _start_and_stop(_argv('module', node) + ['--ros-args', '-p', f'executor:={executor}'],
                              expect='joints [', again=again)
    assert rc == 0 and 'Traceback' not in out, out


def test_ctrl_c_while_the_executor_is_made_ends_quietly(monkeypatch):
    """A Ctrl-C between the node's first log line and its executor (seen in CI:
    the KeyboardInterrupt raised inside the EventsExecutor's import, a traceback
    and exit -2) ends the node with 0 and its entities destroyed."""
    from reckf_ros.nodes import mass_node, node_common

    def interrupted(*_args):
        raise KeyboardInterrupt
    monkeypatch.setattr(node_common, 'make_executor', interrupted)
    destroyed = []
    original = mass_node.MassNode.destroy_node
    monkeypatch.setattr(mass_node.MassNode, 'destroy_node',
                        lambda self: destroyed.append(1) or original(self))
    assert mass_node.main(['mass_node']) == 0
    assert destroyed == [1]

"""play_bag as a process, feeding in-process nodes over real DDS; /clock; SIGINT."""
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import overrides, protocol_params

pytestmark = [pytest.mark.ros, pytest.mark.slow]

REPO = Path(__file__).resolve().parents[1]


def start_play_bag(*args):
    cmd = [sys.executable, '-m', 'reckf_ros.play_bag', *map(str, args)]
    return subprocess.Popen(cmd, cwd=REPO, env=dict(os.environ, PYTHONUNBUFFERED='1'),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def stop(proc, timeout=10.0):
    """SIGINT, wait (bounded), then kill: the process is gone afterwards."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=5)
    out = proc.stdout.read() if proc.stdout else ''
    return proc.returncode, out


def listen(ros, topics):
    from rclpy.node import Node
    from rclpy.qos import QoSProfile
    node = ros.node(Node, 'listener')
    got = {t: [] for t in topics}
    for topic, msg_type in topics.items():
        node.create_subscription(msg_type, topic, got[topic].append, QoSProfile(depth=1000))
    return node, got


def test_play_bag_feeds_mass_node_with_clock(ros, bag):
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64

    from reckf_ros.mass_node import MassNode
    path, messages = bag('deceleration')
    node = ros.node(MassNode, parameter_overrides=overrides(protocol_params(path, 'mass_node')))
    _listener, got = listen(ros, {'mass': Float64, '/clock': Clock})
    ros.wait(lambda: node.mass_pub.get_subscription_count() >= 1, 10.0, 'listener matched')
    n_imu = sum(1 for m in messages if m.topic == 'imu')
    duration = messages[-1].t - messages[0].t
    rate = 4.0
    proc = start_play_bag(path, '--rate', rate, '--clock', '--expect', '/imu=1', '--wait', 15)
    try:
        finished = ros.spin_until(lambda: proc.poll() is not None, timeout=duration / rate + 30)
        ros.spin_until(lambda: len(got['mass']) >= n_imu, timeout=2.0)   # the last few
    finally:
        rc, out = stop(proc)
    assert finished, out
    assert rc == 0, out
    # best effort on one machine: (nearly) every IMU message arrived, each gave one mass
    assert node.received['imu'] >= 0.98 * n_imu
    assert len(got['mass']) == node.received['imu']
    assert abs(got['mass'][-1].data - 1270.0) <= 0.02 * 1270.0
    clock = [c.clock.sec + c.clock.nanosec * 1e-9 for c in got['/clock']]
    assert len(clock) > 10
    assert messages[0].t - 1e-6 <= min(clock) and max(clock) <= messages[-1].t + 1e-6
    assert clock == sorted(clock)


def test_play_bag_loop_stops_cleanly_on_sigint(ros, bag):
    from sensor_msgs.msg import Imu
    path, _messages = bag('deceleration')
    _listener, got = listen(ros, {'imu': Imu})
    proc = start_play_bag(path, '--loop', '--rate', 2.0, '--wait', 0.5)   # plain wait
    try:
        assert ros.spin_until(lambda: len(got['imu']) >= 20, timeout=30.0), 'no imu played'
    finally:
        rc, out = stop(proc)
    assert rc == 0, out


def test_play_bag_options_checked(tmp_path, bag):
    path, _messages = bag('deceleration')
    proc = start_play_bag(path, '--expect', 'imu')
    rc, out = proc.wait(timeout=30), proc.stdout.read()
    assert rc == 2 and 'TOPIC=N' in out


def test_play_bag_refuses_missing_bag(tmp_path):
    proc = start_play_bag(tmp_path / 'nothing')
    rc, out = proc.wait(timeout=30), proc.stdout.read()
    assert rc == 2 and 'metadata.yaml' in out


def test_demo_runs_and_stops_what_it_started(bag):
    """scripts/demo.py end to end (faster than real time), exit code 0, a results line."""
    bag('deceleration')
    proc = subprocess.Popen([sys.executable, str(REPO / 'scripts' / 'demo.py'),
                             '--bag', 'deceleration', '--rate', '4'],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        out, _ = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=5)
    assert proc.returncode == 0, out
    assert 'RMSE' in out and 'deceleration' in out, out
    assert "'mass_node': 0" in out and "'cg_node': 0" in out and "'play_bag': 0" in out, out

"""play_bag as a process, feeding in-process nodes over real DDS; /clock; SIGINT."""
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import overrides, protocol_params, sigint_as_from_a_terminal

pytestmark = [pytest.mark.ros, pytest.mark.slow]

REPO = Path(__file__).resolve().parents[1]


def start_play_bag(*args):
    cmd = [sys.executable, '-m', 'reckf_ros.offline.play_bag', *map(str, args)]
    return subprocess.Popen(cmd, cwd=REPO, env=dict(os.environ, PYTHONUNBUFFERED='1'),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            preexec_fn=sigint_as_from_a_terminal)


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

    from reckf_ros.nodes.mass_node import MassNode
    path, messages = bag('deceleration')
    node = ros.node(MassNode, parameter_overrides=overrides(protocol_params(path, 'mass_node')))
    _listener, got = listen(ros, {'mass': Float64, '/clock': Clock})
    ros.wait(lambda: node.mass_pub.get_subscription_count() >= 1, 10.0, 'listener matched')
    n_imu = sum(1 for m in messages if m.topic == 'imu')
    duration = messages[-1].t - messages[0].t
    rate = 2.0      # best-effort IMU at 200 Hz: at 4x, two busy loops beside it dropped 3 %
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


def test_play_bag_loses_nothing_at_the_start(ros, bag):
    """Nodes first, then play_bag with no --expect (as a new user does): both nodes
    get every IMU message from the first on, a reliable listener every message."""
    from sensor_msgs.msg import Imu

    from reckf_ros.nodes.cg_node import CGNode
    from reckf_ros.nodes.mass_node import MassNode
    path, messages = bag('deceleration')
    mass = ros.node(MassNode, parameter_overrides=overrides(protocol_params(path, 'mass_node')))
    cg = ros.node(CGNode, parameter_overrides=overrides(protocol_params(path, 'cg_node')))
    _listener, got = listen(ros, {'imu': Imu})
    imu = [m for m in messages if m.topic == 'imu']
    proc = start_play_bag(path)                       # the default wait, nothing told
    try:
        finished = ros.spin_until(lambda: proc.poll() is not None, timeout=90.0)
        ros.spin_until(lambda: len(got['imu']) >= len(imu), timeout=2.0)
    finally:
        rc, out = stop(proc)
    assert finished and rc == 0, out
    assert 'subscribers matched' in out and '/imu' in out, out
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in got['imu']]
    assert stamps == [m.t_ns for m in imu], out                 # every one, the first included
    assert mass.received['imu'] == len(imu), out
    assert cg.received['imu'] == len(imu), out


#: a node of its own process: subscribes to TOPIC (TYPE, reliable), counts, and on
#: SIGINT prints ``received N`` (with ``--first``: and the first message's stamp)
COUNTER = """
import importlib, sys
import rclpy
from rclpy.signals import SignalHandlerOptions
from rclpy.qos import QoSProfile, ReliabilityPolicy
name, topic, module, cls = sys.argv[1:5]
rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
node = rclpy.create_node(name)
got = []
node.create_subscription(getattr(importlib.import_module(module), cls), topic, got.append,
                         QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE))
print('up', flush=True)
try:
    while True:                  # bounded waits: SIGINT lands between two of them
        rclpy.spin_once(node, timeout_sec=0.1)
except KeyboardInterrupt:
    pass
stamp = got[0].header.stamp if got and hasattr(got[0], 'header') else None
print('received', len(got), stamp.sec * 10**9 + stamp.nanosec if stamp else '', flush=True)
"""


def start_counter(name, topic, msg_class):
    module, cls = msg_class.__module__.rsplit('.', 1)[0], msg_class.__name__
    return subprocess.Popen([sys.executable, '-c', COUNTER, name, topic, module, cls],
                            cwd=REPO, env=dict(os.environ, PYTHONUNBUFFERED='1'),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            preexec_fn=sigint_as_from_a_terminal)


def test_play_bag_waits_for_a_subscriber_of_the_inputs_not_for_any_node(ros, bag):
    """Issue 17 item 6: an unrelated node is already in the graph (as the ros2 daemon
    is); play_bag starts with no --expect, and the IMU's subscriber, a process of its
    own, only 2.5 s later. It still gets every IMU message of the bag."""
    import time

    from rclpy.node import Node
    from sensor_msgs.msg import Imu
    from std_msgs.msg import String
    path, messages = bag('acceleration')
    imu = [m for m in messages if m.topic == 'imu']
    watcher = ros.node(Node, 'watcher')
    procs = [start_counter('chatter_listener', '/chatter', String)]
    try:
        ros.wait(lambda: watcher.count_subscribers('/chatter') >= 1, 30.0, 'the unrelated node')
        player = start_play_bag(path)
        procs.append(player)
        time.sleep(2.5)           # the subscriber comes late, on purpose (not a DDS wait)
        counter = start_counter('imu_counter', '/imu', Imu)
        procs.append(counter)
        finished = ros.spin_until(lambda: player.poll() is not None, timeout=90.0)
        rc, out = stop(player)
        ros.spin_until(lambda: False, 0.5)                 # the last acks in flight
        _rc, counted = stop(counter)
    finally:
        for proc in procs:
            stop(proc)
    assert finished and rc == 0, out
    received = [line.split() for line in counted.splitlines() if line.startswith('received')]
    assert received, counted
    assert received[-1][1:] == [str(len(imu)), str(imu[0].t_ns)], (counted, out)
    assert 'waiting' in out and '/imu' in out, out


def test_play_bag_names_the_topics_whose_subscribers_never_match(ros, bag):
    """A subscriber in the graph that cannot match (it wants TRANSIENT_LOCAL): the
    wait ends at its bound and says which topic it waited for."""
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from sensor_msgs.msg import Imu

    from reckf_ros.offline.play_bag import Player
    path, _messages = bag('deceleration')
    other = ros.node(Node, 'latched_listener')
    other.create_subscription(Imu, '/imu', lambda m: None,
                              QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    player = Player(ros.node(Node, 'player'), path)
    said = []
    assert not player.wait_for_subscribers(1.5, log=said.append)
    assert any('waiting' in s and '/imu' in s for s in said), said
    assert any('not matched within 1.5 s: /imu (0 of 1)' in s for s in said), said


def test_play_bag_publishers_are_reliable_with_seconds_of_history(ros, bag):
    from rclpy.node import Node
    from rclpy.qos import HistoryPolicy, ReliabilityPolicy

    from reckf_ros.offline import play_bag
    path, _messages = bag('deceleration')
    player = play_bag.Player(ros.node(Node, 'player'), path, rate=4.0)
    for topic, pub in player.publishers.items():
        assert pub.qos_profile.reliability == ReliabilityPolicy.RELIABLE, topic
        assert pub.qos_profile.history == HistoryPolicy.KEEP_LAST, topic
    # the IMU at 100 Hz, played 4x: 5 s of it
    assert player.publishers['/imu'].qos_profile.depth >= 100 * 4 * play_bag.HISTORY_S


def test_a_context_shut_down_under_play_is_a_shutdown_not_a_crash(bag):
    """What rclpy's own SIGINT handler does from its thread: the context goes invalid
    while the player publishes. play() returns quietly instead of raising RCLError."""
    import argparse

    import rclpy
    from rclpy.context import Context

    from reckf_ros.offline import play_bag
    path, _messages = bag('deceleration')
    ctx = Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node('player', context=ctx)
    try:
        player = play_bag.Player(node, path, rate=1000.0)
        rclpy.shutdown(context=ctx)
        opts = argparse.Namespace(expect={'/imu': 0}, wait=0.0, delay=0.0, loop=True)
        play_bag.play(node, player, opts)
        assert player.published == 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


@pytest.mark.parametrize('rate', [2.0, 50.0], ids=['timed', 'flat_out'])
def test_play_bag_loop_stops_cleanly_on_sigint(ros, bag, rate):
    """Ctrl-C while looping exits 0 with no traceback, whether the player mostly
    sleeps (rate 2) or mostly publishes (rate 50: the SIGINT lands in publish)."""
    from sensor_msgs.msg import Imu
    path, _messages = bag('deceleration')
    _listener, got = listen(ros, {'imu': Imu})
    proc = start_play_bag(path, '--loop', '--rate', rate)
    try:
        assert ros.spin_until(lambda: len(got['imu']) >= 20, timeout=60.0), 'no imu played'
    finally:
        rc, out = stop(proc)
    assert rc == 0, out
    assert 'Traceback' not in out and 'RCLError' not in out, out


def test_play_bag_stops_cleanly_on_sigint_while_waiting(bag):
    path, _messages = bag('deceleration')
    proc = start_play_bag(path, '--expect', '/imu=3', '--wait', '60')
    try:
        for line in proc.stdout:                   # bounded: the process logs at start
            if 'playing' in line:
                break
    finally:
        rc, out = stop(proc)
    assert rc == 0, out
    assert 'Traceback' not in out, out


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


class _FakePublisher:
    def __init__(self, acked=True, matched=0):
        self.acked, self.timeouts, self.matched = acked, [], matched

    def wait_for_all_acked(self, timeout):
        self.timeouts.append(timeout.nanoseconds)
        return self.acked

    def get_subscription_count(self):
        return self.matched


class _EmptyGraphNode:
    """A node that sees no other node and no subscription (nothing discovered yet)."""
    others = ()
    subscribers: dict = {}

    def count_subscribers(self, topic):
        return self.subscribers.get(topic, 0)

    def get_name(self):
        return 'play_bag'

    def get_namespace(self):
        return '/'

    def get_node_names_and_namespaces(self):
        return [('play_bag', '/'), *self.others]

    def get_publisher_names_and_types_by_node(self, name, namespace):
        return [('/rosout', ['rcl_interfaces/msg/Log'])]


class _GraphNode(_EmptyGraphNode):
    """The ros2 daemon and a node of another topic in the graph, and a listener of
    the ground truth: none of them subscribes to an input of the bag."""
    others = (('_ros2cli_daemon_0_1', '/'), ('chatter_listener', '/'), ('truth_plot', '/'))

    def __init__(self):
        self.subscribers = {'/ground_truth/mass': 1}


def _player(publishers, node=None):
    from reckf_ros.offline import play_bag
    player = play_bag.Player.__new__(play_bag.Player)
    player.node, player.publishers = node, publishers
    return player


def test_play_bag_end_waits_for_every_reliable_ack():
    """The end of playback waits for the subscribers' acks on every topic before the
    publishers go (a deleted publisher takes its unacknowledged messages with it), and
    names the topics whose acks did not come."""
    pubs = {'/imu': _FakePublisher(), '/velocity': _FakePublisher(acked=False)}
    assert _player(pubs).wait_for_acks(timeout=2.0) == ['/velocity']
    assert all(p.timeouts and 0 < p.timeouts[0] <= 2e9 for p in pubs.values())


def test_play_bag_plays_to_an_empty_graph_only_at_the_bound_of_the_wait():
    """No subscriber in the graph (the nodes not yet discovered, which on a loaded
    machine takes seconds): the wait runs to its bound and says which inputs had no
    subscriber. (It used to believe an empty graph after 3 s: issue 17 item 6.)"""
    import time
    player = _player({'/imu': _FakePublisher(), '/velocity': _FakePublisher()},
                     node=_EmptyGraphNode())
    said = []
    start = time.monotonic()
    assert not player.wait_for_subscribers(0.6, settle=0.05, log=said.append)
    assert 0.6 <= time.monotonic() - start < 5.0
    assert said[0].startswith('waiting (at most 0.6 s) for a subscriber of the bag\'s inputs '
                              '/imu, /velocity'), said
    assert said[-1] == 'no subscriber within 0.6 s on /imu, /velocity; playing anyway', said


def test_play_bag_waits_for_an_input_subscriber_not_for_other_nodes():
    """Visible nodes, subscriptions to other topics and a matched listener of the
    ground truth do not end the wait; a matched subscriber of an input does, after
    the settle time."""
    import time
    pubs = {'/imu': _FakePublisher(), '/wheel_speed': _FakePublisher(),
            '/ground_truth/mass': _FakePublisher(matched=1)}
    node = _GraphNode()
    player = _player(pubs, node=node)
    said = []
    assert not player.wait_for_subscribers(0.5, settle=0.05, log=said.append)
    assert said[-1] == 'no subscriber within 0.5 s on /imu, /wheel_speed; playing anyway', said
    node.subscribers['/imu'] = 1                     # seen in the graph, not matched yet
    said = []
    assert not player.wait_for_subscribers(0.3, settle=0.05, log=said.append)
    assert said[-1] == ('not matched within 0.3 s: /imu (0 of 1); no subscriber within 0.3 s '
                        'on /wheel_speed; playing anyway'), said
    pubs['/imu'].matched = 1
    start = time.monotonic()
    assert player.wait_for_subscribers(5.0, settle=0.2)
    assert 0.2 <= time.monotonic() - start < 2.0


def test_play_bag_input_topics_leave_out_truth_outputs_and_ros():
    from reckf_ros.offline.play_bag import input_topics
    topics = ['/imu', '/wheel_torque', '/wheel_speed', '/velocity', '/mass', '/joint_states',
              '/car1/imu', '/ground_truth/mass', '/ground_truth/front_axle_distance',
              '/car1/ground_truth/cg_height', '/truth/mass', '/mass/stddev',
              '/cg/front_axle_distance', '/cg/height/stddev', '/diagnostics', '/rosout',
              '/parameter_events', '/clock']
    assert input_topics(topics) == ['/car1/imu', '/imu', '/joint_states', '/mass',
                                    '/velocity', '/wheel_speed', '/wheel_torque']

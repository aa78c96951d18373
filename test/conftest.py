"""Shared fixtures for the node tests: real rclpy, real DDS, no launch.

At import time (before any ``rclpy.init``) every test run gets its own random
``ROS_DOMAIN_ID`` (0-232) and ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, set
in ``os.environ`` so that node processes started by a test inherit them and
runs on one machine do not hear each other. Under pytest-xdist every worker
has its own (:func:`_domain_id`): the tests use global topic names (``imu``,
``/clock``, ``/diagnostics``), which two workers in one domain would share.

``ros``: a private :class:`rclpy.context.Context` with one
``SingleThreadedExecutor``; nodes made through it are destroyed and the
context shut down in ``finally``. Spinning is always bounded: ``wait`` spins
until a condition holds or a deadline passes, never for a fixed time.
"""
from __future__ import annotations

import hashlib
import os
import random
import time
from pathlib import Path
from typing import NamedTuple


def _domain_id() -> int:
    """A random domain; under pytest-xdist worker gw<k> of a run takes the k-th
    after one drawn from the run's id, so no two workers of a run share one."""
    worker = os.environ.get('PYTEST_XDIST_WORKER', '')
    run = os.environ.get('PYTEST_XDIST_TESTRUNUID')
    if worker.startswith('gw') and run:
        return (int(hashlib.sha256(run.encode()).hexdigest(), 16) + int(worker[2:])) % 233
    return random.SystemRandom().randint(0, 232)


os.environ['ROS_DOMAIN_ID'] = str(_domain_id())
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_STATIC_PEERS', None)

import pytest  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
BAGS = REPO / 'bags'


@pytest.hookimpl(tryfirst=True)           # before -m selects and xdist groups
def pytest_collection_modifyitems(items):
    """The tiers: a test on a simulated bag is ``sim``; ``ros`` and ``sim``
    tests are ``slow`` (``scripts/test --fast`` is ``-m 'not slow'``).

    The groups of ``--dist loadgroup`` (scripts/test): a module's tests run on
    one worker (its module fixtures made once), and the users of the drive bag
    together (it is made once, and no worker sits waiting on another's lock),
    and first: making it and the tests on it are the longest chain of the run.
    """
    items.sort(key=lambda item: 'drive_bag' not in item.fixturenames)     # stable
    for item in items:
        if 'sim_bag' in item.fixturenames:
            item.add_marker(pytest.mark.sim)
        if item.get_closest_marker('ros') or item.get_closest_marker('sim'):
            item.add_marker(pytest.mark.slow)
        group = 'drive_bag' if 'drive_bag' in item.fixturenames else item.nodeid.split('::')[0]
        item.add_marker(pytest.mark.xdist_group(group))


def sigint_as_from_a_terminal() -> None:
    """``preexec_fn`` of a child process a test stops with SIGINT: the signal's
    default action back. A test session run as a background job of a script
    (``cmd &``) has SIGINT ignored, the child would inherit that, and Python
    installs no KeyboardInterrupt handler for an ignored SIGINT."""
    import signal
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def reap(proc) -> None:
    """A child process a test is done with: killed if it still runs, waited for."""
    if proc.poll() is None:
        proc.kill()
        proc.wait(timeout=5.0)


BAG_WAIT = float(os.environ.get('RECKF_BAG_WAIT', '300'))   # s, for bags still being made


class RosHarness:
    """Nodes in one private context, one executor, bounded spinning."""

    def __init__(self):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        self.context = Context()
        rclpy.init(context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes = []

    def node(self, node_class, *args, **kwargs):
        """Build a node in the private context and add it to the executor."""
        node = node_class(*args, context=self.context, **kwargs)
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def spin_until(self, predicate, timeout: float = 5.0) -> bool:
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.01)
        return True

    def wait(self, predicate, timeout: float = 5.0, what: str = 'a condition'):
        assert self.spin_until(predicate, timeout), f'timed out ({timeout} s) waiting for {what}'

    def call(self, client, request, timeout: float = 5.0):
        """Call a service and spin (bounded) until the answer arrives."""
        self.wait(lambda: client.service_is_ready(), timeout, f'service {client.srv_name}')
        future = client.call_async(request)
        self.wait(future.done, timeout, f'answer of {client.srv_name}')
        return future.result()

    def close(self):
        import rclpy
        try:
            self.executor.shutdown(timeout_sec=1.0)
        finally:
            for node in self.nodes:
                node.destroy_node()
            rclpy.shutdown(context=self.context)


@pytest.fixture
def ros():
    harness = RosHarness()
    try:
        yield harness
    finally:
        harness.close()


def wait_for_bag(name: str) -> Path:
    """``bags/<name>``, polling (bounded) until its ``metadata.yaml`` exists."""
    path = BAGS / name
    deadline = time.monotonic() + BAG_WAIT
    while not (path / 'metadata.yaml').exists() or not (path / 'params.yaml').exists():
        if time.monotonic() > deadline:
            pytest.fail(f'fixture bag {path} did not appear within {BAG_WAIT} s')
        time.sleep(1.0)      # polling a file a colleague is writing, not waiting for DDS
    return path


class BagMessage(NamedTuple):
    topic: str       # without the leading '/'
    msgtype: str
    raw: bytes
    msg: object      # rosbags message
    t_ns: int        # log time, ns

    @property
    def t(self) -> float:
        """Log time, s."""
        return self.t_ns * 1e-9


def read_bag(path: Path) -> list:
    """Every message of a bag in log-time order, as :class:`BagMessage`.

    ``msg`` is the rosbags deserialisation (what ``evaluate`` feeds), ``raw``
    the CDR bytes a publisher can send as they are.
    """
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    out = []
    with Reader(path) as reader:
        for con, t_ns, raw in reader.messages():
            raw = bytes(raw)
            out.append(BagMessage(con.topic.lstrip('/'), con.msgtype, raw,
                                  store.deserialize_cdr(raw, con.msgtype), int(t_ns)))
    return out


def protocol_params(path: Path, node: str) -> dict:
    """The bag's params.yaml for ``node`` under the evaluation protocol
    (initial_mass 800 kg, initial_front_axle_distance wheelbase / 2)."""
    from reckf_ros import parameters
    values = parameters.resolve(node, parameters.load_params_file(path / 'params.yaml', node),
                                ignore_unknown=True)
    if node == parameters.MASS:
        values['initial_mass'] = 800.0
    else:
        values['initial_front_axle_distance'] = values['wheelbase'] / 2.0
    return values


def overrides(values: dict) -> list:
    """rclpy ``Parameter`` objects of the right type for ``parameter_overrides``."""
    from rclpy.parameter import Parameter
    from reckf_ros import parameters
    return [Parameter(name, value=parameters.coerce(name, value))
            for name, value in values.items()]


@pytest.fixture(scope='session')
def bag():
    """``bag('acceleration')`` -> (path, messages) of a fixture bag."""
    cache = {}

    def load(name: str):
        if name not in cache:
            path = wait_for_bag(name)
            cache[name] = (path, read_bag(path))
        return cache[name]
    return load


class Driver:
    """Publishes to one estimator node and spins until each message was received.

    ``send(topic, msg)`` takes an rclpy message or raw CDR bytes; after an
    ``imu`` message it also waits for the node's output (when the node
    produces one). ``outputs`` collects what the node published.
    """

    TYPES = None

    def __init__(self, ros, node, name: str = ''):
        from geometry_msgs.msg import TwistStamped
        from rclpy.node import Node
        from rclpy.qos import QoSProfile
        from sensor_msgs.msg import Imu, JointState
        from std_msgs.msg import Float64
        self.ros, self.node = ros, node
        self.types = {'wheel_torque': JointState, 'wheel_speed': JointState,
                      'velocity': TwistStamped, 'imu': Imu}
        self.output_topics = ['mass']
        if node.get_name() == 'cg_node':
            self.types['mass'] = Float64
            self.output_topics = ['cg/front_axle_distance', 'cg/rear_axle_distance']
        self.client = ros.node(Node, name or f'{node.get_name()}_driver')
        qos = QoSProfile(depth=100)
        self.pubs = {t: self.client.create_publisher(ty, t, qos) for t, ty in self.types.items()}
        self.outputs = {t: [] for t in self.output_topics}
        for topic, values in self.outputs.items():
            self.client.create_subscription(Float64, topic, lambda m, v=values: v.append(m.data),
                                            QoSProfile(depth=1000))
        self.diagnostics = []
        from diagnostic_msgs.msg import DiagnosticArray
        self.client.create_subscription(DiagnosticArray, '/diagnostics',
                                        self.diagnostics.append, QoSProfile(depth=100))
        out_pub = node.mass_pub if 'mass' in self.output_topics else node.front_pub
        ros.wait(lambda: all(p.get_subscription_count() >= 1 for p in self.pubs.values())
                 and out_pub.get_subscription_count() >= 1
                 and node.diagnostics_pub.get_subscription_count() >= 1,
                 timeout=10.0, what='discovery')

    @property
    def estimates(self) -> list:
        return self.outputs[self.output_topics[0]]

    def send(self, topic: str, msg) -> None:
        expect_output = topic == 'imu' and (self.node.get_name() == 'mass_node'
                                            or self.node.estimator.mass is not None)
        n_in, n_out = self.node.received[topic], len(self.estimates)
        self.pubs[topic].publish(msg)
        self.ros.wait(lambda: self.node.received[topic] == n_in + 1, what=f'{topic} received')
        if expect_output:
            self.ros.wait(lambda: len(self.estimates) == n_out + 1, what=f'output after {topic}')

    def play(self, messages, skip=()) -> None:
        """Send bag messages (from ``read_bag``) in order; ground truth and ``skip`` left out."""
        for m in messages:
            if m.topic in self.types and m.topic not in skip:
                self.send(m.topic, m.raw)

    def diagnostic_status(self, timeout: float = 5.0, trigger: bool = True):
        """The node's next DiagnosticStatus (published now when ``trigger``,
        else by its own 1 Hz timer)."""
        n = len(self.diagnostics)
        if trigger:
            self.node.diagnostics_callback()
        name = self.node.get_name()

        def found():
            return any(s.name.startswith(name) for a in self.diagnostics[n:] for s in a.status)
        self.ros.wait(found, timeout, 'diagnostics')
        status = [s for a in self.diagnostics[n:] for s in a.status if s.name.startswith(name)][-1]
        return status, {kv.key: kv.value for kv in status.values}

    @staticmethod
    def decode(topic_type, raw):
        from rclpy.serialization import deserialize_message
        return deserialize_message(raw, topic_type)


def segment(messages: list, start: float, end: float) -> list:
    """The messages logged in [start, end) seconds after the bag's first one."""
    t0 = messages[0].t
    return [m for m in messages if start <= m.t - t0 < end]


# ------------------------------------------------------------------ simulated bags
@pytest.fixture(scope='session')
def sim_bag():
    """``sim_bag('drive')`` / ``sim_bag('drive', '--without', 'pitch')`` -> the
    bag directory ``simulate --scenario NAME --out DIR [ARGS]`` writes.

    The drive (15 MB, about a minute to simulate) is not committed: it is made
    once, under a file lock, and kept in ``.cache/sim-bags`` under a key of the
    arguments and the simulator's sources (``sim_cache``), so the other
    pytest-xdist workers and the next session reuse it and any change of the
    simulator makes it anew.
    """
    import sim_cache
    made = {}

    def make(name: str, *args: str) -> Path:
        if (name, *args) not in made:
            made[(name, *args)] = sim_cache.sim_bag(name, *args)
        return made[(name, *args)]
    return make


@pytest.fixture(scope='session')
def drive_bag(sim_bag) -> Path:
    """The ``drive`` scenario's bag, every effect on (``simulate --scenario drive``)."""
    return sim_bag('drive')

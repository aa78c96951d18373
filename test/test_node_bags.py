"""Both fixture bags, and the simulator's 12 s ``pitch`` bag (a body-mounted IMU
with a gyro: the mass takes its pitch from the gyro), through both nodes, in
process, over real DDS.

The bag's messages are published in log-time order (raw CDR, as play_bag
does); after each one the test spins until every node that subscribes has
received it (and, after an IMU message, until the outputs arrived), so the
order the nodes see is the bag's order. The same sequence drives
MassEstimator/CGEstimator through MessageFeeder on the rosbags-deserialised
messages: the nodes' outputs must equal those objects' outputs (1e-9), and
the final estimates must meet the accuracy the issue asks for.

The cg_node's ``imu`` is remapped to ``imu_cg`` so that the test can hand it
the IMU sample after the mass_node's estimate for the same sample has reached
it (a fixed order; over DDS the two would race).
"""
from types import SimpleNamespace

import pytest

from conftest import overrides, protocol_params

pytestmark = pytest.mark.ros

INPUTS = ('wheel_torque', 'wheel_speed', 'velocity')
TRUE_MASS, TRUE_A = 1270.0, 1.015


def run_bag(ros, path, messages):
    from geometry_msgs.msg import TwistStamped
    from rclpy.node import Node
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Float64

    from reckf_ros.nodes.cg_node import CGNode
    from reckf_ros.nodes.conversions import InputError, MessageFeeder
    from reckf_ros.estimators import CGEstimator, MassEstimator
    from reckf_ros.nodes.mass_node import MassNode

    mass_params, cg_params = protocol_params(path, 'mass_node'), protocol_params(path, 'cg_node')
    mass_node = ros.node(MassNode, parameter_overrides=overrides(mass_params))
    cg_node = ros.node(CGNode, parameter_overrides=overrides(cg_params),
                       cli_args=['--ros-args', '-r', 'imu:=imu_cg'])
    driver = ros.node(Node, 'bag_driver')
    qos = QoSProfile(depth=100)
    types = {'wheel_torque': JointState, 'wheel_speed': JointState,
             'velocity': TwistStamped, 'imu': Imu, 'imu_cg': Imu}
    pubs = {name: driver.create_publisher(t, name, qos) for name, t in types.items()}
    out = {'mass': [], 'mass/stddev': [], 'cg/front_axle_distance': [],
           'cg/front_axle_distance/stddev': [], 'cg/rear_axle_distance': [],
           'cg/height': [], 'cg/height/stddev': []}
    for topic, values in out.items():
        driver.create_subscription(Float64, topic, lambda m, v=values: v.append(m.data),
                                   QoSProfile(depth=1000))
    ros.wait(lambda: all(p.get_subscription_count() >= (1 if n.startswith('imu') else 2)
                         for n, p in pubs.items())
             and mass_node.mass_pub.get_subscription_count() >= 2
             and cg_node.front_pub.get_subscription_count() >= 1
             and cg_node.rear_pub.get_subscription_count() >= 1,
             timeout=10.0, what='discovery')

    mass_ref, cg_ref = MassEstimator(mass_params), CGEstimator(cg_params)
    feeders = (MessageFeeder(mass_ref), MessageFeeder(cg_ref))
    expected = {k: [] for k in out}
    truth = {}
    for topic, _msgtype, raw, msg, _t in messages:
        if topic.startswith('ground_truth/'):
            truth[topic] = msg.data
            continue
        if topic in INPUTS:
            counts = (mass_node.received[topic], cg_node.received[topic])
            pubs[topic].publish(raw)
            ros.wait(lambda: (mass_node.received[topic], cg_node.received[topic])
                     == (counts[0] + 1, counts[1] + 1), what=f'{topic} at both nodes')
            for feeder in feeders:
                try:
                    getattr(feeder, topic)(msg)
                except InputError:
                    pass
        elif topic == 'imu':
            # cg_node takes the IMU message first, then mass_node's answer to it
            # (as live, and as the offline replay: replay.py)
            n_imu, n_a = cg_node.received['imu'], len(out['cg/front_axle_distance'])
            pubs['imu_cg'].publish(raw)
            cg_est = feeders[1].imu(msg)
            if cg_est is None:           # no mass yet: wait until cg_node has taken it
                ros.wait(lambda: cg_node.received['imu'] == n_imu + 1
                         and cg_node.estimator._last_imu_t == cg_ref._last_imu_t,
                         what='imu taken by cg_node')
            else:
                expected['cg/front_axle_distance'].append(cg_est.value)
                expected['cg/front_axle_distance/stddev'].append(cg_est.stddev)
                expected['cg/rear_axle_distance'].append(cg_ref.rear_axle_distance)
                expected['cg/height'].append(cg_ref.height)
                expected['cg/height/stddev'].append(cg_ref.height_stddev)
                ros.wait(lambda: all(len(out[k]) == n_a + 1 for k in out if k.startswith('cg/')),
                         what='cg output')
            n_mass, n_cg_mass = len(out['mass']), cg_node.received['mass']
            n_cg_sd = cg_node.received['mass/stddev']
            pubs['imu'].publish(raw)
            ros.wait(lambda: len(out['mass']) == len(out['mass/stddev']) == n_mass + 1
                     and cg_node.received['mass'] == n_cg_mass + 1
                     and cg_node.received['mass/stddev'] == n_cg_sd + 1, what='mass output')
            est = feeders[0].imu(msg)
            expected['mass'].append(est.value)
            expected['mass/stddev'].append(est.stddev)
            feeders[1].mass(SimpleNamespace(data=est.value))
            feeders[1].mass_stddev(SimpleNamespace(data=est.stddev))
    return SimpleNamespace(path=path, messages=messages, mass_params=mass_params,
                           cg_params=cg_params,
                           out=out, expected=expected, truth=truth, mass_node=mass_node,
                           cg_node=cg_node, mass_ref=mass_ref, cg_ref=cg_ref,
                           n_imu=sum(1 for m in messages if m[0] == 'imu'))


@pytest.fixture(scope='module', params=['acceleration', 'deceleration', 'sim:pitch'])
def bag_run(request):
    """Each bag through both nodes once (module scope: several tests read it)."""
    import sim_cache
    from conftest import RosHarness, read_bag, wait_for_bag
    name = request.param
    path = (sim_cache.sim_bag(name[4:]) if name.startswith('sim:') else wait_for_bag(name))
    harness = RosHarness()
    try:
        yield run_bag(harness, path, read_bag(path))
    finally:
        harness.close()


@pytest.mark.slow
def test_node_output_equals_estimator_objects(bag_run):
    r = bag_run
    # one mass per IMU message from the first on; a and b once a mass arrived: from
    # the second on (mass_node's answer to the first reaches cg_node after it)
    assert len(r.out['mass']) == r.n_imu
    assert len(r.out['cg/front_axle_distance']) == r.n_imu - 1
    for topic, values in r.out.items():
        assert len(values) == len(r.expected[topic])
        worst = max(abs(a - b) for a, b in zip(values, r.expected[topic]))
        assert worst <= 1e-9, f'{topic}: node differs from the estimator object by {worst}'
    for a, b in zip(r.out['cg/front_axle_distance'], r.out['cg/rear_axle_distance']):
        assert a + b == pytest.approx(r.cg_ref.params['wheelbase'], abs=1e-9)
    # the nodes' estimators went through exactly what the reference objects did
    assert r.mass_node.estimator.updates == r.mass_ref.updates > 0
    assert r.cg_node.estimator.updates == r.cg_ref.updates > 0
    assert r.mass_node.estimator.rejected == r.mass_ref.rejected
    assert r.cg_node.estimator.rejected == r.cg_ref.rejected
    assert r.mass_node.callback_errors == r.cg_node.callback_errors == 0
    # the pitch bag's IMU has a gyro: live, the mass takes the gyro's pitch path too
    gyro = any(m.topic == 'imu' and m.msg.angular_velocity_covariance[0] >= 0.0
               for m in r.messages)
    assert gyro == ('pitch' in str(r.path))
    assert r.mass_node.estimator.pitch_path() == r.mass_ref.pitch_path() == (
        'gyro' if gyro else 'velocity')


@pytest.mark.slow
def test_final_mass_within_2_percent(bag_run):
    true_mass = bag_run.truth.get('ground_truth/mass', TRUE_MASS)
    final = bag_run.out['mass'][-1]
    assert abs(final - true_mass) <= 0.02 * true_mass, f'final mass {final} kg, truth {true_mass}'


@pytest.mark.slow
def test_final_front_axle_distance_within_5_cm(bag_run):
    true_a = bag_run.truth.get('ground_truth/front_axle_distance', TRUE_A)
    final = bag_run.out['cg/front_axle_distance'][-1]
    assert abs(final - true_a) <= 0.05, f'final a {final} m, truth {true_a} m'


@pytest.mark.slow
def test_node_output_equals_offline_replay(bag_run):
    """``evaluate``'s driver (reckf_ros.offline.replay) predicts the nodes' output exactly.

    No skip: if the driver cannot be imported the test fails and says why
    (an import-or-skip would let the equality go unchecked without notice).
    """
    try:
        from reckf_ros.offline import replay
    except ImportError as err:
        pytest.fail(f'reckf_ros.offline.replay (the offline driver of evaluate) cannot be imported '
                    f'({err}): the node-versus-offline equality cannot be checked')
    r = bag_run
    result = replay.replay([(m.topic, m.t_ns, m.msg) for m in r.messages],
                           r.mass_params, r.cg_params)
    assert list(result.mass.value) == pytest.approx(r.out['mass'], abs=1e-9)
    assert list(result.cg.value) == pytest.approx(r.out['cg/front_axle_distance'], abs=1e-9)

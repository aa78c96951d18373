"""mass_node applies its inputs in stamp order, whatever order they arrive in.

The messages of a bag segment are published shuffled (each one delayed by up
to 40 ms of its stamp time, one topic's messages kept in their order as one
publisher's are), without waiting between them: the node's answers equal
the estimator fed in log-time order, exactly. A message stamped more than
``reorder_window`` before the newest is refused and counted; with a window of
0 the inputs are applied as they arrive (the order of the delivery).
"""
import random

import pytest

from conftest import Driver, overrides, protocol_params, segment

pytestmark = pytest.mark.ros

INPUTS = ('wheel_torque', 'wheel_speed', 'velocity', 'imu')


def offline_masses(path, messages, order=None):
    from reckf_ros.estimators import MassEstimator
    from reckf_ros.nodes.conversions import InputError, MessageFeeder
    feeder = MessageFeeder(MassEstimator(protocol_params(path, 'mass_node')))
    out = []
    for m in order or messages:
        try:
            result = getattr(feeder, m.topic)(m.msg)
        except InputError:
            continue
        if m.topic == 'imu':
            out.append(result.value)
    return out


def shuffled(messages, delay: float, seed: int) -> list:
    """(arrival s, message) in arrival order."""
    rng = random.Random(seed)
    last, arrivals = {}, []
    for k, m in enumerate(messages):
        arrive = max(m.t + rng.uniform(0.0, delay), last.get(m.topic, 0.0))
        last[m.topic] = arrive
        arrivals.append((arrive, k, m))
    return [(a, m) for a, _k, m in sorted(arrivals)]


def publish_all(ros, driver, node, order) -> None:
    """Every message at its arrival time (the bag's pace), without waiting for
    the node's answers between them."""
    import time
    t0, a0 = time.monotonic(), order[0][0]
    for arrive, m in order:
        while time.monotonic() - t0 < arrive - a0:
            ros.executor.spin_once(timeout_sec=0.0005)
        driver.pubs[m.topic].publish(m.raw)
    n = len(order)
    ros.wait(lambda: sum(node.received[t] for t in INPUTS) == n, 10.0, 'every input')


def start(ros, path, **extra):
    from reckf_ros.nodes.mass_node import MassNode
    params = protocol_params(path, 'mass_node')
    params.update(extra)
    node = ros.node(MassNode, parameter_overrides=overrides(params))
    return node, Driver(ros, node)


def test_shuffled_delivery_gives_the_offline_estimates(ros, bag):
    path, messages = bag('acceleration')
    part = [m for m in segment(messages, 0.0, 1.5) if m.topic in INPUTS]
    order = shuffled(part, 0.04, seed=7)
    assert [m.t_ns for _a, m in order] != [m.t_ns for m in part]
    want = offline_masses(path, part)
    assert offline_masses(path, part, [m for _a, m in order]) != want   # the order matters
    # a window well above the 40 ms shuffle: a loaded machine delays the delivery more
    node, driver = start(ros, path, reorder_window=0.5)
    publish_all(ros, driver, node, order)
    ros.wait(lambda: len(driver.estimates) == len(want), 10.0, 'one answer per IMU message')
    assert driver.estimates == want
    assert sum(node._reorder.late) == 0


def test_a_message_later_than_the_window_is_refused_and_counted(ros, bag):
    path, messages = bag('acceleration')
    part = segment(messages, 0.0, 0.6)
    node, driver = start(ros, path, reorder_window=0.02)
    driver.play(part)
    old = [m for m in part if m.topic == 'wheel_torque'][10]     # 0.5 s behind
    n_imu = len(driver.estimates)
    driver.send('wheel_torque', old.raw)
    assert node.estimator.rejected['wheel_torque_late'] == 1
    old_imu = [m for m in part if m.topic == 'imu'][10]
    driver.send('imu', old_imu.raw)                 # still answered: the current estimate
    assert node.estimator.rejected['imu_late'] == 1
    assert len(driver.estimates) == n_imu + 1
    assert driver.estimates[-1] == driver.estimates[-2]
    _status, values = driver.diagnostic_status()
    assert values['late_inputs'] == '2'
    assert values['rejected.wheel_torque_late'] == '1'


def test_window_0_applies_inputs_as_they_arrive(ros, bag):
    path, messages = bag('acceleration')
    part = [m for m in segment(messages, 0.0, 0.5) if m.topic in INPUTS]
    node, driver = start(ros, path, reorder_window=0.0)
    assert node._reorder is None
    driver.play(part)
    assert driver.estimates == offline_masses(path, part)

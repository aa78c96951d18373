"""Bad input, one kind at a time: refused or gated, counted, warned about, survived.

Good data are slices of the acceleration fixture bag; each bad message is a
good one corrupted. After it the node must be alive (no callback error), have
counted it (estimator counters and /diagnostics), and update again once good
data return.
"""
import copy
import math

import pytest

from conftest import Driver, overrides, protocol_params, segment

pytestmark = pytest.mark.ros


@pytest.fixture
def accel(bag):
    return bag('acceleration')


def make_node(ros, path, node_class, **extra):
    params = protocol_params(path, node_class.__module__.rsplit('.', 1)[-1])
    params.update(extra)
    node = ros.node(node_class, parameter_overrides=overrides(params))
    return node, Driver(ros, node)


def mass_node(ros, path, **extra):
    from reckf_ros.nodes.mass_node import MassNode
    return make_node(ros, path, MassNode, **extra)


def cg_node(ros, path, **extra):
    from reckf_ros.nodes.cg_node import CGNode
    node, driver = make_node(ros, path, CGNode, **extra)
    return node, driver


def last_of(messages, topic):
    return [m for m in messages if m.topic == topic][-1]


def decoded(driver, m):
    return driver.decode(driver.types[m.topic], m.raw)


# (name, topic, how to corrupt the decoded message, counter key)
def _nan_effort(msg):
    msg.effort[1] = math.nan


def _inf_speed(msg):
    msg.velocity[2] = math.inf


def _missing_joint(msg):
    msg.name, msg.effort = list(msg.name)[:3], list(msg.effort)[:3]
    msg.velocity = list(msg.velocity)[:3] if len(msg.velocity) else []


def _renamed_joint(msg):
    names = list(msg.name)
    names[0] = 'fl_wheel'
    msg.name = names


def _short_effort(msg):
    msg.effort = list(msg.effort)[:2]


def _nan_velocity(msg):
    msg.twist.linear.x = math.nan


def _nan_imu(msg):
    msg.linear_acceleration.x = math.nan


BAD = [
    ('nan_effort', 'wheel_torque', _nan_effort, 'effort_non_finite'),
    ('inf_wheel_speed', 'wheel_speed', _inf_speed, 'velocity_non_finite'),
    ('missing_joint', 'wheel_torque', _missing_joint, 'joint_missing'),
    ('renamed_joint', 'wheel_speed', _renamed_joint, 'joint_missing'),
    ('effort_shorter_than_name', 'wheel_torque', _short_effort, 'effort_array_short'),
    ('nan_velocity', 'velocity', _nan_velocity, 'velocity_non_finite'),
    ('nan_imu', 'imu', _nan_imu, 'imu_non_finite'),
]


@pytest.mark.parametrize('case', BAD, ids=[c[0] for c in BAD])
def test_bad_input_refused_counted_and_recovered(ros, accel, case):
    _name, topic, corrupt, reason = case
    path, messages = accel
    node, driver = mass_node(ros, path)
    warm = segment(messages, 0.0, 0.6)
    driver.play(warm)
    updates = node.estimator.updates
    assert updates > 0
    assert sum(node.estimator.rejected.values()) == 0

    bad = decoded(driver, last_of(warm, topic))
    corrupt(bad)
    n_out = len(driver.estimates)
    driver.send(topic, bad)
    assert node.estimator.rejected[reason] == 1, dict(node.estimator.rejected)
    assert sum(node.estimator.rejected.values()) == 1
    assert node.estimator.updates == updates          # nothing reached the filter
    if topic == 'imu':     # still one output per IMU message, the estimate unchanged
        assert len(driver.estimates) == n_out + 1
        assert driver.estimates[-1] == driver.estimates[-2]
    assert node.callback_errors == 0
    _status, values = driver.diagnostic_status()
    assert values['rejected_inputs'] == '1'
    assert values[f'rejected.{reason}'] == '1'

    driver.play(segment(messages, 0.6, 1.0))          # good data again
    assert node.estimator.updates > updates + 10
    assert sum(node.estimator.rejected.values()) == 1
    assert all(math.isfinite(v) for v in driver.estimates)


def test_stale_input_warns_and_stops_updates(ros, accel):
    path, messages = accel
    node, driver = mass_node(ros, path)
    driver.play(segment(messages, 0.0, 0.6))
    age_limit = node.estimator.params['max_input_age']
    # wheel torque stops; after max_input_age (0.1 s) nothing may update
    driver.play(segment(messages, 0.6, 0.6 + age_limit + 0.03), skip=('wheel_torque',))
    updates, n_out = node.estimator.updates, len(driver.estimates)
    driver.play(segment(messages, 0.6 + age_limit + 0.03, 0.9), skip=('wheel_torque',))
    assert node.estimator.updates == updates
    assert len(driver.estimates) > n_out + 10
    assert len(set(driver.estimates[n_out - 1:])) == 1   # unchanged while stale
    assert node.estimator.skipped['stale_wheel_torque'] > 0
    status, values = driver.diagnostic_status()
    assert status.level == status.WARN
    assert status.message == 'input stale or missing'
    assert float(values['input_age_s']) > age_limit
    # torque returns: updates resume, no longer stale
    driver.play(segment(messages, 0.9, 1.3))
    assert node.estimator.updates > updates + 10
    status, values = driver.diagnostic_status()
    assert status.message != 'input stale or missing'
    assert float(values['input_age_s']) <= age_limit
    assert node.callback_errors == 0


def standstill(driver, t_end, seconds=1.0, rate=100.0, joints=None):
    """Messages of a vehicle at rest (zero torque, speed and acceleration), ending at t_end."""
    from reckf_ros import parameters
    joints = joints or parameters.DEFAULT_WHEEL_JOINTS
    n = int(seconds * rate)
    for k in range(n):
        t = t_end - (n - k) / rate
        sec, nsec = int(t), int(round((t - int(t)) * 1e9))
        torque = driver.types['wheel_torque']()
        torque.header.stamp.sec, torque.header.stamp.nanosec = sec, nsec
        torque.name, torque.effort = list(joints), [0.0] * 4
        speed = copy.deepcopy(torque)
        speed.effort, speed.velocity = [], [0.0] * 4
        vel = driver.types['velocity']()
        vel.header.stamp = torque.header.stamp
        imu = driver.types['imu']()
        imu.header.stamp = torque.header.stamp
        for topic, msg in (('wheel_torque', torque), ('wheel_speed', speed),
                           ('velocity', vel), ('imu', imu)):
            driver.send(topic, msg)


def test_standstill_gates_mass_then_recovers(ros, accel):
    path, messages = accel
    node, driver = mass_node(ros, path)
    standstill(driver, messages[0].t - 1.5)
    assert node.estimator.updates == 0
    assert node.estimator.skipped['standstill'] > 50
    assert set(driver.estimates) == {800.0}      # one output per IMU, the start value
    assert sum(node.estimator.rejected.values()) == 0
    status, values = driver.diagnostic_status()
    assert values['skipped.standstill'] == str(node.estimator.skipped['standstill'])
    assert values['standstill'] == 'True'
    driver.play(segment(messages, 0.0, 0.8))
    assert node.estimator.updates > 20
    assert driver.estimates[-1] != 800.0
    assert node.callback_errors == 0


def test_cg_standstill_and_bad_mass(ros, accel):
    from std_msgs.msg import Float64
    path, messages = accel
    node, driver = cg_node(ros, path)
    standstill(driver, messages[0].t - 1.5, seconds=0.3)
    assert driver.estimates == []                 # nothing before the first mass
    driver.send('mass', Float64(data=1270.0))
    standstill(driver, messages[0].t - 1.2, seconds=0.3)
    assert node.estimator.updates == 0
    assert node.estimator.skipped['standstill'] > 10
    driver.play(segment(messages, 0.0, 1.5))
    updates = node.estimator.updates
    assert updates > 0
    for k, bad in enumerate((0.0, -1270.0, math.nan, math.inf), start=1):
        driver.send('mass', Float64(data=bad))
        assert node.estimator.rejected['mass_invalid'] == k
        assert node.estimator.mass == 1270.0           # the last good mass is kept
    _status, values = driver.diagnostic_status()
    assert values['rejected.mass_invalid'] == '4'
    assert values['mass_used'] == '1270'
    driver.play(segment(messages, 1.5, 2.5))
    assert node.estimator.updates > updates
    assert node.callback_errors == 0
    assert all(math.isfinite(v) for v in driver.estimates)


def test_cg_refuses_renamed_joint(ros, accel):
    from std_msgs.msg import Float64
    path, messages = accel
    node, driver = cg_node(ros, path)
    driver.send('mass', Float64(data=1270.0))
    warm = segment(messages, 0.0, 1.5)
    driver.play(warm)
    bad = decoded(driver, last_of(warm, 'wheel_torque'))
    _renamed_joint(bad)
    driver.send('wheel_torque', bad)
    assert node.estimator.rejected['joint_missing'] == 1
    updates = node.estimator.updates
    driver.play(segment(messages, 1.5, 2.5))
    assert node.estimator.updates > updates


def test_unexpected_exception_is_logged_counted_not_raised(ros, accel, monkeypatch):
    path, messages = accel
    node, driver = mass_node(ros, path)
    warm = segment(messages, 0.0, 0.5)
    driver.play(warm)

    def broken(msg):
        raise RuntimeError('boom')
    monkeypatch.setattr(node.feeder, 'wheel_torque', broken)
    driver.send('wheel_torque', last_of(warm, 'wheel_torque').raw)
    assert node.callback_errors == 1
    assert node.estimator.rejected['wheel_torque_exception'] == 1
    monkeypatch.undo()
    updates = node.estimator.updates
    driver.play(segment(messages, 0.5, 0.9))
    assert node.estimator.updates > updates
    _status, values = driver.diagnostic_status()
    assert values['callback_errors'] == '1'


def test_bytes_that_are_not_the_type_are_refused_and_counted(ros, accel):
    """Inputs are taken raw and decoded once (offline/cdr.py): a truncated
    message is refused and counted, not raised into the executor."""
    path, messages = accel
    node, driver = mass_node(ros, path)
    driver.play(segment(messages, 0.0, 0.3))
    updates = node.estimator.updates
    driver.send('wheel_torque', b'\x00\x01\x00\x00\x07')
    assert node.estimator.rejected['wheel_torque_undecodable'] == 1
    assert node.callback_errors == 0
    driver.play(segment(messages, 0.3, 0.6))
    assert node.estimator.updates > updates


def test_joint_states_remap(ros, accel):
    """Both JointState inputs remapped onto one /joint_states carrying velocity and effort."""
    from rclpy.node import Node
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import Imu, JointState

    from reckf_ros.nodes.conversions import InputError, MessageFeeder
    from reckf_ros.estimators import MassEstimator
    from reckf_ros.nodes.mass_node import MassNode

    path, messages = accel
    params = protocol_params(path, 'mass_node')
    node = ros.node(MassNode, parameter_overrides=overrides(params),
                    cli_args=['--ros-args', '-r', 'wheel_torque:=/joint_states',
                              '-r', 'wheel_speed:=/joint_states'])
    client = ros.node(Node, 'joint_state_broadcaster')
    js_pub = client.create_publisher(JointState, '/joint_states', QoSProfile(depth=100))
    imu_pub = client.create_publisher(Imu, 'imu', QoSProfile(depth=100))
    out = []
    client.create_subscription(type(node.mass_pub.msg_type()), 'mass',
                               lambda m: out.append(m.data), QoSProfile(depth=1000))
    ros.wait(lambda: js_pub.get_subscription_count() >= 2 and imu_pub.get_subscription_count() >= 1
             and node.mass_pub.get_subscription_count() >= 1, 10.0, 'discovery')

    ref = MessageFeeder(MassEstimator(params))
    expected = []
    pending = {}
    for m in segment(messages, 0.0, 1.0):
        if m.topic in ('wheel_torque', 'wheel_speed'):
            msg = Driver.decode(JointState, m.raw)
            pending[m.topic] = msg
            if len(pending) < 2:
                continue
            joint = pending.pop('wheel_torque')
            joint.velocity = pending.pop('wheel_speed').velocity   # as a broadcaster sends it
            joint.position = [0.0] * 4
            n = (node.received['wheel_torque'], node.received['wheel_speed'])
            js_pub.publish(joint)
            ros.wait(lambda: (node.received['wheel_torque'], node.received['wheel_speed'])
                     == (n[0] + 1, n[1] + 1), what='joint_states at both callbacks')
            ref.wheel_torque(joint)
            ref.wheel_speed(joint)
        elif m.topic == 'imu':
            n_out = len(out)
            imu_pub.publish(m.raw)
            ros.wait(lambda: len(out) == n_out + 1, what='mass')
            expected.append(ref.imu(m.msg).value)
    # a joint_states message with positions only is for neither callback: ignored, not refused
    only_pos = JointState(name=list(params['wheel_joints']), position=[1.0] * 4)
    n = node.received['wheel_torque']
    js_pub.publish(only_pos)
    ros.wait(lambda: node.received['wheel_torque'] == n + 1, what='position-only message')
    try:
        ref.wheel_torque(only_pos)
    except InputError:        # pragma: no cover - would be a feeder bug
        pytest.fail('the feeder refused a message without efforts')
    assert out == pytest.approx(expected, abs=1e-9)
    assert node.estimator.updates > 20
    assert sum(node.estimator.rejected.values()) == 0


def test_diagnostics_at_1_hz(ros, accel):
    path, messages = accel
    node, driver = mass_node(ros, path)
    status, values = driver.diagnostic_status(timeout=3.0, trigger=False)   # the timer's own
    assert status.name.startswith('mass_node')
    for key in ('estimate', 'stddev', 'updates', 'rejected_inputs', 'converged',
                'input_age_s', 'speed_source'):
        assert key in values
    assert status.level == status.WARN and values['input_age_s'] == 'inf'
    driver.play(segment(messages, 0.0, 0.5), skip=('velocity',))
    _status, values = driver.diagnostic_status()
    assert values['speed_source'] == 'wheel_speed'       # no velocity topic: drag from wheels
    assert float(values['estimate']) == pytest.approx(node.estimator.estimate, rel=1e-5)
    assert int(values['updates']) == node.estimator.updates
    driver.play(segment(messages, 0.5, 1.0))
    _status, values = driver.diagnostic_status()
    assert values['speed_source'] == 'velocity'
    assert values['converged'] in ('True', 'False')


def test_cg_diagnostics_name_and_keys(ros, accel):
    path, _messages = accel
    node, driver = cg_node(ros, path)
    status, values = driver.diagnostic_status()
    assert status.name.startswith('cg_node')
    assert values['mass_used'] == 'none'
    assert status.level == status.WARN
    for key in ('estimate', 'stddev', 'updates', 'rejected_inputs', 'converged',
                'input_age_s', 'rear_axle_distance'):
        assert key in values


def test_use_sim_time_stamps_from_headers_timer_from_clock(ros, accel):
    """With use_sim_time the estimates still follow header.stamp (no /clock needed);
    /clock only drives the diagnostics timer."""
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile
    from rosgraph_msgs.msg import Clock
    from reckf_ros.nodes.mass_node import MassNode
    path, messages = accel
    params = protocol_params(path, 'mass_node')
    node = ros.node(MassNode, parameter_overrides=overrides(params)
                    + [Parameter('use_sim_time', value=True)])
    driver = Driver(ros, node)
    driver.play(segment(messages, 0.0, 0.5))            # no /clock yet
    assert node.estimator.updates > 10
    assert len(driver.estimates) == sum(1 for m in segment(messages, 0.0, 0.5) if m.topic == 'imu')
    assert len(driver.diagnostics) == 0                 # sim time stands still at 0
    clock_pub = driver.client.create_publisher(Clock, '/clock', QoSProfile(depth=10))
    ros.wait(lambda: clock_pub.get_subscription_count() >= 1, 10.0, '/clock matched')
    t0 = int(messages[0].t)
    for k in range(4):                                   # sim time runs t0 -> t0 + 3 s
        msg = Clock()
        msg.clock.sec = t0 + k
        clock_pub.publish(msg)
        ros.wait(lambda: node.get_clock().now().nanoseconds >= (t0 + k) * 10**9,
                 what='the node clock following /clock')
    ros.wait(lambda: len(driver.diagnostics) > 0, 5.0, 'diagnostics on sim time')
    stamp = driver.diagnostics[-1].header.stamp
    assert t0 <= stamp.sec <= t0 + 3                     # stamped with the sim clock


def test_best_effort_and_reliable_publishers_both_feed_the_node(ros, accel):
    """Inputs are subscribed best effort: a sensor-data (best-effort) publisher and a
    reliable one are both heard; the output is reliable."""
    from rclpy.qos import QoSProfile, qos_profile_sensor_data
    from sensor_msgs.msg import Imu
    path, messages = accel
    node, driver = mass_node(ros, path)
    best_effort = driver.client.create_publisher(Imu, 'imu', qos_profile_sensor_data)
    reliable = driver.client.create_publisher(Imu, 'imu', QoSProfile(depth=10))
    ros.wait(lambda: best_effort.get_subscription_count() >= 1
             and reliable.get_subscription_count() >= 1, 10.0, 'both publishers matched')
    imus = [m for m in messages if m.topic == 'imu'][:2]
    for pub, m in zip((best_effort, reliable), imus):
        n_in, n_out = node.received['imu'], len(driver.estimates)
        pub.publish(m.raw)
        ros.wait(lambda: node.received['imu'] == n_in + 1 and len(driver.estimates) == n_out + 1,
                 what='imu heard and mass published')
    from rclpy.qos import ReliabilityPolicy
    assert node.mass_pub.qos_profile.reliability == ReliabilityPolicy.RELIABLE
    assert node.mass_pub.qos_profile.depth == 10


def test_a_shutdown_in_the_middle_of_a_spin_step_ends_the_spin_quietly():
    """What rclpy's SIGINT handler does from its thread: the context goes invalid
    after the executor's ok() check, and the step fails making its wait set.
    rclpy.spin raises RCLError there; node_common.spin (the nodes') returns."""
    import rclpy
    from rclpy._rclpy_pybind11 import RCLError
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from reckf_ros.nodes import node_common

    class ShutdownMidStep(SingleThreadedExecutor):
        def spin_once(self, timeout_sec=None):
            rclpy.shutdown(context=self.context)
            super().spin_once(timeout_sec)

    for spin, raises in ((rclpy.spin, True), (node_common.spin, False)):
        ctx = Context()
        rclpy.init(context=ctx)
        node = rclpy.create_node('spinner', context=ctx)
        try:
            if raises:
                with pytest.raises(RCLError):
                    spin(node, ShutdownMidStep(context=ctx))
            else:
                spin(node, ShutdownMidStep(context=ctx))
        finally:
            node.destroy_node()
            rclpy.try_shutdown(context=ctx)

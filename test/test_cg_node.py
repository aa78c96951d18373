"""cg_node publishes the CG height, one per IMU message once a mass has arrived."""
import math

import pytest

from conftest import Driver, overrides, protocol_params, segment

pytestmark = pytest.mark.ros


def test_cg_height_published_per_imu_message_with_the_learned_values(ros, bag):
    from rclpy.qos import QoSProfile
    from std_msgs.msg import Float64
    from reckf_ros.nodes.cg_node import CGNode
    path, messages = bag('acceleration')
    node = ros.node(CGNode, parameter_overrides=overrides(protocol_params(path, 'cg_node')))
    driver = Driver(ros, node)
    heights = []
    driver.client.create_subscription(Float64, 'cg/height', lambda m: heights.append(m.data),
                                      QoSProfile(depth=1000))
    ros.wait(lambda: node.height_pub.get_subscription_count() >= 1, what='cg/height discovery')
    driver.send('mass', Float64(data=1270.0))
    part = segment(messages, 0.0, 1.0)
    driver.play(part)
    n_imu = sum(1 for m in part if m.topic == 'imu')
    ros.wait(lambda: len(heights) == n_imu, what='one cg/height per imu')
    assert all(math.isfinite(h) for h in heights)
    assert heights[-1] == node.estimator.height
    _status, values = driver.diagnostic_status()
    for key in ('height', 'height_stddev', 'rolling_radius_front', 'rolling_radius_rear',
                'rolling_radius_front_stddev', 'stiffness_scale', 'stiffness_scale_stddev'):
        assert key in values


class _Recorder:
    """A logger that keeps (level, message)."""

    def __init__(self):
        self.lines = []

    def __getattr__(self, level):
        return lambda message, **_: self.lines.append((level, message))


@pytest.mark.parametrize('mass_after, warnings', [
    (None, 1),      # no mass at all: one warning, after NO_MASS_WARN_AFTER, not per message
    (1.5, 0),       # the mass comes within NO_MASS_WARN_AFTER (a replay's start): none
])
def test_waiting_for_the_mass_warns_once_and_only_after_a_long_wait(
        ros, monkeypatch, mass_after, warnings):
    """10 s of IMU input at 100 Hz (a clock of its own: the node's wall time is
    faked) gives at most one warning about the missing ``mass``, and none when
    the mass arrives within ``NO_MASS_WARN_AFTER``."""
    import types
    from sensor_msgs.msg import Imu
    from std_msgs.msg import Float64
    from reckf_ros.nodes import cg_node
    node = ros.node(cg_node.CGNode)
    logger, clock = _Recorder(), [0.0]
    monkeypatch.setattr(node, 'get_logger', lambda: logger)
    monkeypatch.setattr(cg_node, 'time', types.SimpleNamespace(monotonic=lambda: clock[0]))
    for k in range(1000):
        clock[0] = 0.01 * k
        if mass_after is not None and clock[0] == pytest.approx(mass_after):
            node.mass_callback(Float64(data=1270.0))
        msg = Imu()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(10_000_000 * k, 1_000_000_000)
        node.imu_callback(msg)
        if k == 150:
            assert not [m for _, m in logger.lines if "'mass'" in m]    # 1.5 s: not yet
    about_mass = [(level, m) for level, m in logger.lines if "'mass'" in m]
    assert len(about_mass) == warnings, logger.lines
    assert all(level == 'warning' for level, _ in about_mass)

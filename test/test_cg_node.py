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

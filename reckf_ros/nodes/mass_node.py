"""``mass_node``: online vehicle mass estimate (RECKF, or CKF as baseline).

Subscribes (best effort, relative names, remappable):

* ``wheel_torque`` (sensor_msgs/JointState, ``effort``, N m)
* ``wheel_speed``  (sensor_msgs/JointState, ``velocity``, rad/s)
* ``imu``          (sensor_msgs/Imu, ``linear_acceleration.x``, m/s^2) - drives the filter
* ``velocity``     (geometry_msgs/TwistStamped, ``twist.linear.x``, m/s) - optional:
  without it the drag term uses the wheel speed (diagnostics ``speed_source``)

Publishes (reliable): ``mass`` (std_msgs/Float64, kg), one message per ``imu``
message from the first on; ``/diagnostics`` at 1 Hz. Service ``~/reset``.
"""
import sys

from geometry_msgs.msg import TwistStamped
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64

from ..estimators import MassEstimator
from ..offline.cdr import encode_float64
from .node_common import OUTPUT_QOS, EstimatorNode, raw_publisher, run


class MassNode(EstimatorNode):
    """Vehicle mass from wheel torques, wheel speeds and the accelerometer.

    A thin shell: all conversion goes through
    :class:`~reckf_ros.nodes.conversions.MessageFeeder`, all estimation through
    :class:`~reckf_ros.estimators.MassEstimator`; see :mod:`reckf_ros.nodes.node_common`.
    The module doc is what ``--help`` prints (:mod:`reckf_ros.nodes.cli`).
    """

    def __init__(self, **kwargs):
        super().__init__('mass_node', MassEstimator, **kwargs)
        self.mass_pub = self.create_publisher(Float64, 'mass', OUTPUT_QOS)
        self.stddev_pub = self.create_publisher(Float64, 'mass/stddev', OUTPUT_QOS)
        self._publish_mass = raw_publisher(self.mass_pub)
        self._publish_stddev = raw_publisher(self.stddev_pub)
        self.subscribe(JointState, 'wheel_torque', self.wheel_torque_callback)
        self.subscribe(JointState, 'wheel_speed', self.wheel_speed_callback)
        self.subscribe(TwistStamped, 'velocity', self.velocity_callback)
        self.subscribe(Imu, 'imu', self.imu_callback)
        self.get_logger().info(
            f'estimating mass with {self.estimator.algorithm}, starting from '
            f'{self.estimator.estimate:.1f} kg; joints {self.estimator.params["wheel_joints"]}')

    def imu_callback(self, msg, t=None):
        estimate = self.feeder.imu(msg, t)
        if estimate is None:          # inside a filter_rate period
            return
        self._publish(estimate.value, estimate.stddev)
        self.note_estimate(estimate)

    def publish_current(self):
        self._publish(self.estimator.estimate, self.estimator.stddev)

    def _publish(self, value: float, stddev: float) -> None:
        self._publish_mass(encode_float64(value))
        self._publish_stddev(encode_float64(stddev))


def main(args=None):
    return run(MassNode, 'mass_node', args)


if __name__ == '__main__':
    sys.exit(main())

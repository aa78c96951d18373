"""``cg_node``: online estimate of the CG's distance to the front axle (a), rear axle (b), height (h).

Subscribes (best effort, relative names, remappable):

* ``mass``         (std_msgs/Float64, kg) - from mass_node; nothing is published before it
* ``mass/stddev``  (std_msgs/Float64, kg) - from mass_node, optional: a's and h's
  published stddevs carry the mass's uncertainty (the latest one received)
* ``velocity``     (geometry_msgs/TwistStamped, ``twist.linear.x``, m/s)
* ``wheel_torque`` (sensor_msgs/JointState, ``effort``, N m)
* ``wheel_speed``  (sensor_msgs/JointState, ``velocity``, rad/s)
* ``imu``          (sensor_msgs/Imu, ``linear_acceleration.x``, m/s^2) - drives the filter

Publishes (reliable): ``cg/front_axle_distance``, ``cg/rear_axle_distance`` and
``cg/height`` (std_msgs/Float64, m), one each per ``imu`` message once a mass
has arrived (the height is its prior ``cg_height`` until the load transfer has
been seen both ways); ``/diagnostics`` at 1 Hz, with the learned tyre values
(rolling radius per axle, slip-stiffness scale, each with its spread). Service
``~/reset``.
"""
import math
import sys
import time

from geometry_msgs.msg import TwistStamped
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64

from ..estimators import CGEstimator
from ..offline.cdr import encode_float64
from .node_common import OUTPUT_QOS, EstimatorNode, raw_publisher, run

NO_MASS_WARN_AFTER = 2.0      # s (wall) of IMU input without a mass before the one warning


class CGNode(EstimatorNode):
    """CG position and height from slip-based axle loads, given the mass estimate.

    Thin shell around :class:`~reckf_ros.estimators.CGEstimator` and
    :class:`~reckf_ros.nodes.conversions.MessageFeeder`; see :mod:`reckf_ros.nodes.node_common`.
    The module doc is what ``--help`` prints (:mod:`reckf_ros.nodes.cli`).
    """

    def __init__(self, **kwargs):
        super().__init__('cg_node', CGEstimator, **kwargs)
        self.front_pub = self.create_publisher(Float64, 'cg/front_axle_distance', OUTPUT_QOS)
        self.rear_pub = self.create_publisher(Float64, 'cg/rear_axle_distance', OUTPUT_QOS)
        self.height_pub = self.create_publisher(Float64, 'cg/height', OUTPUT_QOS)
        self.front_stddev_pub = self.create_publisher(Float64, 'cg/front_axle_distance/stddev',
                                                      OUTPUT_QOS)
        self.height_stddev_pub = self.create_publisher(Float64, 'cg/height/stddev', OUTPUT_QOS)
        self._raw = tuple(raw_publisher(p) for p in (
            self.front_pub, self.front_stddev_pub, self.rear_pub, self.height_pub,
            self.height_stddev_pub))
        self._no_mass_since = None
        self._no_mass_warned = False
        self.subscribe(Float64, 'mass', self.mass_callback)
        self.subscribe(Float64, 'mass/stddev', self.mass_stddev_callback)
        self.subscribe(TwistStamped, 'velocity', self.velocity_callback)
        self.subscribe(JointState, 'wheel_torque', self.wheel_torque_callback)
        self.subscribe(JointState, 'wheel_speed', self.wheel_speed_callback)
        self.subscribe(Imu, 'imu', self.imu_callback)
        self.get_logger().info(
            f'estimating the CG with {self.estimator.algorithm}, starting from a = '
            f'{self.estimator.estimate:.3f} m; joints {self.estimator.params["wheel_joints"]}')

    def mass_callback(self, msg, t=math.nan):
        self.feeder.mass(msg)

    def mass_stddev_callback(self, msg, t=math.nan):
        self.feeder.mass_stddev(msg)

    def imu_callback(self, msg, t=None):
        estimate = self.feeder.imu(msg, t)
        if estimate is None:          # no mass yet, or inside a filter_rate period
            if self.estimator.mass is None:
                self._wait_for_mass()
            return
        self._publish(estimate.value, estimate.stddev)
        self.note_estimate(estimate)

    def _wait_for_mass(self) -> None:
        """Warn once, and only when IMU messages have come for ``NO_MASS_WARN_AFTER``
        seconds without a mass (at the start of a replay mass_node's first answer is
        a few ms behind: no warning)."""
        now = time.monotonic()
        if self._no_mass_since is None:
            self._no_mass_since = now
        elif not self._no_mass_warned and now - self._no_mass_since > NO_MASS_WARN_AFTER:
            self._no_mass_warned = True
            self.get_logger().warning(
                f"no 'mass' message for {now - self._no_mass_since:.0f} s of IMU input: "
                'no CG estimate until mass_node publishes one')

    def publish_current(self):
        if self.estimator.mass is not None:
            self._publish(self.estimator.estimate, self.estimator.stddev)

    def _publish(self, a: float, a_stddev: float) -> None:
        est = self.estimator
        front, front_stddev, rear, height, height_stddev = self._raw
        front(encode_float64(a))
        front_stddev(encode_float64(a_stddev))
        rear(encode_float64(est.rear_axle_distance))
        height(encode_float64(est.height))
        height_stddev(encode_float64(est.height_stddev))


def main(args=None):
    return run(CGNode, 'cg_node', args)


if __name__ == '__main__':
    sys.exit(main())

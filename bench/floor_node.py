"""The rclpy + Fast DDS floor of a node: the I/O of mass_node or cg_node, no estimator.

    python bench/floor_node.py mass_node|cg_node [ANSWER_EVERY]

Started by ``bench_nodes.py --floor`` in place of the real node, under its
name: it subscribes to the same inputs (raw, with the nodes' QoS), and on
every ``ANSWER_EVERY``-th IMU message (the real nodes' ``filter_rate``
period) publishes one pre-encoded Float64 on each of the real
node's output topics (2 for mass_node, 5 for cg_node), spun by the
EventsExecutor as the nodes are (:func:`reckf_ros.nodes.spinning.spin`). What
the bench measures for it is what rclpy and Fast DDS cost with nothing to
compute: the nodes' CPU, latency and RSS slope against it are theirs.
"""
from __future__ import annotations

import struct
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

OUTPUTS = {'mass_node': ('mass', 'mass/stddev'),
           'cg_node': ('cg/front_axle_distance', 'cg/front_axle_distance/stddev',
                       'cg/rear_axle_distance', 'cg/height', 'cg/height/stddev')}
INPUTS = ('imu', 'velocity', 'wheel_torque', 'wheel_speed')


def main(argv) -> int:
    name, every = argv[1], int(argv[2]) if len(argv) > 2 else 1
    import rclpy
    from geometry_msgs.msg import TwistStamped
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Float64

    from reckf_ros.nodes.node_common import INPUT_QOS, OUTPUT_QOS
    from reckf_ros.nodes.spinning import make_executor, spin
    rclpy.init(args=argv)
    node = rclpy.create_node(name)
    handles = [node.create_publisher(Float64, t, OUTPUT_QOS).handle
               for t in OUTPUTS[name]]
    raw = b'\x00\x01\x00\x00' + struct.pack('<d', 0.0)     # CDR header + one double
    count = [0]

    def on_imu(_msg):
        count[0] += 1
        if count[0] % every == 0:
            for h in handles:
                h.publish_raw(raw)
    types = {'imu': Imu, 'velocity': TwistStamped, 'wheel_torque': JointState,
             'wheel_speed': JointState}
    subs = [node.create_subscription(types[t], t, on_imu if t == 'imu' else (lambda _m: None),
                                     INPUT_QOS, raw=True) for t in INPUTS]
    if name == 'cg_node':
        subs += [node.create_subscription(Float64, t, lambda _m: None, INPUT_QOS, raw=True)
                 for t in ('mass', 'mass/stddev')]
    try:
        spin(node, make_executor('events'))
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv))

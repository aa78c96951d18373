"""estimate's output bags are written with a typestore of their six types alone.

It must give the same message definitions and RIHS01 type hashes as the
ROS 2 Jazzy store (what ``ros2 bag play`` and Foxglove read from the bag's
metadata), and the bytes it serializes must equal the Jazzy store's.
"""
import pytest

from reckf_ros.offline.bag_io import OUTPUT_MSGS, output_typestore, typestore
from reckf_ros.offline.estimate import OUTPUT_TOPICS


@pytest.mark.parametrize('msgtype', sorted(OUTPUT_MSGS))
def test_same_definition_and_hash_as_jazzy(msgtype):
    small, jazzy = output_typestore(), typestore()
    assert small.generate_msgdef(msgtype) == jazzy.generate_msgdef(msgtype)
    assert small.hash_rihs01(msgtype) == jazzy.hash_rihs01(msgtype)


def test_covers_every_output_topic():
    assert set(OUTPUT_TOPICS.values()) <= set(OUTPUT_MSGS)


def test_same_bytes_as_jazzy():
    small, jazzy = output_typestore(), typestore()

    def diag(ts):
        t = ts.types
        kv = t['diagnostic_msgs/msg/KeyValue'](key='estimate', value='1234.5')
        st = t['diagnostic_msgs/msg/DiagnosticStatus'](level=1, name='mass_node: mass',
                                                       message='not converged',
                                                       hardware_id='', values=[kv])
        hdr = t['std_msgs/msg/Header'](stamp=t['builtin_interfaces/msg/Time'](sec=3, nanosec=7),
                                       frame_id='')
        msg = t['diagnostic_msgs/msg/DiagnosticArray'](header=hdr, status=[st])
        return bytes(ts.serialize_cdr(msg, 'diagnostic_msgs/msg/DiagnosticArray'))

    assert diag(small) == diag(jazzy)
    f = 'std_msgs/msg/Float64'
    assert (bytes(small.serialize_cdr(small.types[f](data=1.5), f))
            == bytes(jazzy.serialize_cdr(jazzy.types[f](data=1.5), f)))

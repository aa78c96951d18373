"""The live bench's bookkeeping (bench/bench_nodes.py), without nodes."""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'bench'))

import bench_nodes  # noqa: E402


def test_answers_unlike_offline_are_matched_to_the_next_answered_imu_message():
    """With filter_rate one IMU message in ten is answered. An answer whose value
    differs from the offline run goes to the next answered message, not the next
    IMU message: the other way the latency grew by nine periods per such answer
    (the 10 min soak's 212 s median)."""
    want = [None] * 30
    for k in (9, 19, 29):
        want[k] = float(k)
    sent = [k * 1_000_000 for k in range(30)]                  # ns
    received = [(sent[k] + 500_000, -1.0) for k in (9, 19, 29)]
    fig = bench_nodes.node_figures(received, want, sent, 0, True)
    assert fig['latency_us_median'] == 500.0 and fig['latency_us_max'] == 500.0
    assert fig['dropped'] == 0 and fig['equal_to_offline'] == 0


def test_the_floor_node_publishes_what_the_nodes_publish():
    """bench_nodes.py --floor stands floor_node.py in for the nodes: the same output
    topics (the publishes are a third of a node's cost at 100 Hz)."""
    import re
    import floor_node
    top = Path(__file__).resolve().parents[1] / 'reckf_ros' / 'nodes'
    for name in ('mass_node', 'cg_node'):
        source = (top / f'{name}.py').read_text()
        topics = re.findall(r"create_publisher\(Float64, '([^']+)'", source)
        assert sorted(topics) == sorted(floor_node.OUTPUTS[name]), name

"""The nodes' reorder window (reckf_ros.nodes.reorder), without ROS.

A delivery shuffled within the window, handed through the buffer into the
offline replay, gives the trace of the replay fed in log-time order: the
same numbers, to the digit. A message later than the window is refused and
counted; a stamp far back is a restart, not a late message.
"""
import random

import numpy as np
import pytest

from conftest import protocol_params
from reckf_ros.nodes.reorder import TIE_ORDER, ReorderBuffer, tie_ordered
from reckf_ros.offline.replay import Replay

WINDOW = 0.05          # s


def stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def inputs(messages) -> list:
    return [m for m in messages if m.topic in TIE_ORDER]


def shuffled(messages, window: float, seed: int) -> list:
    """Arrival order: each message delayed by up to ``window`` (one topic's
    messages stay in their order, as one publisher's do over DDS)."""
    rng = random.Random(seed)
    last: dict = {}
    arrivals = []
    for k, m in enumerate(messages):
        arrive = max(m.t_ns + rng.uniform(0.0, window * 0.9e9), last.get(m.topic, 0.0))
        last[m.topic] = arrive
        arrivals.append((arrive, k, m))
    return [m for _a, _k, m in sorted(arrivals)]


def trace_columns(result):
    return {name: (tr.t, tr.value, tr.stddev) for name, tr in
            (('mass', result.mass), ('cg', result.cg))}


def run_replay(path, messages, window=None, seed=0):
    replay = Replay(protocol_params(path, 'mass_node'), protocol_params(path, 'cg_node'))
    if window is None:
        for m in messages:
            replay.feed('/' + m.topic, m.t_ns, m.msg)
        return replay.finish(), None
    buffer = ReorderBuffer(TIE_ORDER, window, 500,
                           lambda i, m: replay.feed('/' + m.topic, m.t_ns, m.msg))
    index = {name: i for i, name in enumerate(TIE_ORDER)}
    order = shuffled(messages, window, seed)
    assert [m.t_ns for m in order] != [m.t_ns for m in messages]      # really shuffled
    for m in order:
        assert buffer.push(index[m.topic], stamp_ns(m.msg), m)
    buffer.flush()
    return replay.finish(), buffer


@pytest.mark.parametrize('seed', [0, 1])
def test_shuffled_delivery_gives_the_offline_trace(bag, seed):
    path, messages = bag('acceleration')
    msgs = inputs(messages)
    offline, _ = run_replay(path, msgs)
    live, buffer = run_replay(path, msgs, WINDOW, seed)
    assert sum(buffer.late) == sum(buffer.out_of_order) == buffer.forced == 0
    want, got = trace_columns(offline), trace_columns(live)
    for name in want:
        for a, b in zip(want[name], got[name]):
            np.testing.assert_array_equal(a, b)
    assert live.mass_estimator.rejected == offline.mass_estimator.rejected


def _buffer(window=0.01, max_messages=100, topics=TIE_ORDER):
    out = []
    buf = ReorderBuffer(topics, window, max_messages, lambda i, m: out.append(m))
    return buf, out


MS = 1_000_000


def test_in_order_goes_straight_on():
    buf, out = _buffer()
    for k in range(5):
        for i in range(4):
            assert buf.push(i, k * MS, (k, i))
    assert len(buf) <= 4
    buf.flush()
    assert out == [(k, i) for k in range(5) for i in range(4)]


def test_a_message_later_than_the_window_is_refused_and_counted():
    buf, out = _buffer(window=0.005)
    imu, torque = TIE_ORDER.index('imu'), TIE_ORDER.index('wheel_torque')
    buf.push(torque, 0, 'tq0')
    for k in range(1, 20):
        buf.push(imu, k * MS, f'imu{k}')       # the torque stops: stale after 5 ms
    assert 'imu10' in out                      # not held back by the silent topic
    assert buf.push(torque, 3 * MS, 'tq3') is False       # 16 ms late
    assert buf.late[torque] == 1 and 'tq3' not in out
    assert buf.push(torque, 16 * MS, 'tq16')              # behind, inside the window
    assert buf.out_of_order[torque] == 1 and out[-1] == 'tq16'
    buf.flush()
    assert out == ['tq0'] + [f'imu{k}' for k in range(1, 20)] + ['tq16']


def test_held_until_every_live_topic_caught_up():
    buf, out = _buffer(window=1.0, topics=('imu', 'wheel_speed'))
    imu, speed = 0, 1
    for k in range(3):
        buf.push(imu, k * MS, f'imu{k}')
        buf.push(speed, k * MS, f'ws{k}')
    buf.push(imu, 4 * MS, 'imu4')              # speed's next (3 ms) still to come
    assert 'imu4' not in out
    buf.push(speed, 3 * MS, 'ws3')
    assert out[-2:] == ['ws3', 'imu4']


def test_count_bound_and_restart():
    buf, out = _buffer(window=10.0, max_messages=3, topics=('imu', 'velocity'))
    imu, vel = 0, 1
    buf.push(vel, 0, 'v0')
    for k in range(1, 6):
        buf.push(imu, k * MS, f'imu{k}')       # velocity silent: held, 3 at most
    assert len(buf) == 3 and buf.forced == 2
    buf.push(imu, 6 * MS - 5 * 10**9, 'back')  # 5 s back: a restart (bag looped)
    assert buf.restarts == 1 and buf.late == [0, 0]
    buf.flush()
    assert out == ['v0'] + [f'imu{k}' for k in range(1, 6)] + ['back']


def test_tie_order():
    assert tie_ordered(['wheel_speed', 'imu', 'mass', 'velocity']) == \
        ['imu', 'velocity', 'wheel_speed', 'mass']

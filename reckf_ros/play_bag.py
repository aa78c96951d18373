"""``play_bag BAG [--rate R] [--loop] [--clock]``: replay a rosbag2 directory without rosbag2.

Extra options: ``--wait S`` (bound of the wait for subscribers, default 2),
``--expect TOPIC=N`` (wait until TOPIC has N matched subscriptions),
``--delay S`` (sleep before playing, as ``ros2 bag play --delay``).

Publishes every recorded topic (type from the bag, message class imported
from its ROS package, e.g. ``sensor_msgs/msg/Imu`` -> ``sensor_msgs.msg.Imu``)
with the recorded timing: message k goes out at wall time
``start + (t_k - t_0) / rate``. The bytes are the recorded CDR, published as
they are (``Publisher.publish(bytes)``), so nothing is re-encoded. With
``--clock``, ``/clock`` (rosgraph_msgs/Clock) carries the bag time, before
each message and at least every 20 ms in between, for nodes run with
``use_sim_time:=true``. ``--loop`` starts again at the end. Ctrl-C (SIGINT)
stops cleanly, exit code 0.

Publishers are RELIABLE, depth 100 (a reliable publisher serves reliable and
best-effort subscribers alike). Before the first message the player waits,
at most ``--wait`` seconds (default 2), until every topic that has
subscribers in the graph is matched and the matches have settled (0.3 s), so
the first messages are not lost to discovery.

Bags are read with the pure-Python ``rosbags`` library
(:func:`reckf_ros.bag_io.read_raw` when present).
"""
from __future__ import annotations

import argparse
import importlib
import sys
import time
from pathlib import Path

CLOCK_PERIOD = 0.02          # s of wall time between two /clock messages while waiting


def read_raw(bag_dir):
    """``(topic, msgtype, t_ns, raw)`` in log-time order."""
    try:
        from .bag_io import read_raw as _read_raw
    except ImportError:       # the shared reader is optional: rosbags directly
        _read_raw = None
    if _read_raw is not None:
        yield from _read_raw(bag_dir)
        return
    from rosbags.rosbag2 import Reader
    with Reader(Path(bag_dir)) as reader:
        for con, t_ns, raw in reader.messages():
            yield con.topic, con.msgtype, int(t_ns), bytes(raw)


def message_class(msgtype: str):
    """``'sensor_msgs/msg/Imu'`` -> ``sensor_msgs.msg.Imu`` (no rosidl_runtime_py needed)."""
    parts = msgtype.split('/')
    if len(parts) == 2:                       # 'sensor_msgs/Imu'
        parts = [parts[0], 'msg', parts[1]]
    if len(parts) != 3:
        raise ValueError(f'not a ROS 2 message type: {msgtype!r}')
    package, kind, name = parts
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


def parse_args(argv=None):
    p = argparse.ArgumentParser(prog='play_bag', description=__doc__.split('\n\n')[0])
    p.add_argument('bag', help='rosbag2 directory (with metadata.yaml)')
    p.add_argument('--rate', type=float, default=1.0, help='playback speed factor (default 1)')
    p.add_argument('--loop', action='store_true', help='start again at the end')
    p.add_argument('--clock', action='store_true', help='publish /clock with the bag time')
    p.add_argument('--wait', type=float, default=2.0,
                   help='seconds to wait at most for subscribers to match (default 2)')
    p.add_argument('--expect', action='append', default=[], metavar='TOPIC=N',
                   help='before playing, wait (at most --wait s) until TOPIC has N matched '
                        'subscriptions (repeatable); for scripts that know their graph')
    p.add_argument('--delay', type=float, default=0.0,
                   help='seconds to sleep before playing (each loop), as ros2 bag play -d')
    args = p.parse_args(argv)
    expect = {}
    for item in args.expect:
        topic, sep, count = item.rpartition('=')
        if not sep or not topic or not count.isdigit():
            p.error(f'--expect wants TOPIC=N, got {item!r}')
        expect[topic if topic.startswith('/') else '/' + topic] = int(count)
    args.expect = expect
    if args.delay < 0.0 or args.wait < 0.0:
        p.error('--delay and --wait must be >= 0')
    if not args.rate > 0.0:
        p.error('--rate must be > 0')
    if not (Path(args.bag) / 'metadata.yaml').exists():
        p.error(f'{args.bag}: not a rosbag2 directory (no metadata.yaml)')
    return args


class Player:
    """Publishers for a bag's topics, and the timed loop that feeds them."""

    def __init__(self, node, bag_dir, rate=1.0, clock=False):
        from rclpy.qos import QoSProfile
        self.node, self.bag_dir, self.rate = node, bag_dir, rate
        self.publishers = {}
        qos = QoSProfile(depth=100)
        for topic, msgtype in self.topic_types().items():
            try:
                self.publishers[topic] = node.create_publisher(message_class(msgtype), topic, qos)
            except (ImportError, AttributeError, ValueError) as err:
                node.get_logger().warning(
                    f'{topic}: type {msgtype} not available, skipped ({err})')
        self.clock_pub = None
        if clock:
            from rosgraph_msgs.msg import Clock
            self.clock_pub = node.create_publisher(Clock, '/clock', QoSProfile(depth=10))
        self.published = 0

    def topic_types(self) -> dict:
        try:
            from .bag_io import topic_types
            return dict(topic_types(self.bag_dir))
        except ImportError:
            from rosbags.rosbag2 import Reader
            with Reader(Path(self.bag_dir)) as reader:
                return {c.topic: c.msgtype for c in reader.connections}

    def wait_for_subscribers(self, timeout: float, expect=None, settle: float = 0.3) -> bool:
        """Bounded wait before playing; True when the condition was met.

        With ``expect`` ({topic: n}): until each of those topics has n matched
        subscriptions. Without: until every topic that has subscribers in the
        graph is matched, and has stayed so (same counts) for ``settle`` s.
        (The graph only shows the participants discovered so far; a script
        that knows who listens should say so with ``expect``.)
        """
        deadline = time.monotonic() + timeout
        stable_since, last = None, None
        while True:
            matched = {t: p.get_subscription_count() for t, p in self.publishers.items()}
            if expect:
                if all(matched.get(t, 0) >= n for t, n in expect.items()):
                    return True
            else:
                wanted = {t: self.node.count_subscribers(t) for t in self.publishers}
                ready = any(wanted.values()) and all(matched[t] >= n for t, n in wanted.items())
                if not ready or matched != last:
                    stable_since, last = (time.monotonic() if ready else None), matched
                elif time.monotonic() - stable_since >= settle:
                    return True
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.02)

    def publish_clock(self, t_ns: int) -> None:
        if self.clock_pub is None:
            return
        from rosgraph_msgs.msg import Clock
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(int(t_ns), 1_000_000_000)
        self.clock_pub.publish(msg)

    def play_once(self) -> None:
        start_wall = None
        t0 = None
        for topic, _msgtype, t_ns, raw in read_raw(self.bag_dir):
            pub = self.publishers.get(topic)
            if pub is None:
                continue
            if t0 is None:
                t0, start_wall = t_ns, time.monotonic()
            due = start_wall + (t_ns - t0) * 1e-9 / self.rate
            while True:
                left = due - time.monotonic()
                if left <= 0.0:
                    break
                step = min(left, CLOCK_PERIOD)
                time.sleep(step)
                if self.clock_pub is not None and left > step:
                    elapsed = (time.monotonic() - start_wall) * self.rate
                    self.publish_clock(t0 + int(elapsed * 1e9))
            self.publish_clock(t_ns)
            pub.publish(raw)
            self.published += 1


def main(args=None):
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from rclpy.utilities import remove_ros_args

    argv = sys.argv if args is None else ['play_bag', *args]
    opts = parse_args(remove_ros_args(argv)[1:])
    rclpy.init(args=argv)
    node = rclpy.create_node('play_bag')
    try:
        player = Player(node, opts.bag, rate=opts.rate, clock=opts.clock)
        node.get_logger().info(f'playing {opts.bag} ({len(player.publishers)} topics) '
                               f'at rate {opts.rate}{", looping" if opts.loop else ""}')
        unknown = sorted(set(opts.expect) - set(player.publishers))
        if unknown:
            node.get_logger().warning(f'--expect: the bag has no topic {unknown}')
        if not player.wait_for_subscribers(opts.wait, opts.expect) and opts.expect:
            node.get_logger().warning(f'--expect not met within {opts.wait} s; playing anyway')
        while True:
            if opts.delay:
                time.sleep(opts.delay)
            player.play_once()
            if not opts.loop or not rclpy.ok():
                break
        node.get_logger().info(f'done: {player.published} messages')
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())

"""``play_bag BAG [--rate R] [--loop] [--clock]``: replay a rosbag2 directory without rosbag2.

Extra options: ``--wait S`` (bound of the wait for subscribers, default 10;
``--wait 0`` plays at once, e.g. to a graph where no one subscribes),
``--expect TOPIC=N`` (wait until TOPIC has N matched subscriptions),
``--delay S`` (sleep before playing, as ``ros2 bag play --delay``).

Publishes every recorded topic (type from the bag, message class imported
from its ROS package, e.g. ``sensor_msgs/msg/Imu`` -> ``sensor_msgs.msg.Imu``)
with the recorded timing: message k goes out at wall time
``start + (t_k - t_0) / rate``. The bytes are the recorded CDR, published as
they are (``Publisher.publish(bytes)``), so nothing is re-encoded. With
``--clock``, ``/clock`` (rosgraph_msgs/Clock) carries the bag time, before
each message and at least every 20 ms in between, for nodes run with
``use_sim_time:=true``. ``--loop`` starts again at the end.

**Nothing lost at the start.** Before the first message the player waits,
at most ``--wait`` seconds, for the subscribers of the bag's inputs
(:func:`input_topics`: every topic but the ground truth, the estimators'
outputs and ROS's own): until at least one of them has a subscription
matched to its publisher, every subscription the graph shows on the bag's
topics has matched too, and the graph has stopped changing (:data:`SETTLE` s
without a new node, endpoint, subscription or match: time for the nodes
started alongside the first subscriber to match as well). A node that is
merely visible (the ros2 daemon, a node on other topics, a listener of the
ground truth) does not end the wait: a node started from a fresh process
is discovered 2-3 s after the player. The player logs what it waits for,
and on timeout the topics still unmatched or without a subscriber; then it
plays anyway. With ``--expect`` it waits for those counts instead; with
``--wait 0`` it does not wait.

**Nothing dropped by the publisher.** Publishers are RELIABLE (a reliable
publisher serves reliable and best-effort subscribers alike), KEEP_LAST with
a depth of :data:`HISTORY_S` s of that topic's recorded rate at the playback
rate (at least 100): a reliable subscriber that lags for less than that
loses nothing. At the end the player waits (at most :data:`ACK_TIMEOUT` s)
until every reliable subscriber has acknowledged every message before it
destroys its publishers: a publisher deleted with messages still in flight
takes them with it (the bag's last message, typically).

**Ctrl-C** (SIGINT, or SIGTERM) stops it with exit code 0 every time. rclpy's
own signal handler is not installed: it shuts the context down from another
thread, so a ``publish`` already under way could fail with ``RCLError:
publisher's context is invalid`` (the traceback and exit code 1 of a race
with the signal). Here the signal only raises ``KeyboardInterrupt`` in the
main thread between two Python instructions, never inside ``publish``; a
context shut down by anything else ends the playback as a shutdown, too.

Bags are read with the pure-Python ``rosbags`` library
(:func:`reckf_ros.offline.bag_io.read_raw` when present).
"""
from __future__ import annotations

import argparse
import importlib
import math
import sys
import time
from pathlib import Path

CLOCK_PERIOD = 0.02          # s of wall time between two /clock messages while waiting
SETTLE = 1.0                 # s the graph must stay unchanged before playing
HISTORY_S = 5.0              # s of a topic's traffic the publisher's history holds
MIN_DEPTH = 100
ACK_TIMEOUT = 5.0            # s the end of playback waits for reliable subscribers' acks
#: the estimators' output-only topics (spec, "Output topics"), never a replay's input
OUTPUTS = ('/mass/stddev', '/cg/front_axle_distance', '/cg/front_axle_distance/stddev',
           '/cg/rear_axle_distance', '/cg/height', '/cg/height/stddev', '/diagnostics')
ROS_TOPICS = ('/rosout', '/parameter_events', '/clock')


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


def input_topics(topics) -> list:
    """The bag's topics a consumer of the replay subscribes to, sorted.

    All but the ground truth (a topic with a ``*truth`` namespace, e.g.
    ``/ground_truth/mass``), the estimators' output-only topics (:data:`OUTPUTS`,
    under any namespace; ``mass`` stays an input: cg_node takes it) and ROS's
    own (:data:`ROS_TOPICS`).
    """
    def is_input(topic: str) -> bool:
        parts = topic.strip('/').split('/')
        return not (any(p.endswith('truth') for p in parts[:-1]) or topic in ROS_TOPICS
                    or any(('/' + '/'.join(parts)).endswith(o) for o in OUTPUTS))
    return sorted(t for t in topics if is_input(t))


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
    p.add_argument('--wait', type=float, default=10.0,
                   help='seconds to wait at most for a subscriber of the bag\'s inputs '
                        '(default 10; 0: play at once, whoever listens)')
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
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        self.node, self.bag_dir, self.rate = node, bag_dir, rate
        self.publishers = {}
        self.depths = {}
        rates = self.topic_rates()
        for topic, msgtype in self.topic_types().items():
            depth = max(MIN_DEPTH, math.ceil(rates.get(topic, 0.0) * rate * HISTORY_S))
            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                             reliability=ReliabilityPolicy.RELIABLE)
            try:
                self.publishers[topic] = node.create_publisher(message_class(msgtype), topic, qos)
                self.depths[topic] = depth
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

    def topic_rates(self) -> dict:
        """Recorded messages per second of bag time, per topic."""
        from rosbags.rosbag2 import Reader
        with Reader(Path(self.bag_dir)) as reader:
            seconds = max(reader.duration * 1e-9, 1e-3)
            out: dict = {}
            for c in reader.connections:
                out[c.topic] = out.get(c.topic, 0.0) + c.msgcount / seconds
        return out

    def graph(self) -> tuple[dict, dict, frozenset]:
        """({topic: subscriptions in the graph}, {topic: matched}, the graph's other nodes).

        A node counts once its endpoints are known too (it has a publisher in
        the graph: every node publishes ``/rosout``), so a node found without
        its subscriptions yet keeps the graph 'changing'.
        """
        wanted = {t: self.node.count_subscribers(t) for t in self.publishers}
        matched = {t: p.get_subscription_count() for t, p in self.publishers.items()}
        me = (self.node.get_name(), self.node.get_namespace())
        nodes = set()
        for name, ns in self.node.get_node_names_and_namespaces():
            if (name, ns) == me:
                continue
            try:
                known = bool(self.node.get_publisher_names_and_types_by_node(name, ns))
            except Exception:   # noqa: BLE001 - the node left the graph meanwhile
                known = False
            nodes.add((ns, name, known))
        return wanted, matched, frozenset(nodes)

    def wait_for_subscribers(self, timeout: float, expect=None, settle: float = SETTLE,
                             log=None) -> bool:
        """Bounded wait before playing; True when the condition was met.

        With ``expect`` ({topic: n}): until each of those topics has n matched
        subscriptions. Without: until at least one of the bag's
        :func:`input_topics` has a subscription matched to its publisher,
        every subscription the graph shows on the bag's topics has matched,
        and the graph (nodes, their endpoints, subscriptions, matches) has not
        changed for ``settle`` s. Other nodes, and subscriptions to other
        topics or to the ground truth, never end the wait.
        """
        start = time.monotonic()
        deadline = start + timeout
        last, changed = None, start
        inputs = input_topics(self.publishers) or sorted(self.publishers)
        announced = set()
        if log and not expect:
            log(f'waiting (at most {timeout:g} s) for a subscriber of the bag\'s inputs '
                f'{", ".join(inputs)} (--expect TOPIC=N names the subscribers, '
                f'--wait 0 plays at once)')
        while True:
            now = time.monotonic()
            if expect:
                matched = {t: p.get_subscription_count() for t, p in self.publishers.items()}
                pending = {t: (matched.get(t, 0), n) for t, n in expect.items()
                           if matched.get(t, 0) < n}
                if not pending:
                    return True
            else:
                state = self.graph()
                wanted, matched, nodes = state
                if state != last:
                    last, changed = state, now
                pending = {t: (matched[t], n) for t, n in wanted.items() if matched[t] < n}
                served = [t for t in inputs if matched.get(t, 0) >= 1]
                unknown = [n for n in nodes if not n[2]]
                if served and not pending and not unknown and now - changed >= settle:
                    return True
            if log and pending and set(pending) - announced:
                announced |= set(pending)
                log(f'waiting (at most {timeout:g} s) for the subscribers of '
                    f'{", ".join(sorted(pending))} to match')
            if now >= deadline:
                if log:
                    log(self._timeout_line(timeout, pending, None if expect else inputs))
                return False
            time.sleep(0.02)

    def _timeout_line(self, timeout, pending, inputs) -> str:
        """What was still missing when the wait ended at its bound."""
        parts = []
        if pending:
            parts.append('not matched within {:g} s: {}'.format(timeout, ', '.join(
                f'{t} ({m} of {n})' for t, (m, n) in sorted(pending.items()))))
        if inputs is not None:
            alone = [t for t in inputs if t not in pending
                     and not self.publishers[t].get_subscription_count()]
            if alone:
                parts.append(f'no subscriber within {timeout:g} s on {", ".join(alone)}')
        return '; '.join(parts or [f'graph still changing after {timeout:g} s']) + \
            '; playing anyway'

    def wait_for_acks(self, timeout: float = ACK_TIMEOUT) -> list:
        """Wait until every reliable subscriber acknowledged all; the topics not acked."""
        from rclpy.duration import Duration
        deadline = time.monotonic() + timeout
        late = []
        for topic, pub in sorted(self.publishers.items()):
            left = max(0.0, deadline - time.monotonic())
            if not pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                late.append(topic)
        return late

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


def _context_gone(node) -> bool:
    try:
        return not node.context.ok()
    except Exception:   # noqa: BLE001 - an invalid context is gone
        return True


def play(node, player, opts) -> None:
    """Wait for the graph, then play (and loop); returns at the end or on shutdown."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    log = node.get_logger()
    try:
        unknown = sorted(set(opts.expect) - set(player.publishers))
        if unknown:
            log.warning(f'--expect: the bag has no topic {unknown}')
        if not opts.wait:
            log.info('--wait 0: playing at once, for whoever subscribes')
        elif player.wait_for_subscribers(opts.wait, opts.expect, log=log.info):
            counts = {t: p.get_subscription_count() for t, p in player.publishers.items()}
            alone = [t for t in input_topics(counts) if not counts[t]]
            log.info('subscribers matched: ' + (', '.join(
                f'{t} ({n})' for t, n in sorted(counts.items()) if n) or 'none')
                + (f'; none on {", ".join(alone)}' if alone and not opts.expect else ''))
        elif opts.expect:
            log.warning(f'--expect not met within {opts.wait} s; playing anyway')
        while True:
            if opts.delay:
                time.sleep(opts.delay)
            player.play_once()
            if not opts.loop or not rclpy.ok(context=node.context):
                break
        late = player.wait_for_acks()
        if late:
            log.warning(f'not acknowledged within {ACK_TIMEOUT} s: {", ".join(late)}')
        log.info(f'done: {player.published} messages')
    except _rclpy.RCLError:
        # the context was shut down under us (e.g. by another handler): a shutdown
        if not _context_gone(node):
            raise
    except ExternalShutdownException:
        pass


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def main(args=None):
    import signal

    import rclpy
    from rclpy.signals import SignalHandlerOptions
    from rclpy.utilities import remove_ros_args

    argv = sys.argv if args is None else ['play_bag', *args]
    opts = parse_args(remove_ros_args(argv)[1:])
    # Python's KeyboardInterrupt only (see the module docstring): no rclpy handler
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGTERM, _interrupt)
    node = None
    try:
        node = rclpy.create_node('play_bag')
        player = Player(node, opts.bag, rate=opts.rate, clock=opts.clock)
        node.get_logger().info(f'playing {opts.bag} ({len(player.publishers)} topics) '
                               f'at rate {opts.rate}{", looping" if opts.loop else ""}')
        play(node, player, opts)
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)     # a second Ctrl-C: no traceback
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())

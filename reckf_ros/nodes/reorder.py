"""Inputs put back in stamp order before the estimator sees them (no ROS import).

An executor takes the messages of a node's subscriptions in an order of its
own: at 500 Hz and above, a torque sample stamped before an IMU sample could
reach the estimator after it, and the live estimate then differed from the
offline replay's, which feeds the bag in log-time order. :class:`ReorderBuffer`
holds each stamped input until nothing that sorts before it can still arrive,
and hands them on in the order of the key

.. math:: k = (t_\\text{stamp}, r_\\text{topic}, n_\\text{arrival})

where :math:`r` is the topic's place in the tie order (the order the
simulator and the replay use for equal stamps: imu, velocity, wheel_torque,
wheel_speed). Stamps are integer nanoseconds, so ties are exact.

When is the head :math:`(t, r)` safe to hand on? Messages of one topic come
in stamp order, and a topic's next stamp is at least its smallest stamp gap
seen so far, :math:`g_j`, after its last one, :math:`\\ell_j` (the watermark,
Eq. W1):

.. math:: h_j = \\ell_j + g_j, \\qquad
          \\text{safe} \\iff \\forall j:\\; (h_j, r_j) > (t, r)
          \\;\\lor\\; h_j < t_\\text{newest} - w

(:math:`g_j = 0` while unknown: then :math:`\\ell_j \\ge t` suffices; a topic
not heard yet may send anything from a window before the first stamp, until
a window after it). A topic
whose next message is overdue by more than the window :math:`w` in stamp
time (an optional input, a sensor that stopped) does not hold the others back. So at high rates an
input waits only until every live topic has caught up with it, not for the
window. Bounds: at most ``max_messages`` are held (the oldest is handed on
when one more arrives), and :meth:`flush` (the node calls it when nothing has
arrived for a window of wall time) hands on what is left.

A message that sorts before the last one handed on and is stamped more than
the window before the newest stamp is late: refused and counted
(``late[topic]``). One that sorts before it but inside the window (which
the watermark says cannot happen: a second publisher on a topic, a resent
message) goes on as it came, counted in ``out_of_order[topic]``. A stamp more than ``restart_after`` before it is a
restart of the stamp time (a looped bag, a simulator reset), not a late
message: what is held goes on, and the buffer starts afresh.
"""
from __future__ import annotations

import heapq
from typing import Any, Callable, Sequence

#: equal stamps go on in this order (that of the simulator's bags and the replay)
TIE_ORDER = ('imu', 'velocity', 'wheel_torque', 'wheel_speed')

_UNSEEN = -(1 << 62)        # ns: a stamp no topic has


def tie_ordered(topics: Sequence[str]) -> list[str]:
    """``topics`` sorted into :data:`TIE_ORDER` (unknown names after, as given)."""
    rank = {name: i for i, name in enumerate(TIE_ORDER)}
    return sorted(topics, key=lambda name: rank.get(name, len(TIE_ORDER)))


class ReorderBuffer:
    """Stamped inputs of several topics, handed on to ``sink`` in key order.

    Parameters
    ----------
    topics
        Input names in tie order (index = rank :math:`r`).
    window
        :math:`w`, s (> 0): how far the stamps may run ahead of a held message.
    max_messages
        At most this many held.
    sink
        ``sink(index, msg)``, called for each message handed on, in order.
    restart_after
        s: a stamp this much before the last handed on restarts the buffer.
    """

    def __init__(self, topics: Sequence[str], window: float, max_messages: int,
                 sink: Callable[[int, Any], None], restart_after: float = 1.0):
        self.topics = tuple(topics)
        self.sink = sink
        self.late = [0] * len(self.topics)      # refused, per topic
        self.out_of_order = [0] * len(self.topics)   # behind, inside the window: applied
        self.forced = 0                          # handed on by the count bound
        self.restarts = 0
        self.configure(window, max_messages, restart_after)
        self.reset()

    def configure(self, window: float, max_messages: int, restart_after: float = 1.0) -> None:
        """New bounds (kept messages stay held)."""
        self.window_ns = int(round(window * 1e9))
        self.max_messages = int(max_messages)
        self.restart_ns = int(round(restart_after * 1e9))

    def reset(self) -> None:
        """Forget the stamp history (held messages are dropped; call :meth:`flush` first)."""
        n = len(self.topics)
        self._heap: list = []
        self._seq = 0
        self._last = [_UNSEEN] * n               # l_j: newest stamp per topic, ns
        self._gap = [0] * n                      # g_j: smallest stamp step seen, ns
        self._seen = [False] * n
        self._newest = _UNSEEN
        self._first = _UNSEEN                    # the first stamp, ns
        self._out = (_UNSEEN, -1)                # key of the last handed on

    def __len__(self) -> int:
        return len(self._heap)

    def push(self, index: int, stamp_ns: int, msg) -> bool:
        """One arrived message; False when it is late (refused, counted)."""
        out_t, out_r = self._out
        if stamp_ns < out_t or (stamp_ns == out_t and index < out_r):
            if out_t - stamp_ns > self.restart_ns:
                self.flush()
                self.reset()
                self.restarts += 1
            elif self._newest - stamp_ns <= self.window_ns:
                # behind what went on, yet inside the window: a topic broke its own
                # order or rate (a second publisher, a resend); on as it came
                self.out_of_order[index] += 1
                self.sink(index, msg)
                return True
            else:
                self.late[index] += 1
                return False
        if self._newest == _UNSEEN:
            # a topic not heard yet may still send anything from a window before the
            # first stamp on, until it has been silent for a window like any other
            self._last = [stamp_ns - self.window_ns - 1] * len(self._last)
            self._first = stamp_ns
        last = self._last[index]
        if not self._seen[index]:
            self._seen[index] = True
            self._last[index] = stamp_ns
        elif stamp_ns > last:
            step = stamp_ns - last
            gap = self._gap[index]
            if gap == 0 or step < gap:
                self._gap[index] = step
            self._last[index] = stamp_ns
        if stamp_ns > self._newest:
            self._newest = stamp_ns
        heap = self._heap
        if not heap and self._safe(stamp_ns, index):
            self._out = (stamp_ns, index)        # the usual case: straight on
            self.sink(index, msg)
            return True
        self._seq += 1
        heapq.heappush(heap, (stamp_ns, index, self._seq, msg))
        self._drain()
        return True

    def _safe(self, t: int, r: int) -> bool:
        """Eq. (W1): no live topic can still send something that sorts before (t, r)."""
        stale = self._newest - self.window_ns
        gaps, seen = self._gap, self._seen
        first_stale = self._first < stale
        for j, last in enumerate(self._last):
            if j == r:
                continue
            h = last + gaps[j]
            if h > t or (h == t and (gaps[j] == 0 or j > r)):
                continue
            if h < stale if seen[j] else first_stale:
                continue                      # overdue by more than a window
            return False
        return True

    def _drain(self) -> None:
        heap = self._heap
        while heap:
            t, r = heap[0][0], heap[0][1]
            if len(heap) > self.max_messages:
                self.forced += 1
            elif not self._safe(t, r):
                return
            item = heapq.heappop(heap)
            self._out = (t, r)
            self.sink(r, item[3])

    def flush(self) -> int:
        """Hand on everything held, in order; how many."""
        heap = self._heap
        n = len(heap)
        while heap:
            t, r, _seq, msg = heapq.heappop(heap)
            self._out = (t, r)
            self.sink(r, msg)
        return n


__all__ = ['ReorderBuffer', 'TIE_ORDER', 'tie_ordered']

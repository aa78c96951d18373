"""The ``executor`` parameter: both executors answer, reset under load, stop on Ctrl-C.

mass_node runs as a process (``-p executor:=events`` or ``single_threaded``)
while the test feeds it a bag's messages at about 1 kHz of IMU messages; it
calls ``~/reset`` in the middle of that (every call answered, success), then
sends SIGINT under load: exit 0, no traceback (rclpy #1644: a crash when
entities an EventsExecutor holds are destroyed; #1641: a task that raises).
"""
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import sigint_as_from_a_terminal

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize('executor', ['events', 'single_threaded'])
def test_reset_and_ctrl_c_under_1_khz_load(ros, bag, executor):
    from rclpy.node import Node
    from rclpy.qos import QoSProfile
    from geometry_msgs.msg import TwistStamped
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Float64
    from std_srvs.srv import Trigger
    _path, messages = bag('acceleration')
    types = {'wheel_torque': JointState, 'wheel_speed': JointState,
             'velocity': TwistStamped, 'imu': Imu}
    proc = subprocess.Popen([sys.executable, '-m', 'reckf_ros.nodes.mass_node', '--ros-args',
                             '-p', f'executor:={executor}'], cwd=REPO, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            preexec_fn=sigint_as_from_a_terminal)
    try:
        driver = ros.node(Node, 'executor_driver')
        pubs = {t: driver.create_publisher(ty, t, QoSProfile(depth=1000))
                for t, ty in types.items()}
        answers = []
        driver.create_subscription(Float64, 'mass', lambda m: answers.append(m.data),
                                   QoSProfile(depth=10000))
        client = driver.create_client(Trigger, '/mass_node/reset')
        ros.wait(lambda: all(p.get_subscription_count() >= 1 for p in pubs.values())
                 and client.service_is_ready(), 20.0, 'mass_node discovered')
        feed = [m for m in messages if m.topic in types]
        n_imu = sum(1 for m in feed if m.topic == 'imu')
        resets, pending = [], []
        t0 = time.monotonic()
        k = 0
        for m in feed:                               # IMU messages at about 1 kHz
            if m.topic == 'imu':
                k += 1
                while time.monotonic() - t0 < k * 1e-3:
                    ros.executor.spin_once(timeout_sec=0.0)
                if k % 300 == 0:
                    pending.append(client.call_async(Trigger.Request()))
            pubs[m.topic].publish(m.raw)
        ros.wait(lambda: all(f.done() for f in pending), 60.0, 'reset answers')
        resets = [f.result() for f in pending]
        assert resets and all(r.success for r in resets)
        # answered until the queue is worked off (a node slower than 1 kHz on a loaded
        # machine drops some: bench_nodes measures that, this test the plumbing)
        seen = {'n': -1, 'since': time.monotonic()}

        def quiet():
            if len(answers) != seen['n']:
                seen['n'], seen['since'] = len(answers), time.monotonic()
            return time.monotonic() - seen['since'] > 1.0
        ros.wait(quiet, 60.0, 'mass answers to stop coming')
        assert answers and all(a == a for a in answers)
        # Ctrl-C while it is busy: a second burst, interrupted
        for m in feed[:2000]:
            pubs[m.topic].publish(m.raw)
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=5)
    assert proc.returncode == 0, out
    assert 'Traceback' not in out, out


def test_executor_is_read_at_start_only(ros):
    from rclpy.parameter import Parameter
    from reckf_ros.nodes.mass_node import MassNode
    node = ros.node(MassNode, parameter_overrides=[Parameter('executor', value='single_threaded')])
    assert node.executor_name == 'single_threaded'
    result = node.set_parameters([Parameter('executor', value='events')])[0]
    assert not result.successful and 'start' in result.reason
    result = node.set_parameters([Parameter('executor', value='fast')])[0]
    assert not result.successful and 'one of' in result.reason


_DEFERRAL_SCRIPT = r'''
import os, signal, sys
from reckf_ros.nodes import node_common, spinning

class Context:
    def __init__(self): self.up = True
    def ok(self): return self.up

class Node:
    context = Context()

class FakeEvents:
    """An EventsExecutor stand-in: its slice runs a Python callback from 'C++', and a
    Ctrl-C arrives in the middle of it (rclpy's handler would shut the context)."""
    def add_node(self, node): pass
    def remove_node(self, node): print('removed')
    def spin_until_future_complete(self, future, timeout):
        os.kill(os.getpid(), signal.SIGINT)
        for _ in range(100000):          # the callback: a KeyboardInterrupt would cut it
            pass
        print('callback done')
        Node.context.up = False

node_common._one_sigint()
spinning.spin(Node(), FakeEvents())
print('stopped, pending', spinning.sigint_pending())
'''


def test_ctrl_c_inside_an_events_slice_is_raised_after_it():
    """spinning.sigint_deferred: a SIGINT during an EventsExecutor slice lets the
    Python the slice runs finish (an entity update cut short by KeyboardInterrupt
    is the abort at exit inferred in NOTES.md), then stops the spin as before."""
    out = subprocess.run([sys.executable, '-c', _DEFERRAL_SCRIPT], capture_output=True,
                         text=True, timeout=60, cwd=REPO)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ['callback', 'done', 'removed', 'stopped,', 'pending', 'True']

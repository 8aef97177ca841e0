"""node_main.run: how a node's spin ends becomes its exit code (in this process, on the
test's own domain, localhost-only discovery)."""
import os
import select
import signal
import subprocess
import sys
import threading
import time

import pytest
import rclpy
import rclpy.node

from nmr_msgs_util.errors import Completed, FatalError, NmrError
from nmr_msgs_util.node_main import ends_run, run, spin

ARGV = ['node_main_test', '--ros-args', '-r', '__ns:=/node_main_test']


@pytest.fixture(autouse=True)
def own_domain(domain_id, monkeypatch):
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domain_id))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    monkeypatch.delenv('ROS_LOCALHOST_ONLY', raising=False)


class Node(rclpy.node.Node):
    made = []  # every Node, to look at after run() has torn it down

    def __init__(self):
        super().__init__('probe')
        self.closed = 0
        Node.made.append(self)

    def close(self):
        self.closed += 1


def signal_mid_spin(sig):
    """A body that sends itself ``sig`` once it spins, then spins as the default body does."""
    def body(node, signals):
        # a wall-clock thread: a sim-time node's timer never fires without /clock
        threading.Timer(0.05, os.kill, (os.getpid(), sig)).start()
        started = time.monotonic()
        node.executor_kind = type(spin(node, signals)).__name__
        assert time.monotonic() - started < 1.0  # seen within POLL_S, not missed
        node.spun = signals[:]
        node.context_ok_after_signal = rclpy.ok()
    return body


@pytest.mark.parametrize('sim_time', [False, True])
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_a_signal_ends_the_spin_with_the_context_still_valid(sig, sim_time):
    """node_main.spin's events executor, in real time and on sim time (a sim-time timer never
    fires without /clock: the signal comes from a wall-clock thread)."""
    handlers_before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    argv = ARGV + ['-p', f'use_sim_time:={str(sim_time).lower()}']
    assert run(argv, Node, signal_mid_spin(sig)) == 0
    node = Node.made[-1]
    assert node.executor_kind == 'EventsExecutor'
    assert node.spun == [sig] and node.closed == 1
    assert node.context_ok_after_signal  # close() can still publish: a last zero command, a bag's backlog
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == handlers_before
    assert not rclpy.ok()


def test_an_unexpected_error_propagates_after_a_clean_teardown():
    def fail(node, signals):
        raise RuntimeError('a real failure')
    with pytest.raises(RuntimeError, match='a real failure'):
        run(ARGV, Node, fail)
    assert not rclpy.ok()  # shut down all the same


def test_nmr_error_is_exit_code_2(capsys):
    def bad(node, signals):
        raise NmrError('bad input\nsecond line')
    assert run(ARGV, Node, bad) == 2
    assert capsys.readouterr().err.strip().startswith('error: bad input')


HOLDS_THE_GIL = r"""
import re, sys
from nmr_msgs_util.exit_timer import exit_after
with exit_after(0.5, int(sys.argv[1])):
    re.match(r'(a+)+$', 'a' * 60 + 'b')  # a C call that holds the GIL for ages, as a deadlocked destroy_node
"""


@pytest.mark.parametrize('code', [0, 2])
def test_a_teardown_that_hangs_holding_the_gil_exits_with_the_run_code(code):
    """Fast DDS can deadlock in destroy_node while rclpy holds the GIL: a Python timer thread
    never runs then (a controller hung until SIGABRT); the exit timer does."""
    started = time.monotonic()
    done = subprocess.run([sys.executable, '-c', HOLDS_THE_GIL, str(code)], capture_output=True, text=True,
                          timeout=30)
    assert done.returncode == code, done.stderr
    assert time.monotonic() - started < 10.0
    assert 'Timeout' in done.stderr and 'line 5' in done.stderr  # the stack of where it hung, for the log


def test_the_exit_timer_is_disarmed_when_the_block_ends():
    done = subprocess.run([sys.executable, '-c',
                           'import time\nfrom nmr_msgs_util.exit_timer import exit_after\n'
                           'with exit_after(0.3, 3):\n    pass\ntime.sleep(1.0)\nprint("still here")'],
                          capture_output=True, text=True, timeout=30)
    assert (done.returncode, done.stdout.strip(), done.stderr) == (0, 'still here', '')


LISTENER = r"""
import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node('flush_listener')
# transient-local, as the recorder: a sample sent before this side matched the writer still arrives
qos = QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL)
node.create_subscription(String, 'flush_probe', lambda m: print(m.data, flush=True), qos)
rclpy.spin(node)
"""


def _line(stream, timeout: float = 20.0) -> str:
    ready, _, _ = select.select([stream], [], [], timeout)
    return stream.readline().strip() if ready else '(nothing within the timeout)'


def test_flush_waits_for_the_acknowledgement_and_names_what_is_unacknowledged(capfd):
    """A subscriber that cannot acknowledge (a stopped process: a recorder starved of CPU)
    holds flush for its bound, which then warns and says False; once it runs again it does."""
    from std_msgs.msg import String
    from nmr_msgs_util.node_main import flush
    from nmr_msgs_util.qos import stream_qos
    listener = subprocess.Popen([sys.executable, '-c', LISTENER], stdout=subprocess.PIPE, text=True)
    rclpy.init()
    try:
        node = rclpy.create_node('flusher', namespace='/node_main_test')
        pub = node.create_publisher(String, '/flush_probe', stream_qos(True, 10))
        deadline = time.monotonic() + 30.0
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        pub.publish(String(data='first'))
        assert flush(node, [pub], 20.0) and _line(listener.stdout) == 'first'
        listener.send_signal(signal.SIGSTOP)
        pub.publish(String(data='second'))
        started = time.monotonic()
        assert not flush(node, [pub], 0.5)
        assert 0.5 <= time.monotonic() - started < 2.0
        assert '/flush_probe: not every subscriber acknowledged' in capfd.readouterr().err
        listener.send_signal(signal.SIGCONT)
        assert flush(node, [pub], 20.0) and _line(listener.stdout) == 'second'
        node.destroy_node()
    finally:
        rclpy.shutdown()
        listener.kill()
        listener.wait()


class Ending(Node):
    """A timer callback that ends the run at its third call (``ends_run``)."""

    def __init__(self, outcome):
        super().__init__()
        self.calls = 0
        self.outcome = outcome
        self.create_timer(0.01, self.tick)

    @ends_run
    def tick(self):
        self.calls += 1
        if self.calls == 3:
            raise self.outcome


@pytest.mark.parametrize('outcome, code', [(Completed('simulated 1 s'), 0), (FatalError('peer gone'), 2)])
def test_a_callback_ends_the_run_through_spin_not_through_the_executor(outcome, code, capfd):
    """The events executor logged an exception that a callback raised through it as FATAL with a
    traceback; ends_run keeps it for spin, which raises it: a clean exit or one error line."""
    assert run(ARGV, lambda: Ending(outcome)) == code
    node = Node.made[-1]
    assert node.calls == 3 and node.closed == 1   # nothing ran after the end
    err = capfd.readouterr().err
    assert 'Error occurred at:' not in err and 'FATAL' not in err, err
    assert ('error: peer gone' in err) == (code == 2), err

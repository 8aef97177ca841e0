"""node_main.run: how a node's spin ends becomes its exit code (in this process, on the
test's own domain, localhost-only discovery)."""
import os
import signal
import subprocess
import sys
import threading
import time

import pytest
import rclpy
import rclpy.node

from nmr_msgs_util.errors import NmrError
from nmr_msgs_util.node_main import run, spin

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


@pytest.mark.parametrize('sim_time, executor', [(False, 'SingleThreadedExecutor'), (True, 'EventsExecutor')])
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_a_signal_ends_the_spin_with_the_context_still_valid(sig, sim_time, executor):
    """Both executors of node_main.spin: the lockstep (sim-time) nodes' and the real-time ones'."""
    handlers_before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    argv = ARGV + ['-p', f'use_sim_time:={str(sim_time).lower()}']
    assert run(argv, Node, signal_mid_spin(sig)) == 0
    node = Node.made[-1]
    assert node.executor_kind == executor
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

"""node_main.run: how a node's spin ends becomes its exit code (in this process, on the
test's own domain, localhost-only discovery)."""
import pytest
import rclpy
import rclpy.node
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

from nmr_msgs_util.errors import NmrError
from nmr_msgs_util.node_main import run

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


def wait_set_after_shutdown(node):
    """What an executor does when the signal handler's shutdown lands mid-spin."""
    handle = rclpy.get_default_context().handle  # the executor holds it while it spins
    rclpy.shutdown()
    _rclpy.WaitSet(0, 0, 0, 0, 0, 0, handle)


def test_spin_interrupted_by_a_shutdown_mid_wait_set_is_a_clean_exit():
    rclpy.init(args=ARGV)
    try:
        with pytest.raises(RuntimeError, match='context is not valid'):  # the race's error, reproduced
            wait_set_after_shutdown(None)
    finally:
        rclpy.try_shutdown()
    assert run(ARGV, Node, wait_set_after_shutdown) == 0
    assert Node.made[-1].closed == 1  # the node was still closed (a recorder's bag finished)


def test_runtime_error_while_the_context_is_valid_propagates():
    def fail(node):
        raise RuntimeError('a real failure')
    with pytest.raises(RuntimeError, match='a real failure'):
        run(ARGV, Node, fail)
    assert not rclpy.ok()  # shut down all the same


def test_nmr_error_is_exit_code_2(capsys):
    def bad(node):
        raise NmrError('bad input\nsecond line')
    assert run(ARGV, Node, bad) == 2
    assert capsys.readouterr().err.strip().startswith('error: bad input')


def test_a_hung_dds_teardown_exits_with_the_run_code(monkeypatch):
    """Fast DDS can deadlock destroying a participant after the node's work is done: the
    deadline exits with the run's code instead of hanging until a SIGABRT."""
    import threading

    from nmr_msgs_util import node_main
    exits = []
    done = threading.Event()
    monkeypatch.setattr(node_main, 'TEARDOWN_TIMEOUT_S', 0.05)
    monkeypatch.setattr(node_main.os, '_exit', lambda code: (exits.append(code), done.set()))
    with node_main._teardown_deadline(2):
        assert done.wait(5.0)  # a teardown that does not come back
    assert exits == [2]
    exits.clear()
    with node_main._teardown_deadline(0):
        pass  # a teardown that does
    assert not done.clear() and not done.wait(0.2) and exits == []

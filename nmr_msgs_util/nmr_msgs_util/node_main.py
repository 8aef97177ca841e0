"""The one ``main`` of every nmr node: --help, init, spin, clean shutdown."""
from __future__ import annotations

import contextlib
import faulthandler
import functools
import signal
import sys
import time
from typing import Callable, Iterator, List, Optional, Sequence

import rclpy
from rclpy.duration import Duration
from rclpy.executors import Executor
from rclpy.experimental import EventsExecutor
from rclpy.signals import SignalHandlerOptions

from nmr_msgs_util.errors import Completed, NmrError, one_line
from nmr_msgs_util.exit_timer import exit_after
from nmr_msgs_util.ros_params import warn_unknown_overrides


def _wants_help(argv: Sequence[str]) -> bool:
    user = list(argv[1:])
    if '--ros-args' in user:
        user = user[:user.index('--ros-args')]
    return any(a in ('-h', '--help') for a in user)


POLL_S = 0.1  # s: longest a spin waits before it looks at the signals again
FLUSH_TIMEOUT_S = 1.0  # s: longest a node stopped by a signal waits for its last samples to be acknowledged
RUN_END_FLUSH_S = 10.0  # s: the same at the end of a run (a plant's duration), when every step must be in the bag


@contextlib.contextmanager
def flagged_signals() -> Iterator[List[int]]:
    """Within the block SIGINT/SIGTERM append their number to the list it gives; nothing else
    happens. The handlers before are back after it (``run`` in a test's own process).

    rclpy's own handlers shut the context down from a C++ thread of their own, at once:
    a node could then no longer publish or take what it still must while it stops (a
    last zero command, a recorder's backlog), a signal that landed while an executor
    built its wait set was missed (a node still spinning 10 s after a SIGINT), and the
    shutdown raced the main thread's own teardown (a controller hung in destroy_node).
    Here the main thread alone decides: its spin sees the flag within ``POLL_S``.
    """
    signals: List[int] = []
    before = {sig: signal.signal(sig, lambda number, _frame: signals.append(number))
              for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield signals
    finally:
        for sig, handler in before.items():
            signal.signal(sig, handler)


def spin_while(executor, keep_going: Callable[[], bool]) -> None:
    """``executor.spin_once`` while ``keep_going()``, looking again at least every ``POLL_S``."""
    while keep_going():
        executor.spin_once(timeout_sec=POLL_S)


def flush(node, publishers, timeout_s: float = FLUSH_TIMEOUT_S) -> bool:
    """Before a node goes: let subscribers (a recorder) acknowledge the last samples, which were
    otherwise lost now and then when the node was destroyed right after publishing. One bound
    for all (a dead reader never acknowledges); a warning names the topics still unacknowledged
    after it. True when everything was acknowledged."""
    deadline = time.monotonic() + timeout_s
    late = [pub.topic_name for pub in publishers
            if not pub.wait_for_all_acked(Duration(seconds=max(0.0, deadline - time.monotonic())))]
    if late:
        node.get_logger().warning(f'{", ".join(late)}: not every subscriber acknowledged the last samples '
                                  f'within {timeout_s:g} s (a recorder far behind, or gone): they may be missing')
    return not late


def ends_run(callback):
    """A node's callback (method) whose ``Completed`` or ``NmrError`` ends the run: kept as the
    node's ``run_outcome`` (the first; the node's callbacks that come after it are skipped), which
    ``spin`` raises outside the executor. Raised through the events executor, it was logged as
    FATAL with a traceback first: a plant's normal end read "[FATAL] Exception in
    'subscriptions' callback: simulated 10.000 s in 1000 lockstep steps"."""
    @functools.wraps(callback)
    def guarded(node, *args):
        if getattr(node, 'run_outcome', None) is not None:
            return None
        try:
            return callback(node, *args)
        except (Completed, NmrError) as outcome:
            node.run_outcome = outcome
            return None
    return guarded


def spin(node, signals: List[int], done: Callable[[], bool] = lambda: False) -> Executor:
    """The default body of ``run``: spin until SIGINT/SIGTERM, ``done()`` or a callback's
    ``run_outcome`` (``ends_run``, raised here); the executor, for what a body does after (a
    recorder's drain, a robot's last samples).

    The executor is rclpy's EventsExecutor (in Jazzy since rclpy 7.1.4, public if
    experimental): it takes each ready message or timer from a C++ event queue instead of
    building a wait set of all the node's entities (parameter services included) on every
    pass. The lockstep chain ran 2x as many steps per second with it, and a real-time plant
    at 500 Hz dropped 17-29 of 2,500 timer periods instead of 234-326 (bench: lockstep DDS,
    real time). It lets go of a destroyed entity only after the running callback: a node that
    replaces a subscription by one of another type on the same topic does so in two callbacks
    (the plant).
    """
    executor = EventsExecutor(context=node.context)
    executor.add_node(node)
    spin_while(executor, lambda: not (signals or done() or getattr(node, 'run_outcome', None) is not None))
    outcome = getattr(node, 'run_outcome', None)
    if outcome is not None:
        raise outcome
    return executor


def run_node(node_class: Callable[..., 'rclpy.node.Node'], args: Optional[Sequence[str]] = None,
             body: Callable[['rclpy.node.Node', List[int]], object] = spin, **kwargs) -> int:
    """Spin ``node_class(**kwargs)`` (``body``, see ``run``) until SIGINT/SIGTERM; exit code 2 on
    an ``NmrError``.

    ``--help`` prints ``node_class.help(**kwargs)`` where the class has one (the
    controller: its law's gains), else its docstring (its topics and parameters).
    """
    argv = list(sys.argv if args is None else args)
    faulthandler.enable()  # a hung node killed with SIGABRT logs its Python stack
    if _wants_help(argv):
        helper = getattr(node_class, 'help', None)
        print(helper(**kwargs) if helper else (node_class.__doc__ or node_class.__name__))
        return 0
    return run(argv, lambda: node_class(**kwargs), body)


TEARDOWN_TIMEOUT_S = 5.0  # longest wait for DDS to let a finished node go


def run(argv: Sequence[str], make_node: Callable[[], 'rclpy.node.Node'],
        body: Callable[['rclpy.node.Node', List[int]], object] = spin) -> int:
    """rclpy.init, ``body(make_node(), signals)`` (default: spin until SIGINT/SIGTERM), clean
    shutdown; ``signals`` is ``flagged_signals``' list, flagged from before the node exists.

    ``Completed`` is a clean exit (0); an ``NmrError`` is one ``error:`` line and exit code 2.
    A DDS teardown that hangs once the node's work is done and saved (Fast DDS can deadlock
    destroying a node, eProsima/Fast-DDS#6502) exits with that code after
    ``TEARDOWN_TIMEOUT_S``: nothing is left to lose by then.
    """
    with flagged_signals() as signals:
        return _run(argv, make_node, body, signals)


def _run(argv, make_node, body, signals: List[int]) -> int:
    rclpy.init(args=list(argv), signal_handler_options=SignalHandlerOptions.NO)
    node = None
    code = 0
    try:
        node = make_node()
        warn_unknown_overrides(node)
        body(node, signals)
    except Completed as done:
        node.get_logger().info(f'done: {done}')
    except NmrError as exc:
        print(f'error: {one_line(exc)}', file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            close = getattr(node, 'close', None)
            if close is not None:
                close()  # first, whole: e.g. a bag's index and metadata
        with exit_after(TEARDOWN_TIMEOUT_S, code):
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
    return code

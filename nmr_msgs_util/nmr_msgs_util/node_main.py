"""The one ``main`` of every nmr node: --help, init, spin, clean shutdown."""
from __future__ import annotations

import contextlib
import faulthandler
import os
import signal
import sys
import threading
from typing import Callable, List, Optional, Sequence

import rclpy
import rclpy.logging
from rclpy.executors import ExternalShutdownException
from rclpy.signals import uninstall_signal_handlers

from nmr_msgs_util.errors import Completed, NmrError, one_line
from nmr_msgs_util.ros_params import warn_unknown_overrides


def _wants_help(argv: Sequence[str]) -> bool:
    user = list(argv[1:])
    if '--ros-args' in user:
        user = user[:user.index('--ros-args')]
    return any(a in ('-h', '--help') for a in user)


def run_node(node_class: Callable[..., 'rclpy.node.Node'], args: Optional[Sequence[str]] = None,
             body: Callable[['rclpy.node.Node'], object] = rclpy.spin, **kwargs) -> int:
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


def flag_signals() -> List[int]:
    """SIGINT/SIGTERM append their number to the returned list instead of rclpy's handlers
    shutting the context down at once: a node that must still publish or take messages while
    it stops (a last zero command, a recorder's backlog) checks the list in its spin loop."""
    uninstall_signal_handlers()
    signals: List[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda number, _frame: signals.append(number))
    return signals


def closing_logger(node):
    """The node's logger, or after a SIGINT/SIGTERM a console-only one.

    rclpy's signal handler shuts the context down first; a line logged to the node's
    logger then printed 'Failed to publish log message to rosout'. A logger of another
    name has no rosout publisher, so its lines reach the console only.
    """
    if rclpy.ok():
        return node.get_logger()
    return rclpy.logging.get_logger(f'{node.get_logger().name}.closing')


TEARDOWN_TIMEOUT_S = 5.0  # longest wait for DDS to let a finished node go


@contextlib.contextmanager
def _teardown_deadline(code: int):
    """Exit with ``code`` if DDS teardown hangs once the node's work is done and saved.

    Fast DDS 2.14 can deadlock in participant destruction (lease check against endpoint
    removal, eProsima/Fast-DDS#6502): a reference node that had done its job hung in
    destroy_node until the test's SIGABRT. Nothing is left to lose by then.
    """
    def give_up() -> None:
        print(f'DDS teardown hung for {TEARDOWN_TIMEOUT_S} s after the node finished: exiting',
              file=sys.stderr, flush=True)
        os._exit(code)

    timer = threading.Timer(TEARDOWN_TIMEOUT_S, give_up)
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()


def run(argv: Sequence[str], make_node: Callable[[], 'rclpy.node.Node'],
        body: Callable[['rclpy.node.Node'], object] = rclpy.spin) -> int:
    """rclpy.init, ``body(make_node())`` (default: spin until SIGINT/SIGTERM), clean shutdown.

    ``Completed`` is a clean exit (0); an ``NmrError`` is one ``error:`` line and exit code 2.
    """
    rclpy.init(args=list(argv))
    node = None
    code = 0
    try:
        node = make_node()
        warn_unknown_overrides(node)
        body(node)
    except Completed as done:
        node.get_logger().info(f'done: {done}')
    except NmrError as exc:
        print(f'error: {one_line(exc)}', file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        # rclpy's signal handler shuts the context down from its own thread; a spin that was
        # building its wait set then fails with RCLError ("context is not valid") instead of
        # raising ExternalShutdownException (ros2/rclpy#398, ros2cli#854). Seen when the
        # KeyboardInterrupt of a SIGINT landed in a __del__ and was dropped: an interrupted
        # spin, not an error. While the context is still valid it is a real error.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            close = getattr(node, 'close', None)
            if close is not None:
                close()  # first, whole: e.g. a bag's index and metadata
        with _teardown_deadline(code):
            if node is not None:
                node.destroy_node()
            try:
                rclpy.try_shutdown()
            except RuntimeError:
                # the signal handler's thread shut the context down between try_shutdown's
                # check and its rcl_shutdown ("rcl_shutdown already called"): that is the goal
                if rclpy.ok():
                    raise
    return code

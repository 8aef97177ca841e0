"""``exit_after(seconds, code)``: leave the process with ``code`` if a block has not ended in time,
even while the block holds the GIL inside a C call.

Why not a Python timer thread: Fast DDS can deadlock in a node's teardown
(``destroy_node`` -> ``rcl_node_fini``, eProsima/Fast-DDS#6502) while rclpy's C++ call
still holds the GIL; a ``threading.Timer`` then never runs (seen: a controller whose
work was done hung there until the test's SIGABRT, the timer thread still waiting).
The watchdog is a POSIX timer instead, whose notification thread glibc starts outside
Python and which calls ``_exit(code)`` itself: ``SIGEV_THREAD`` hands the timer's
``sigval`` (here: the exit code) to the function as its one argument.
``faulthandler`` (also GIL-free) first writes every Python thread's stack to stderr,
so the log says where the process hung. POSIX timers as glibc has them: Linux, where
ROS 2 Jazzy's Tier 1 and the suite's process groups and signals are.
"""
from __future__ import annotations

import contextlib
import ctypes
import faulthandler
import sys

SIGEV_THREAD = 2       # <bits/sigevent-consts.h>
CLOCK_MONOTONIC = 1    # <bits/time.h>
DUMP_LEAD_S = 0.2      # the stacks are written this long before the exit


class _SigEvent(ctypes.Structure):
    """glibc's ``struct sigevent`` (64 bytes) with its ``SIGEV_THREAD`` members."""
    _fields_ = [('sigev_value', ctypes.c_void_p), ('sigev_signo', ctypes.c_int),
                ('sigev_notify', ctypes.c_int), ('function', ctypes.c_void_p),
                ('attribute', ctypes.c_void_p), ('pad', ctypes.c_int * 8)]


class _TimeSpec(ctypes.Structure):
    _fields_ = [('tv_sec', ctypes.c_long), ('tv_nsec', ctypes.c_long)]


class _ITimerSpec(ctypes.Structure):
    _fields_ = [('it_interval', _TimeSpec), ('it_value', _TimeSpec)]


def _arm(libc, seconds: float, code: int) -> ctypes.c_void_p:
    event = _SigEvent(sigev_value=code, sigev_notify=SIGEV_THREAD,
                      function=ctypes.cast(libc._exit, ctypes.c_void_p).value)
    timer = ctypes.c_void_p()
    if libc.timer_create(CLOCK_MONOTONIC, ctypes.byref(event), ctypes.byref(timer)) != 0:
        raise OSError(ctypes.get_errno(), 'timer_create failed')
    whole = int(seconds)
    spec = _ITimerSpec(it_value=_TimeSpec(whole, int((seconds - whole) * 1e9)))
    if libc.timer_settime(timer, 0, ctypes.byref(spec), None) != 0:
        libc.timer_delete(timer)
        raise OSError(ctypes.get_errno(), 'timer_settime failed')
    return timer


@contextlib.contextmanager
def exit_after(seconds: float, code: int):
    """Exit the process with ``code`` (0-255) ``seconds`` after entering, unless the block ends first."""
    faulthandler.dump_traceback_later(max(seconds - DUMP_LEAD_S, 0.01), file=sys.__stderr__)
    libc = ctypes.CDLL(None, use_errno=True)
    timer = _arm(libc, seconds, code)
    try:
        yield
    finally:
        libc.timer_delete(timer)
        faulthandler.cancel_dump_traceback_later()

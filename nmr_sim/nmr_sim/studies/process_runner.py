"""Start ROS node executables as separate processes and stop them all cleanly.

This is the project's own stand-in for ``ros2 launch`` (launch_ros is not on
PyPI): executables are found in the ament index exactly as ``ros2 run`` finds
them (``<prefix>/lib/<package>/<executable>``). Every process gets its own
process group, so a signal reaches the node even behind a wrapper; stopping
sends SIGINT, then SIGKILL after a deadline. Every process is isolated on
the group's ``ROS_DOMAIN_ID`` with localhost-only discovery, or, given a
discovery server list, is a client of those Fast DDS discovery servers.
"""
from __future__ import annotations

import contextlib
import fcntl
import os
import signal
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, Iterator, List, Mapping, Optional, Sequence

from ament_index_python.packages import PackageNotFoundError, get_package_prefix

from nmr_msgs_util.errors import NmrError


@dataclass(frozen=True)
class NodeSpec:
    """One node process: what ``launch_ros.actions.Node`` would take."""

    package: str
    executable: str
    name: str
    parameters: Mapping[str, object] = field(default_factory=dict)
    arguments: Sequence[str] = ()
    namespace: str = ''
    remappings: Sequence[tuple] = ()
    params_files: Sequence[str] = ()   # --params-file FILE each, before the -p overrides
    env: Mapping[str, str] = field(default_factory=dict)  # launch's additional_env


def format_parameter(value) -> str:
    """A value as `-p name:=value` wants it (YAML)."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(format_parameter(v) for v in value) + ']'
    if isinstance(value, str):
        return "'" + value.replace("'", "''") + "'"  # a YAML string, even if it reads as a number
    return repr(value) if isinstance(value, float) else str(value)


DOMAIN_RANGE = range(20, 230)
DOMAIN_LOCKS = Path(tempfile.gettempdir()) / 'nmr_domains'


@contextlib.contextmanager
def allocate_domain(preferred: Optional[int] = None) -> Iterator[int]:
    """A ROS_DOMAIN_ID no other nmr process holds (an flock per id, released on exit).

    Demos, tests and benchmarks running at the same time thus never share a
    domain. ``preferred`` is taken if free, else the search starts there.
    """
    DOMAIN_LOCKS.mkdir(exist_ok=True)
    ids = list(DOMAIN_RANGE)
    start = ids.index(preferred) if preferred in DOMAIN_RANGE else (os.getpid() * 7) % len(ids)
    for domain in ids[start:] + ids[:start]:
        handle = open(DOMAIN_LOCKS / f'{domain}.lock', 'w')
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            continue
        try:
            yield domain
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
            handle.close()
        return
    raise NmrError(f'every ROS_DOMAIN_ID in {DOMAIN_RANGE.start}..{DOMAIN_RANGE.stop - 1} is in use')


def executable_path(package: str, executable: str) -> Path:
    try:
        prefix = get_package_prefix(package)
    except PackageNotFoundError:
        raise NmrError(f'package {package!r} not found: source install/setup.bash first') from None
    path = Path(prefix) / 'lib' / package / executable
    if not os.access(path, os.X_OK):
        raise NmrError(f'{package} has no executable {executable!r} ({path})')
    return path


def command_line(spec: NodeSpec) -> List[str]:
    cmd = [str(executable_path(spec.package, spec.executable)), *spec.arguments,
           '--ros-args', '-r', f'__node:={spec.name}']
    if spec.namespace:
        cmd += ['-r', f'__ns:={spec.namespace}']
    for src, dst in spec.remappings:
        cmd += ['-r', f'{src}:={dst}']
    for path in spec.params_files:
        cmd += ['--params-file', str(path)]
    for key, value in spec.parameters.items():
        cmd += ['-p', f'{key}:={format_parameter(value)}']
    return cmd


# read by Fast DDS at participant creation: a participant whose XML profile leaves the
# discovery protocol SIMPLE becomes a client of these servers (';'-separated, the position
# is the server id), a super client (every endpoint of the graph, not only the matching
# ones) with ROS_SUPER_CLIENT=TRUE
DISCOVERY_SERVER_VARIABLES = ('ROS_DISCOVERY_SERVER', 'ROS_SUPER_CLIENT')


def node_environment(domain_id: int, discovery_server: Optional[str] = None,
                     base: Optional[Mapping[str, str]] = None) -> Dict[str, str]:
    """The environment of a node process: ``base`` (default os.environ) on ``domain_id`` with
    localhost-only automatic discovery, or a client of ``discovery_server``; without one, no
    discovery server variable inherited from the caller (a shell that exported one must not
    turn some processes of a group into clients and not others).

    A client runs with ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET: the range does not limit it (it
    talks to its servers only, sends no multicast), and unlike LOCALHOST it lets rmw_fastrtps
    keep Fast DDS's (or an XML profile's) transports instead of adding its own."""
    if not 0 <= domain_id <= 232:
        raise NmrError(f'ROS_DOMAIN_ID {domain_id} is outside 0..232')
    env = dict(os.environ if base is None else base)
    env.update({'ROS_DOMAIN_ID': str(domain_id), 'PYTHONUNBUFFERED': '1',
                'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET' if discovery_server else 'LOCALHOST'})
    env.pop('ROS_LOCALHOST_ONLY', None)  # deprecated; one discovery setting for all
    for name in DISCOVERY_SERVER_VARIABLES:
        env.pop(name, None)
    if discovery_server:
        env['ROS_DISCOVERY_SERVER'] = discovery_server
    return env


def spawn(argv: Sequence[str], env: Mapping[str, str], log_path: Path) -> subprocess.Popen:
    """``argv`` in its own process group (session), stdout and stderr to ``log_path``."""
    with open(log_path, 'w') as log:
        return subprocess.Popen(list(argv), env=dict(env), stdout=log, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, start_new_session=True)


class ProcessGroup:
    """Context manager owning node processes on one isolated ROS domain (or, with
    ``discovery_server``, on the Fast DDS discovery servers of that list)."""

    def __init__(self, domain_id: int, log_dir: Path | str, env: Optional[Mapping[str, str]] = None,
                 discovery_server: Optional[str] = None):
        self.env = node_environment(domain_id, discovery_server)
        self.env.update(env or {})
        self.domain_id = domain_id
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.processes: Dict[str, subprocess.Popen] = {}

    def __enter__(self) -> 'ProcessGroup':
        return self

    def __exit__(self, *exc) -> None:
        self.stop_all()

    def start(self, spec: NodeSpec) -> subprocess.Popen:
        if spec.name in self.processes:
            raise NmrError(f'a process named {spec.name!r} runs already')
        proc = spawn(command_line(spec), {**self.env, **spec.env}, self.log_dir / f'{spec.name}.log')
        self.processes[spec.name] = proc
        return proc

    def log(self, name: str) -> str:
        path = self.log_dir / f'{name}.log'
        return path.read_text(errors='replace') if path.exists() else ''

    def check_alive(self) -> None:
        """Raise NmrError naming the first process that exited, with its log tail."""
        for name, proc in self.processes.items():
            if proc.poll() is not None:
                tail = '\n'.join(self.log(name).splitlines()[-15:])
                raise NmrError(f'{name} exited with code {proc.returncode}:\n{tail}')

    def stop(self, name: str, timeout: float = 10.0, sig: int = signal.SIGINT) -> int:
        """Signal one process group, wait, escalate to SIGKILL; return its exit code."""
        proc = self.processes[name]
        if proc.poll() is None:
            signal_group(proc, sig)
        return reap(proc, timeout)

    def stop_all(self, timeout: float = 10.0) -> Dict[str, int]:
        """SIGINT to every process at once, then SIGKILL what is left after ``timeout``."""
        for proc in self.processes.values():
            if proc.poll() is None:
                signal_group(proc, signal.SIGINT)
        deadline = time.monotonic() + timeout
        return {name: reap(proc, max(0.1, deadline - time.monotonic()))
                for name, proc in self.processes.items()}


TERM_GRACE_S = 5.0   # s a node gets after SIGTERM, the second request


def reap(proc: subprocess.Popen, timeout: float) -> int:
    """Wait ``timeout`` s for a signalled process, then SIGTERM, SIGABRT, SIGKILL; its exit code."""
    try:
        proc.wait(timeout)
    except subprocess.TimeoutExpired:
        # as ros2 launch does (sigterm_timeout): a second request, for a process that missed or
        # ignores the first (the suite's own nodes flag both, node_main.flagged_signals, and exit
        # TEARDOWN_TIMEOUT_S after a hung DDS teardown). Then SIGABRT, whose faulthandler
        # (run_node) logs where a node hangs, then SIGKILL.
        for sig, grace in ((signal.SIGTERM, TERM_GRACE_S), (signal.SIGABRT, 2.0)):
            if proc.poll() is not None:
                break
            signal_group(proc, sig)
            try:
                proc.wait(grace)
                break
            except subprocess.TimeoutExpired:
                pass
    signal_group(proc, signal.SIGKILL)  # the stragglers, and any orphans left in its group
    proc.wait()
    return proc.returncode


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt  # unwinds the caller's context managers, which stop their processes


def interrupt_on_sigterm() -> None:
    """SIGTERM (a CI timeout, `timeout`) raises KeyboardInterrupt in a command that owns
    processes, so its exit stops them instead of orphaning them."""
    signal.signal(signal.SIGTERM, _interrupt)


def signal_group(proc: subprocess.Popen, sig: int) -> None:
    try:
        os.killpg(proc.pid, sig)
    except ProcessLookupError:
        pass

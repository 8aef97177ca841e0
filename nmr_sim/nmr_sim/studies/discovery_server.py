"""A Fast DDS discovery server for a fleet: started in its own process group, stopped like a node.

With ``ROS_DISCOVERY_SERVER=ADDRESS:PORT`` in its environment a ROS 2 process (rmw_fastrtps,
Fast DDS 2.14) becomes a discovery *client*: it announces itself to the servers of that list
only, and the server tells it about the participants and endpoints of the topics it uses,
instead of every participant announcing itself to every other (simple discovery, work ~ N^2).
``ROS_SUPER_CLIENT=TRUE`` makes a client learn every endpoint of the graph, as graph tools
(a recorder that finds topics, ``ros2 topic list``) need. ``ROS_AUTOMATIC_DISCOVERY_RANGE``
and ``ROS_STATIC_PEERS`` do not limit a client: it talks to its servers, wherever they are.
A server joins every client that reaches it whatever its ``ROS_DOMAIN_ID``, so one server
per fleet run is what keeps parallel runs apart.

The list's position is the server id (``fast-discovery-server -i ID``):
``"A:11811;B:11811"`` names server 0 on A and server 1 on B, two servers for redundancy
(every client announces itself to both); ``";B:11811"`` only server 1. Clients of different
servers that are not linked never meet: discovery partitions (``Partitions``), which is how a
fleet keeps each server's share small (one Fast DDS 2.14 server stalled past ~100 processes).

``python -m nmr_sim.studies.discovery_server -n K`` runs K servers in the foreground (host A of
a multi-host fleet, one per partition) and prints the ROS_DISCOVERY_SERVER list for the
clients; in a ROS 2 install ``fastdds discovery -i ID -l 0.0.0.0 -p PORT`` starts one (add
``-x nmr_discovery_server@<share/nmr_sim/config/fastdds_discovery.xml>`` for its buffers).
"""
from __future__ import annotations

import argparse
import ipaddress
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import List, Optional, Sequence, Tuple

from ament_index_python.packages import get_package_share_directory

from nmr_msgs_util.errors import NmrError
from nmr_sim.studies.cli import OneLineErrorParser
from nmr_sim.studies.process_runner import DISCOVERY_SERVER_VARIABLES, interrupt_on_sigterm, reap, signal_group, spawn

EXECUTABLE = 'fast-discovery-server'
READY = 'Server is running'  # the line the server prints once it listens
DEFAULT_PORT = 11811  # Fast DDS's DEFAULT_ROS2_SERVER_PORT
START_TIMEOUT_S = 20.0
PORT_ATTEMPTS = 5
SERVER_PROFILE = 'nmr_discovery_server'  # in profiles_file()


def server_executable() -> Path:
    """fast-discovery-server next to this Python (the venv's, from the ros-fastrtps wheel) or on PATH."""
    here = Path(sys.executable).parent / EXECUTABLE
    found = here if os.access(here, os.X_OK) else shutil.which(EXECUTABLE)
    if not found:
        raise NmrError(f'{EXECUTABLE} not found next to {sys.executable} nor on PATH '
                       '(it ships with the ros-fastrtps wheel and with ROS 2 Fast DDS)')
    return Path(found)


def profiles_file() -> Path:
    """The fleet's Fast DDS profiles for discovery through a server (clients and server)."""
    return Path(get_package_share_directory('nmr_sim')) / 'config' / 'fastdds_discovery.xml'


def free_udp_port(address: str = '127.0.0.1') -> int:
    """A UDP port nothing listens on now (the kernel's choice for port 0)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind((address, 0))
        return sock.getsockname()[1]


def parse_server_list(text: str) -> List[Optional[Tuple[str, int]]]:
    """ROS_DISCOVERY_SERVER syntax: ';'-separated ADDRESS[:PORT] (an IPv4 address or host name;
    port 11811 if left out), position = server id, empty = no server of that id."""
    servers: List[Optional[Tuple[str, int]]] = []
    for item in text.split(';'):
        item = item.strip()
        if not item:
            servers.append(None)
            continue
        host, _, port = item.partition(':')
        if not host or not (port.isdigit() if port else True) or not 0 < int(port or DEFAULT_PORT) < 65536:
            raise NmrError(f'discovery server {item!r}: expected ADDRESS:PORT, e.g. 192.168.1.10:11811')
        servers.append((host, int(port or DEFAULT_PORT)))
    if not any(servers):
        raise NmrError(f'discovery server list {text!r} names no server')
    return servers


def server_list(address: str, port: int, server_id: int = 0) -> str:
    """The ROS_DISCOVERY_SERVER value naming one server of id ``server_id``."""
    return ';' * server_id + f'{address}:{port}'


@dataclass(frozen=True)
class Partitions:
    """Discovery partitions of a fleet: robots ``first``, ``first + 1``, ... in groups of
    ``robots_per_server``, each group the clients of one server of ``servers`` (by id = list
    position; None = no server of that id), the groups round-robin over the servers. The
    robots of a group discover each other only; a super client of ``monitor`` sees them all."""

    servers: Tuple[Optional[Tuple[str, int]], ...]
    robots_per_server: int
    first: int = 1

    def server_id(self, robot: int) -> int:
        present = [i for i, server in enumerate(self.servers) if server]
        return present[((robot - self.first) // self.robots_per_server) % len(present)]

    def clients(self, robot: int) -> str:
        """ROS_DISCOVERY_SERVER of robot ``robot``'s processes: its group's server only."""
        server_id = self.server_id(robot)
        return server_list(*self.servers[server_id], server_id)

    @property
    def monitor(self) -> str:
        return ';'.join(f'{s[0]}:{s[1]}' if s else '' for s in self.servers)


class DiscoveryServer:
    """One ``fast-discovery-server`` process (context manager) listening on UDP ``address:port``.

    ``port=None`` picks a free port (and another if it is taken before the server binds it),
    so parallel runs never share a server. The server runs the profile SERVER_PROFILE of
    ``share/nmr_sim/config/fastdds_discovery.xml`` (large socket buffers, UDP only). ``clients`` is the ROS_DISCOVERY_SERVER value for
    a client on this host (0.0.0.0 becomes 127.0.0.1)."""

    def __init__(self, log_path: Path, address: str = '127.0.0.1', port: Optional[int] = None,
                 server_id: int = 0):
        self.log_path = Path(log_path)
        self.address, self.port, self.server_id = address, port, server_id
        self.process: Optional[subprocess.Popen] = None

    @property
    def clients(self) -> str:
        host = '127.0.0.1' if ipaddress.ip_address(self.address).is_unspecified else self.address
        return server_list(host, self.port, self.server_id)

    def __enter__(self) -> 'DiscoveryServer':
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        fixed = self.port is not None
        for _ in range(1 if fixed else PORT_ATTEMPTS):
            port = self.port if fixed else free_udp_port(self.address)
            argv = [str(server_executable()), '-i', str(self.server_id), '-l', self.address, '-p', str(port),
                    '-x', f'{SERVER_PROFILE}@{profiles_file()}']
            # not a client of any server the calling shell names
            env = {k: v for k, v in os.environ.items() if k not in DISCOVERY_SERVER_VARIABLES}
            self.process = spawn(argv, env, self.log_path)
            if self._wait_ready():
                self.port = port
                return self
        raise NmrError(f'{EXECUTABLE} did not start on {self.address}:{self.port or "a free port"}:\n'
                       + self.log_path.read_text(errors='replace')[-1000:])

    def _wait_ready(self) -> bool:
        """True once the server printed READY; False when it exited (port taken)."""
        deadline = time.monotonic() + START_TIMEOUT_S
        while time.monotonic() < deadline:
            if READY in self.log_path.read_text(errors='replace'):
                return True
            if self.process.poll() is not None:
                return False
            time.sleep(0.02)  # polling a child's log file, not synchronising on ROS
        reap(self.process, 0.0)
        return False

    def __exit__(self, *exc) -> None:
        self.stop()

    def stop(self, timeout: float = 5.0) -> Optional[int]:
        if self.process is None:
            return None
        if self.process.poll() is None:
            signal_group(self.process, signal.SIGINT)
        return reap(self.process, timeout)


def _parser() -> argparse.ArgumentParser:
    parser = OneLineErrorParser(prog='discovery_server', description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('-l', '--address', default='0.0.0.0', help='IPv4 address to listen on (0.0.0.0: every interface)')
    parser.add_argument('-p', '--port', type=int, default=DEFAULT_PORT, help='UDP port of the first server')
    parser.add_argument('-i', '--server-id', type=int, default=0, help='id (position in ROS_DISCOVERY_SERVER) of the first')
    parser.add_argument('-n', '--servers', type=int, default=1,
                        help='servers with ids i, i+1, ... on ports p, p+1, ...: one per fleet partition')
    parser.add_argument('--log-dir', default='.', help='where discovery_server<ID>.log go')
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = _parser()
    opts = parser.parse_args(argv)
    try:
        ipaddress.IPv4Address(opts.address)
        ids, ports = range(opts.server_id, opts.server_id + opts.servers), range(opts.port, opts.port + opts.servers)
        if opts.servers < 1 or not (0 < ports[0] and ports[-1] < 65536 and 0 <= ids[0] and ids[-1] <= 255):
            raise ValueError
    except ValueError:
        parser.error('expected an IPv4 address, ports within 1..65535 and server ids within 0..255')
    interrupt_on_sigterm()
    try:
        with ExitStack() as stack:
            servers = [stack.enter_context(DiscoveryServer(Path(opts.log_dir) / f'discovery_server{i}.log', opts.address,
                                                           port, i)) for i, port in zip(ids, ports)]
            listing = ';' * ids[0] + ';'.join(f'<this host>:{s.port}' for s in servers)
            print(f'{len(servers)} discovery server(s) on {opts.address}, ids {ids[0]}..{ids[-1]}, ports '
                  f'{ports[0]}..{ports[-1]}; clients: ROS_DISCOVERY_SERVER="{listing}"', flush=True)
            while all(s.process.poll() is None for s in servers):
                time.sleep(0.5)  # waiting for Ctrl-C
            print('discovery_server: error: a server exited; see its log', file=sys.stderr)
            return 1
    except NmrError as exc:
        print(f'discovery_server: error: {exc}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 0


if __name__ == '__main__':
    sys.exit(main())

"""Starting, watching and stopping the processes of a fleet (``nmr_sim.studies.fleet``).

Robots start ``wave`` at a time: the next wave once every robot of the last one is done.
A robot is stopped as soon as its plant is done: its controller, reference and recorder
would otherwise keep polling (timers at 10-20 Hz) until the last robot finishes. Both bound
the processes alive at a time. With 201 processes started together (50 robots) the waiting
nodes' timers took 1.6 of the 2 cores here and after 15 minutes most robots had not matched,
with one discovery server or five; a wave of 20 started while the previous 20 robots were
stepping never matched either (Fast DDS 2.14 discovery under a saturated CPU), while the
same 20 robots started on an idle fleet did within seconds.
"""
from __future__ import annotations

import signal
import time
from pathlib import Path
from typing import Dict, List, Optional, Sequence

from nmr_msgs_util.errors import NmrError
from nmr_sim.studies.discovery_server import DiscoveryServer
from nmr_sim.studies.process_runner import ProcessGroup, signal_group
from nmr_sim.studies.usage import UsageSampler

PLANT = 'diff_drive_sim'
PLANT_DONE = ']: done: simulated '  # node_main's log line of a Completed plant
PLANT_EXIT_GRACE_S = 15.0  # after that line, for its own clean exit
SERVER = 'discovery_server'  # the name of the fleet's own servers among its processes
# 41 processes (one discovery server's share) alive at a time: 20 robots in 2 waves of 10 took
# 72 s wall and 130 CPU s here, in 1 wave of 20 (81 processes, discovered within seconds too) 100 s
# and 178 CPU s (start-up and stepping of 80 processes contending for 2 cores)
WAVE_ROBOTS = 10
WAVE_SETTLE_S = 600.0  # longest wait for a wave before the next one starts anyway
ROBOT_LINGER_S = 2.0  # after its plant is done, before a robot's other nodes are stopped


def plant_done(group: ProcessGroup) -> bool:
    """The plant logged its Completed line (node_main: "done: simulated ..."): it has
    simulated its duration and flushed its last samples to the recorder, even if it then
    hangs in rclpy's destroy_node (seen in Fast DDS 2.14 with 80 processes)."""
    return PLANT_DONE in group.log(PLANT)


def stop_all_at_once(groups, signalled=frozenset(), timeout: float = 20.0, abort_wait: float = 2.0) -> None:
    """Stop every live process of every group together: one SIGINT each (not to the pids in
    ``signalled``, which had theirs), a shared deadline for a clean exit, then SIGABRT (a
    node's faulthandler logs where it hangs) and SIGKILL to what is left, so the groups' own
    stop_all only reaps. (A second SIGINT would cut a clean shutdown short; and one group after
    the other, each with its own deadline, took minutes when several nodes hung in Fast DDS's
    endpoint teardown.)"""
    procs = [p for g in groups for p in g.processes.values() if p.poll() is None]
    for sig, wait in ((signal.SIGINT, timeout), (signal.SIGABRT, abort_wait), (signal.SIGKILL, 0.0)):
        for proc in procs:
            if proc.poll() is None and not (sig == signal.SIGINT and proc.pid in signalled):
                signal_group(proc, sig)
        deadline = time.monotonic() + wait
        while any(p.poll() is None for p in procs) and time.monotonic() < deadline:
            time.sleep(0.05)  # waiting for child processes to exit
        procs = [p for p in procs if p.poll() is None]
        if not procs:
            return


class Launch:
    """The robots of a fleet (a ProcessGroup and the node specs each), started wave by wave,
    each stopped once done. A plant is done when it exits, or when it logged completion but
    has not exited PLANT_EXIT_GRACE_S later: hung in its DDS teardown."""

    def __init__(self, groups: Sequence[ProcessGroup], specs, robots: Sequence[int], wave: int = WAVE_ROBOTS):
        self.groups, self.robots = list(groups), list(robots)
        order = list(range(len(self.groups)))
        self._pending = [order[i:i + wave] for i in range(0, len(order), wave)]
        self._specs = list(specs)
        self._current: List[int] = []
        self._wave_at = 0.0
        self.waves = 0
        self.done = [False] * len(self.groups)
        self._done_at: List[Optional[float]] = [None] * len(self.groups)
        self._stopped = [False] * len(self.groups)
        self.signalled: set = set()  # pids stopped early, with SIGINT

    def poll(self, now: float) -> None:
        """Note the plants that are done, stop their robots, start the next wave when due."""
        for k, group in enumerate(self.groups):
            if PLANT not in group.processes or (self.done[k] and self._stopped[k]):
                continue
            exited = group.processes[PLANT].poll() is not None
            if self._done_at[k] is None and (plant_done(group) or (exited and group.processes[PLANT].returncode == 0)):
                self._done_at[k] = now  # (a plant that failed is left to check_alive)
            if self._done_at[k] is None:
                continue
            self.done[k] = self.done[k] or exited or now - self._done_at[k] > PLANT_EXIT_GRACE_S
            if now - self._done_at[k] > ROBOT_LINGER_S and not self._stopped[k]:
                self._stop_robot(group)
                self._stopped[k] = True
        if self._pending and (not self._current or self._settled(now)):
            self._current = self._pending.pop(0)
            for k in self._current:
                for spec in self._specs[k]:
                    self.groups[k].start(spec)
            self._wave_at, self.waves = now, self.waves + 1

    def _stop_robot(self, group: ProcessGroup) -> None:
        for name, proc in group.processes.items():
            if name != PLANT and proc.poll() is None and proc.pid not in self.signalled:
                signal_group(proc, signal.SIGINT)
                self.signalled.add(proc.pid)

    def _settled(self, now: float) -> bool:
        return now - self._wave_at > WAVE_SETTLE_S or all(self._done_at[k] is not None for k in self._current)

    def check_alive(self, servers: Sequence[DiscoveryServer] = ()) -> None:
        """NmrError naming a server or a node that exited early (a plant may exit once done)."""
        for server in servers:
            if server.process.poll() is not None:
                raise NmrError(f'discovery server {server.server_id} exited (code {server.process.returncode}):\n'
                               + server.log_path.read_text(errors='replace')[-1000:])
        for k, group in enumerate(self.groups):
            if self._done_at[k] is not None:
                continue  # done, or being stopped
            for name, proc in group.processes.items():
                if proc.poll() is not None and (name != PLANT or (proc.returncode != 0 and not plant_done(group))):
                    raise NmrError(f'robot{self.robots[k]}/{name} exited early (code {proc.returncode}):\n'
                                   + '\n'.join(group.log(name).splitlines()[-15:]))

    def processes(self, servers: Sequence[DiscoveryServer] = ()) -> Dict[tuple, object]:
        """Every process by (robot index from 0, name); server j as (None, 'SERVER#j')."""
        procs = {(k, name): proc for k, g in enumerate(self.groups) for name, proc in g.processes.items()}
        procs.update({(None, f'{SERVER}#{j}'): s.process for j, s in enumerate(servers)})
        return procs


def run_until_done(launch: Launch, timeout: float, work_dir: Path,
                   servers: Sequence[DiscoveryServer] = ()) -> UsageSampler:
    """Start the robots and poll until every plant is done; what the processes used meanwhile."""
    deadline = time.monotonic() + timeout
    usage = UsageSampler()
    # /proc reads cost ~10 us a process: sample 200 processes every second, 4 every 50 ms
    every = max(0.05, 0.005 * 4 * len(launch.groups))
    next_sample = next_poll = 0.0
    while not all(launch.done):
        now = time.monotonic()
        if now >= next_poll:  # reads the plants' and recorders' logs
            launch.poll(now)
            next_poll = now + 0.5
        if now >= next_sample:
            usage.sample({key: p.pid for key, p in launch.processes(servers).items() if p.poll() is None})
            next_sample = now + every
        if now > deadline:
            raise NmrError(f'fleet of {len(launch.groups)} did not finish within {timeout} s (robots not done: '
                           f'{[k for k, d in zip(launch.robots, launch.done) if not d]}); logs in {work_dir / "logs"}')
        launch.check_alive(servers)
        time.sleep(0.05)  # polling child processes, not synchronising on ROS
    return usage

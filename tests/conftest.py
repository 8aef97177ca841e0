"""Fixtures for the integration tests: an isolated ROS domain per test, a probe and a
ProcessGroup on it, a second domain, and a closed-loop runner that starts real node
processes over DDS and reads the bag."""
from __future__ import annotations

import pytest

from nmr_msgs_util.series import load_run
from nmr_sim.studies.demo import run_scenario
from nmr_sim.studies.process_runner import ProcessGroup, allocate_domain
from nmr_sim.studies.scenario import Scenario
from ros_probe import Probe


@pytest.fixture
def domain_id():
    """A ROS_DOMAIN_ID no other test, demo or benchmark holds, so tests may run in
    parallel without cross-talk."""
    with allocate_domain() as domain:
        yield domain


@pytest.fixture
def closed_loop(domain_id, tmp_path):
    """run(**scenario_fields) -> (RunSeries, exit codes, bag path): a recorded closed loop."""
    runs = []

    def run(timeout: float = 120.0, **fields):
        bag = tmp_path / f'run{len(runs)}'
        scenario = Scenario(bag=str(bag), **fields)
        logs = tmp_path / f'logs{len(runs)}'
        codes = run_scenario(scenario, domain_id, logs, timeout)
        for name in (n for n, code in codes.items() if code != 0):  # shown by pytest when the test fails
            print(f'--- {name} exited {codes[name]}; its log ends:\n' + (logs / f'{name}.log').read_text()[-3000:])
        for log in logs.glob('*.log'):   # a run's end or error is one line, never a callback's traceback
            assert EXECUTOR_TRACEBACK not in log.read_text(), f'{log.name}:\n' + log.read_text()[-3000:]
        runs.append(bag)
        return load_run(bag), codes, bag

    return run


# what rclpy's events executor logs of an exception that a callback raised through it
EXECUTOR_TRACEBACK = 'Error occurred at:'


@pytest.fixture
def probe(domain_id):
    """A probe on the test's domain, shut down after the test."""
    p = Probe(domain_id)
    try:
        yield p
    finally:
        p.close()


@pytest.fixture
def nodes(domain_id, tmp_path):
    """A ProcessGroup on the test's domain (logs in tmp_path/logs); every process stopped after."""
    with ProcessGroup(domain_id, tmp_path / 'logs') as group:
        yield group


@pytest.fixture
def extra_domain(domain_id):
    """A second free domain (the test's own is locked, so it cannot come back)."""
    with allocate_domain() as other:
        yield other

"""Fixtures for the integration tests: an isolated ROS domain per test, and a
closed-loop runner that starts real node processes over DDS and reads the bag."""
from __future__ import annotations

import fcntl
import os
from pathlib import Path

import pytest

from nmr_msgs_util.series import load_run
from nmr_sim.demo import run_scenario
from nmr_sim.scenario import Scenario

DOMAIN_RANGE = range(20, 230)
LOCK_DIR = Path('/tmp/nmr_test_domains')


@pytest.fixture
def domain_id():
    """A ROS_DOMAIN_ID no other test process holds (a lock file per id), so
    tests may run in parallel without cross-talk."""
    LOCK_DIR.mkdir(exist_ok=True)
    start = (os.getpid() * 7) % len(DOMAIN_RANGE)
    for i in range(len(DOMAIN_RANGE)):
        domain = DOMAIN_RANGE[(start + i) % len(DOMAIN_RANGE)]
        handle = open(LOCK_DIR / f'{domain}.lock', 'w')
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
    pytest.fail('no free ROS domain id')


@pytest.fixture
def closed_loop(domain_id, tmp_path):
    """run(**scenario_fields) -> (RunSeries, exit codes, bag path): a recorded closed loop."""
    runs = []

    def run(timeout: float = 120.0, **fields):
        bag = tmp_path / f'run{len(runs)}'
        scenario = Scenario(bag=str(bag), **fields)
        codes = run_scenario(scenario, domain_id, tmp_path / f'logs{len(runs)}', timeout)
        runs.append(bag)
        return load_run(bag), codes, bag

    return run

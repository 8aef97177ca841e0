"""Fixtures for the integration tests: an isolated ROS domain per test, and a
closed-loop runner that starts real node processes over DDS and reads the bag."""
from __future__ import annotations

import pytest

from nmr_msgs_util.series import load_run
from nmr_sim.studies.demo import run_scenario
from nmr_sim.studies.process_runner import allocate_domain
from nmr_sim.studies.scenario import Scenario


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
        codes = run_scenario(scenario, domain_id, tmp_path / f'logs{len(runs)}', timeout)
        runs.append(bag)
        return load_run(bag), codes, bag

    return run

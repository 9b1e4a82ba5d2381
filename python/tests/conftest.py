"""Shared fixtures: short simulated runs (a few seconds: every test here must be quick)."""

from __future__ import annotations

import pytest

import clutch

# Long enough for the observers to go through several clutch cycles (one every 2.5 s)
# and for adaptation to switch on and off; short enough to keep the suite fast.
SHORT_RUN_S = 6.0


@pytest.fixture(scope="session")
def realistic() -> clutch.Scenario:
    return clutch.Scenario.realistic(duration=SHORT_RUN_S, seed=7)


@pytest.fixture(scope="session")
def run(realistic: clutch.Scenario) -> clutch.Run:
    return clutch.simulate(realistic)


@pytest.fixture(scope="session")
def config() -> clutch.Config:
    return clutch.Config()

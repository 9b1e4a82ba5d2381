"""simulate(): one call, named arrays, deterministic."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

import clutch


def test_named_arrays_of_the_whole_run(run: clutch.Run, realistic: clutch.Scenario) -> None:
    assert len(run) == realistic.samples == round(realistic.duration / 1e-3) + 1
    for name in clutch.Run.FIELDS:
        a = getattr(run, name)
        assert a.dtype == np.float64 and a.shape == (len(run),), name
        assert np.isfinite(a).all(), name
    assert run.t[0] == 0.0 and run.t[1] == pytest.approx(1e-3)
    # Sample 0 is the rest state: valves closed, chamber A at ambient pressure.
    assert run.u_supp[0] == 0.0 and run.u_ex[0] == 0.0
    assert run.p_a[0] == pytest.approx(realistic.truth.p_0)
    # The loop actually tracks the reference: the clutch opens several millimetres.
    assert run.y.max() > 5e-3 and np.abs(run.reference - run.y).mean() < 1e-3
    assert run.scenario == realistic


def test_deterministic_and_seeded(realistic: clutch.Scenario, run: clutch.Run) -> None:
    assert clutch.simulate(realistic) == run
    other = clutch.simulate(realistic.replace(seed=8))
    assert not np.array_equal(other.y_meas, run.y_meas)
    # The clean scenario's sensor is ideal: the measurement is the truth.
    clean = clutch.simulate(clutch.Scenario.clean(duration=0.5))
    assert np.array_equal(clean.y_meas, clean.y)


@pytest.mark.skipif(importlib.util.find_spec("pandas") is None, reason="pandas is not installed")
def test_to_pandas(run: clutch.Run) -> None:
    df = run.to_pandas()
    assert list(df.columns) == list(clutch.Run.FIELDS) and len(df) == len(run)
    assert np.array_equal(df["p_a"].to_numpy(), run.p_a)

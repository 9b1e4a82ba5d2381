"""clutch.calibrate: a truck's parameters from a recording of it, the observer started from
them, and bad recordings refused with their reason."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import clutch

# The accuracy the project asks of a calibration with the pressure (relative).
TOLERANCE = {"c_supp": 0.01, "c_ex": 0.01, "f": 0.03, "k_z": 0.10, "theta[0]": 0.02, "theta[1]": 0.02, "d": 0.10}


@pytest.fixture(scope="module")
def truck_recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    # Seed 5 of the family of trucks: every calibrated parameter drawn off the datasheet.
    run = clutch.simulate(clutch.Scenario.parse("truck", duration=30.0, seed=5))
    path = tmp_path_factory.mktemp("cal") / "truck-5.mcap"
    clutch.recording_of(run, name="truck").write(path)
    return path


def test_a_truck_recording_gives_back_its_truth(truck_recording: Path, tmp_path: Path) -> None:
    r = clutch.calibrate(truck_recording, with_pressure=True, threads=2)
    assert r.identifiable and r.stop in ("cost", "step", "gradient", "resolution")
    assert [e["parameter"] for e in r.estimates] == list(TOLERANCE)
    for e in r.estimates:
        assert e["truth"] is not None and e["identifiable"] and e["reason"] is None
        err = abs(e["value"] / e["truth"] - 1.0)
        assert err < TOLERANCE[e["parameter"]], (e["parameter"], e["value"], e["truth"])
        assert abs(e["start"] / e["truth"] - 1.0) > err, e["parameter"]  # it moved toward the truth
    assert r.params.c_supp == r.estimate("c_supp")["value"] and r.start == clutch.Params()
    fit = r.fits[0]
    assert fit["pressure_rms"][1] < 2.2e3 < fit["pressure_rms"][0]
    assert len(r.simulated[0]["position"]) == len(clutch.read_recording(truck_recording).measurements)
    assert 0 < fit["samples"] < len(r.simulated[0]["position"])  # from the end of the first vent
    # The observer on that truck's model: the default with the calibrated params, theta0, D0.
    config = r.config()
    assert config.params == r.params and config.theta0 == r.params.theta and config.d0 == r.params.d
    assert config.gains == clutch.Config().gains
    assert r.config(clutch.Config.paper()).gains == clutch.Config.paper().gains
    # The file is the program's --config form and reads back to the same configuration.
    out = r.write(tmp_path / "truck-5.json")
    assert set(json.loads(out.read_text())) == {"params", "theta0", "d0"}
    assert clutch.Config.from_json(out.read_text(), over=clutch.Config()) == config
    assert "| c_supp |" in r.to_markdown() and "identifiable" in r.to_markdown()
    # The same result on one thread.
    one = clutch.calibrate(truck_recording, with_pressure=True, threads=1)
    assert one.estimates == r.estimates and one.params == r.params


def test_the_fit_figure(truck_recording: Path) -> None:
    pytest.importorskip("matplotlib")
    from clutch import figures

    r = clutch.calibrate(truck_recording, params=["c_supp", "c_ex", "f"], threads=2)
    fig = figures.calibration_fit(r, window=(20.0, 25.0))
    assert len(fig.axes) == 4 and "truck-5.mcap" in fig.axes[0].get_title()
    model = fig.axes[2].lines[-1]
    assert model.get_label() == "calibrated model" and len(np.asarray(model.get_ydata())) > 4000


def test_several_starts_keep_the_fit_of_lowest_cost(truck_recording: Path) -> None:
    names = ["c_supp", "c_ex", "f"]
    r = clutch.calibrate(truck_recording, params=names, with_pressure=True, threads=2, starts=3)
    assert len(r.starts) == 3 and [s["kept"] for s in r.starts].count(True) == 1
    kept = next(s for s in r.starts if s["kept"])
    assert kept["cost"] == r.cost[1] and all(s["cost"] >= kept["cost"] for s in r.starts)
    assert kept["values"] == [e["value"] for e in r.estimates]
    # The starting model first, then every parameter 1.35 times up, then down.
    first = [e["start"] for e in r.estimates]
    assert r.starts[0]["start"] == first
    for s, factor in zip(r.starts[1:], (np.exp(0.3), np.exp(-0.3))):
        assert np.allclose(np.divide(s["start"], first), factor, rtol=1e-12)
    assert "## Starts" in r.to_markdown()
    with pytest.raises(clutch.CalibrationError, match="starts") as e:
        clutch.calibrate(truck_recording, params=names, starts=0)
    assert e.value.kind == "settings"


def test_bad_recordings_and_settings_are_refused(truck_recording: Path, tmp_path: Path) -> None:
    rec = clutch.read_recording(truck_recording)
    m = rec.measurements
    no_p = clutch.Measurements({**m.as_dict(), "p_a_meas": np.full(len(m), np.nan)})
    clutch.Recording(no_p, metadata=rec.metadata).write(tmp_path / "no-p.mcap")
    with pytest.raises(clutch.CalibrationError, match="no chamber-A pressure") as e:
        clutch.calibrate(tmp_path / "no-p.mcap", with_pressure=True)
    assert e.value.kind == "no_pressure"
    with pytest.raises(clutch.ConfigError, match="unknown parameter"):
        clutch.calibrate(truck_recording, params=["k_zz"])
    with pytest.raises(FileNotFoundError):
        clutch.calibrate(tmp_path / "missing.mcap")
    # The program's study calibrates per run; Python says how to do it instead.
    root = Path(__file__).resolve().parents[2]
    entries = '{"observers": [{"name": "c", "calibrated": {"pressure": "required"}}]}'
    with pytest.raises(clutch.ConfigError, match="clutch.calibrate"):
        clutch.load_observers(entries)
    with pytest.raises(clutch.ConfigError, match="part of the truth"):  # the study's file has an oracle too
        clutch.load_observers(root / "docs" / "studies" / "calibration.json")
    short = clutch.Measurements({k: v[:2000] for k, v in m.as_dict().items()})
    clutch.Recording(short).write(tmp_path / "short.mcap")
    with pytest.raises(clutch.CalibrationError) as e:
        clutch.calibrate(tmp_path / "short.mcap")
    assert e.value.kind == "data"

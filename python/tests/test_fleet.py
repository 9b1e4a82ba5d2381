"""Fleet replay: many recordings locally on all cores and through a Dask LocalCluster,
with a damaged and a missing file among them."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import clutch


@pytest.fixture(scope="module")
def fleet(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Three simulated recordings (seeds 1-3, 12 s) in a folder, and a copy of the first cut
    in the middle (damaged)."""
    d = tmp_path_factory.mktemp("fleet")
    for seed in (1, 2, 3):
        sc = clutch.Scenario.realistic(duration=12.0, seed=seed)
        clutch.recording_of(clutch.simulate(sc), {}, {}, name="realistic").write(d / f"truck{seed}.mcap")
    data = (d / "truck1.mcap").read_bytes()
    (d / "truck9-cut.mcap").write_bytes(data[: len(data) // 2])
    return d


OBSERVERS = {"default": clutch.Config(), "paper": clutch.Config.paper()}


def check_rows(df: Any, fleet: Path) -> None:
    assert list(df.columns) == list(clutch.fleet.COLUMNS)
    by_file = {Path(f).name: g for f, g in df.groupby("file")}
    assert sorted(by_file) == ["missing.mcap", "truck1.mcap", "truck2.mcap", "truck3.mcap", "truck9-cut.mcap"]
    for name in ("truck1.mcap", "truck2.mcap", "truck3.mcap"):
        g = by_file[name]
        assert list(g["status"]) == ["ok", "ok"] and list(g["observer"]) == ["default", "paper"]
        assert (g["samples"] == 12001).all()
        assert all(math.isfinite(x) for x in g["d_hat"])
        # Table V over the last 10 s, against the truth and the measured pressure (kPa), as
        # numpy computes it from the output (whose estimates are float32: 0.02 Pa).
        rec = clutch.read_recording(g["output"].iloc[0])
        assert rec.truth is not None
        t = rec.measurements.t
        w = t >= t[-1] - 10.0 - 1e-9
        for _, row in g.iterrows():
            p_hat = rec.estimates[row["observer"]].p_hat_a
            e_true = np.abs(p_hat - rec.truth.p_a)[w] / 1e3
            e_meas = np.abs(p_hat - rec.measurements.p_a_meas)[w] / 1e3
            for got, want in ((row["max_vs_true_kpa"], e_true.max()), (row["mean_vs_true_kpa"], e_true.mean()),
                              (row["max_vs_measured_kpa"], e_meas.max()),
                              (row["mean_vs_measured_kpa"], e_meas.mean())):
                assert abs(got - want) < 1e-4, (name, row["observer"], got, want)
    cut = by_file["truck9-cut.mcap"]
    assert list(cut["status"]) == ["damaged", "damaged"] and 0 < cut["samples"].iloc[0] < 12001
    # Replayed beside its planned output, which is not written.
    assert {Path(o).name for o in cut["output"]} == {"truck9-cut.damaged.mcap"}
    assert not (Path(cut["output"].iloc[0]).parent / "truck9-cut.mcap").exists()
    assert "truncated" in cut["error"].iloc[0] or "damaged" in cut["error"].iloc[0]
    missing = by_file["missing.mcap"]
    assert list(missing["status"]) == ["failed"] and missing["observer"].isna().all()
    assert "missing.mcap" in missing["error"].iloc[0]


def test_replay_many_locally(fleet: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    df = clutch.replay_many([fleet, fleet / "missing.mcap"], OBSERVERS, out_dir=out, threads=2)
    check_rows(df, fleet)
    # One output per replayed input, each the file a single replay writes.
    assert sorted(p.name for p in out.iterdir()) == [
        "truck1.mcap", "truck2.mcap", "truck3.mcap", "truck9-cut.damaged.mcap"]
    single = tmp_path / "single.mcap"
    clutch.replay(fleet / "truck2.mcap", single, OBSERVERS)
    assert single.read_bytes() == (out / "truck2.mcap").read_bytes()
    back = clutch.read_recording(out / "truck2.mcap")
    assert sorted(back.estimates) == ["default", "paper"] and back.truth is not None
    # A glob names the same files; inputs with one file name twice are refused first.
    by_glob = clutch.replay_many(str(fleet / "truck[12].mcap"), OBSERVERS, out_dir=tmp_path / "glob")
    assert sorted(Path(f).name for f in set(by_glob["file"])) == ["truck1.mcap", "truck2.mcap"]
    with pytest.raises(clutch.InputError, match="would both write"):
        clutch.replay_many([fleet / "truck1.mcap", out / "truck1.mcap"], OBSERVERS, out_dir=tmp_path / "x")
    with pytest.raises(clutch.InputError, match="threads must be at least 1"):
        clutch.replay_many([fleet], OBSERVERS, out_dir=tmp_path / "z", threads=0)
    assert not (tmp_path / "z").exists()
    with pytest.raises(clutch.ConfigError):
        clutch.replay_many([fleet], [("a", clutch.Config()), ("a", clutch.Config())], out_dir=tmp_path / "y")


@pytest.mark.filterwarnings("ignore::DeprecationWarning")
@pytest.mark.filterwarnings("ignore::ResourceWarning")
@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_replay_many_on_a_dask_cluster(fleet: Path, tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address="127.0.0.1:0", host="127.0.0.1") as cluster:
        with distributed.Client(cluster) as client:
            df = clutch.replay_many([fleet, fleet / "missing.mcap"], OBSERVERS, out_dir=tmp_path / "dask",
                                    client=client)
    check_rows(df, fleet)
    local = clutch.replay_many([fleet, fleet / "missing.mcap"], OBSERVERS, out_dir=tmp_path / "local")
    # The same rows (but the wall times and output folders) and the same output bytes.
    cols = [c for c in df.columns if c not in ("wall_s", "output")]
    assert df[cols].fillna(-1).equals(local[cols].fillna(-1))
    for name in ("truck1.mcap", "truck3.mcap", "truck9-cut.damaged.mcap"):
        assert (tmp_path / "dask" / name).read_bytes() == (tmp_path / "local" / name).read_bytes(), name
    assert np.isfinite(df["theta_hat_1"].dropna()).all()

"""python -m clutch: experiment and figures, and a clean error for a missing file."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("matplotlib")


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "clutch", *args], capture_output=True, text=True, timeout=120)


def test_experiment_then_figures(tmp_path: Path) -> None:
    mcap = tmp_path / "run.mcap"
    r = run("experiment", "--duration", "2", "--out", str(mcap))
    assert r.returncode == 0, r.stderr
    assert mcap.stat().st_size > 10_000
    r = run("figures", str(mcap), "--out", str(tmp_path / "figs"), "--last", "1")
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in (tmp_path / "figs").iterdir()) == ["fig4.png", "fig5.png", "fig6.png"]


def test_missing_file_is_a_one_line_error(tmp_path: Path) -> None:
    r = run("figures", str(tmp_path / "missing.mcap"))
    assert r.returncode == 1
    assert r.stderr.startswith("python -m clutch: error:") and "missing.mcap" in r.stderr
    assert "Traceback" not in r.stderr

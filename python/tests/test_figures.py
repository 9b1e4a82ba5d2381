"""Fig. 4-6 as PNG files, from a Recording and from an MCAP file (Agg, nothing shown)."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("matplotlib")

import clutch  # noqa: E402
from clutch import figures  # noqa: E402

# A 800x600-ish PNG with curves and text is tens of kB; an empty canvas is a few kB.
MIN_PNG_BYTES = 15_000


@pytest.fixture(scope="module")
def recording(realistic: clutch.Scenario) -> clutch.Recording:
    return clutch.run_experiment(realistic.replace(duration=3.0))


def check(paths: list[Path]) -> None:
    assert [p.name for p in paths] == ["fig4.png", "fig5.png", "fig6.png"]
    for p in paths:
        data = p.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > MIN_PNG_BYTES, p


def test_figures_from_a_recording(recording: clutch.Recording, tmp_path: Path) -> None:
    check(figures.figures(recording, tmp_path / "figs", last=2.0))


def test_figures_from_an_mcap_file(recording: clutch.Recording, tmp_path: Path) -> None:
    recording.write(tmp_path / "run.mcap")
    check(figures.figures(tmp_path / "run.mcap", tmp_path / "out"))


def test_single_figures_return_matplotlib_figures(recording: clutch.Recording) -> None:
    fig = figures.fig4(recording, observer="reduced_ic1", last=1.0)
    assert len(fig.axes) == 3 and "reduced_ic1" in fig.axes[0].get_title()
    assert len(figures.fig6(recording).axes[0].lines) == 1 + len(recording.estimates)
    with pytest.raises(KeyError):
        figures.fig4(recording, observer="nobody")

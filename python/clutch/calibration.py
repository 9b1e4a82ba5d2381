"""Calibration: a truck's parameters identified from recorded runs (``clutch calibrate``,
docs/calibration.md), in Rust with the GIL released. ::

    result = clutch.calibrate(["bench.mcap"], with_pressure=True)
    print(result.to_markdown())                  # estimates, standard errors, the fit
    config = result.config()                     # the default observer on that truck's model
    result.write("truck-7.json")                 # the program's --config form
    clutch.figures.calibration_fit(result, "fit.png")
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from . import _clutch
from ._clutch import Config, Params
from .errors import CalibrationError

__all__ = ["CalibrationResult", "calibrate"]

PathLike = Union[str, "os.PathLike[str]"]
F64 = npt.NDArray[np.float64]


class CalibrationResult:
    """What a calibration found.

    Attributes:
        paths: the recordings, in order.
        estimates: one ``dict`` per estimated parameter: ``parameter`` (its name as
            ``--params`` spells it), ``unit``, ``start``, ``value``, ``standard_error``
            (SI), ``relative_error``, ``truth`` (the simulated truth where the recordings
            carry one, else ``None``), ``identifiable`` and ``reason`` (why not, else
            ``None``).
        params: the calibrated model (:class:`~clutch.Params`): the starting model with the
            estimates. ``start``: the starting model.
        identifiable: whether every estimated parameter is.
        correlation: correlation matrix of the estimates (lists, in the order of
            ``estimates``); ``directions``: ``(relative singular value, components)`` of the
            cost's directions, best determined first.
        fits: one ``dict`` per recording: ``samples``, ``pressure_samples``, ``vents``,
            ``position_rms`` and ``pressure_rms`` as ``(start, fit)`` (m, Pa).
        simulated: per recording, the calibrated model's ``position`` and ``pressure`` at
            every sample (numpy arrays).
        residual_variance, robust, blocks, iterations, evaluations, stop, cost: the fit's
            statistics and the optimiser's run.
        starts: one ``dict`` per starting point, the starting model first: ``start`` and
            ``values`` (the estimated parameters where it began and where its fit ended, in
            the order of ``estimates``), ``cost`` at its minimum (``None`` if it failed,
            ``error`` then says why) and ``kept`` (the fit of lowest cost).
    """

    paths: List[str]
    estimates: List[Dict[str, Any]]
    params: Params
    start: Params
    identifiable: bool
    correlation: List[List[float]]
    directions: List[Tuple[float, List[float]]]
    fits: List[Dict[str, Any]]
    simulated: List[Dict[str, F64]]
    residual_variance: float
    robust: bool
    blocks: int
    iterations: int
    evaluations: int
    stop: str
    cost: Tuple[float, float]
    starts: List[Dict[str, Any]]

    def __init__(self, data: Dict[str, Any]) -> None:
        self._markdown: str = data.pop("markdown")
        self._config_json: str = data.pop("config_json")
        for k, v in data.items():
            setattr(self, k, v)

    def estimate(self, parameter: str) -> Dict[str, Any]:
        """The estimate of ``parameter`` (``"c_supp"``, ``"theta[0]"``, ...)."""
        for e in self.estimates:
            if e["parameter"] == parameter:
                return e
        raise KeyError(f"{parameter!r} was not estimated; estimated: {[e['parameter'] for e in self.estimates]}")

    def require_identifiable(self) -> None:
        """Raise :class:`~clutch.CalibrationError` (``kind == "not_identifiable"``) naming each
        estimated parameter the recordings do not determine, with why."""
        bad = [f"{e['parameter']} ({e['reason']})" for e in self.estimates if not e["identifiable"]]
        if bad:
            raise CalibrationError("not identifiable from these recordings: " + "; ".join(bad), "not_identifiable")

    def config(self, base: Optional[Config] = None) -> Config:
        """``base`` (default ``Config()``, the recommended observer) with the calibrated
        model as its nominal one and the calibrated ``theta``, ``D`` as its initial
        estimates: what ``clutch calibrate --out`` writes, read over ``base``."""
        return Config.from_json(self._config_json, over=base if base is not None else Config())

    def to_json(self) -> str:
        """The calibrated model in the program's ``--config`` form (``params``, ``theta0``,
        ``d0``), as ``clutch calibrate --out`` writes it."""
        return self._config_json

    def write(self, path: PathLike) -> Path:
        """Write :meth:`to_json` to ``path`` (replaced only once written whole), after
        :meth:`require_identifiable`."""
        self.require_identifiable()
        target = Path(path)
        temp = target.with_name(f".{target.name}.tmp")
        temp.write_text(self._config_json, encoding="utf-8")
        os.replace(temp, target)
        return target

    def to_markdown(self) -> str:
        """The report ``clutch calibrate`` prints: estimates, standard errors, which are
        identifiable and why not, the fit, correlations and directions."""
        return self._markdown

    def __repr__(self) -> str:
        names = ", ".join(e["parameter"] for e in self.estimates)
        ok = "identifiable" if self.identifiable else "NOT all identifiable"
        return f"<CalibrationResult: {names} from {len(self.paths)} recording(s), {ok}>"


def calibrate(
    paths: Union[PathLike, Sequence[PathLike]],
    params: Optional[Sequence[str]] = None,
    *,
    with_pressure: Optional[bool] = None,
    threads: Optional[int] = None,
    starts: int = 1,
) -> CalibrationResult:
    """Identify ``params`` (default ``c_supp, c_ex, f, k_z, theta, d``) of the plant model
    (17) from the recordings at ``paths`` by minimising the output error of the model driven
    by their recorded duties (Levenberg-Marquardt; docs/calibration.md).

    ``with_pressure``: ``True`` compares the chamber-A pressure too and requires it in every
    recording (a test bench or an instrumented truck), ``False`` the position alone (as a
    production truck records; some parameters are then not identifiable), ``None`` (default)
    the pressure where it was recorded. The result does not depend on ``threads``.
    ``starts`` (1 to 17): fit from the starting model and from others around it (every
    parameter 1.35 times up, down, then in balanced patterns) and keep the fit of lowest
    cost, against a local minimum when the start may be far off; each costs a whole fit.

    A recording that cannot drive the model, a fit that does not converge or bad settings
    raise :class:`~clutch.CalibrationError`; a file that cannot be read
    :class:`~clutch.RecordingError` or an ``OSError``. Parameters that are not identifiable
    are reported in the result (``identifiable``, each estimate's ``reason``), and
    :meth:`CalibrationResult.write` refuses them.
    """
    many = [paths] if isinstance(paths, (str, os.PathLike)) else list(paths)
    pressure = "where_recorded" if with_pressure is None else ("required" if with_pressure else "ignored")
    data = _clutch.calibrate(
        [os.fspath(p) for p in many], None if params is None else list(params), pressure, threads, starts
    )
    return CalibrationResult(data)

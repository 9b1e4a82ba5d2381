"""Simulation: :func:`simulate` runs a :class:`~clutch.Scenario` in Rust and returns a
:class:`Run` of named numpy arrays."""

from __future__ import annotations

from typing import TYPE_CHECKING, ClassVar, Mapping, Optional

import numpy as np
import numpy.typing as npt

from . import _clutch
from ._clutch import RUN_FIELDS, Scenario
from ._columns import Columns

__all__ = ["Run", "simulate"]

F64 = npt.NDArray[np.float64]


class Run(Columns):
    """A simulated run, one float64 array per signal, all of the same length (sample 0 is
    the initial state at ``t = 0``).

    Attributes:
        t: sample times, s.
        y_meas: measured position, m (what the observer sees).
        u_supp, u_ex: PWM duties applied during the interval that ended at each sample.
        p_a_meas: measured chamber-A pressure, Pa (validation only).
        reference: reference position, m.
        y, v, z, m_a, m_b: the true state (m, m/s, -, kg, kg).
        p_a, p_b: the true chamber pressures, Pa.
        scenario: the scenario that produced the run (``None`` if unknown).
    """

    # The columns come from the Rust simulator's table (``RUN_FIELDS``): float64 arrays.
    FIELDS: ClassVar[tuple[str, ...]] = tuple(RUN_FIELDS)
    scenario: Optional[Scenario]

    if TYPE_CHECKING:
        def __getattr__(self, name: str) -> F64: ...

    def __init__(self, columns: "Mapping[str, npt.ArrayLike]", scenario: Optional[Scenario] = None) -> None:
        super().__init__(columns)
        self.scenario = scenario


def simulate(scenario: Optional[Scenario] = None) -> Run:
    """Run ``scenario`` (default: ``Scenario()``, the realistic 150 s run) in Rust, the GIL
    released, and return every sample as arrays in one call."""
    sc = scenario if scenario is not None else Scenario()
    return Run(_clutch.simulate(sc), sc)

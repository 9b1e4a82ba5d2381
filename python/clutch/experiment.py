"""The paper's experiment (Section IV) from Python: simulate a scenario, run observers over
its samples, and Table V as the Rust program computes it."""

from __future__ import annotations

from typing import Dict, Mapping, Optional, Sequence, Tuple, Union

from . import _clutch
from ._clutch import Config, Scenario, comparison_observers, paper_observers, table_v
from .observer import Estimates
from .recording import Estimator, Measurements, Recording, Truth
from .simulation import Run

__all__ = ["run_experiment", "paper_observers", "comparison_observers", "table_v", "recording_of"]


def recording_of(
    run: Run,
    estimates: Optional[Mapping[str, Estimates]] = None,
    configs: Optional[Mapping[str, Estimator]] = None,
    name: str = "custom",
) -> Recording:
    """A :class:`Recording` of a simulated run and the estimates of observers on it (the
    layout of a file: measurements, truth, ``/estimate/<name>``), with the metadata the Rust
    program writes: the scenario (called ``name``), its nominal and true parameters
    (``params``, ``truth_params``) and the configuration of each observer in ``configs``."""
    measurements = Measurements({"t": run.t, "position": run.y_meas, "u_supp": run.u_supp,
                                 "u_ex": run.u_ex, "p_a_meas": run.p_a_meas})
    truth = Truth({"t": run.t, "y": run.y, "v": run.v, "z": run.z, "m_a": run.m_a, "m_b": run.m_b,
                   "p_a": run.p_a, "p_b": run.p_b})
    metadata: Dict[str, Dict[str, str]] = {}
    if run.scenario is not None:
        metadata = _clutch.simulation_metadata(run.scenario, list((configs or {}).items()), name)
    est = {}
    for name, e in (estimates or {}).items():
        est[name] = Estimates(e.as_dict(), t=run.t)
    return Recording(measurements, truth, est, metadata)


def run_experiment(
    scenario: Optional[Scenario] = None,
    observers: Union[Mapping[str, Estimator], Sequence[Tuple[str, Estimator]], None] = None,
) -> Recording:
    """Simulate ``scenario`` (default: the realistic 150 s run) with each observer (name ->
    ``Config``; default: :func:`comparison_observers`, the paper's four and the project's
    default from both initial conditions) fed every sample as it is simulated, in Rust with
    the GIL released: a :class:`Recording` with the measurements, the truth and every
    observer's estimates, ready for :mod:`clutch.figures` or :meth:`Recording.write`.

    A scenario whose controller is fed an observer's estimates
    (``Scenario(feedback="name")`` or ``Scenario.parse("realistic@name")``) needs that
    observer among ``observers`` (:class:`~clutch.ParamError`, ``kind ==
    "feedback_observer"``, otherwise)."""
    sc = scenario if scenario is not None else Scenario()
    obs = list(observers.items()) if isinstance(observers, Mapping) else list(observers or comparison_observers())
    columns, estimates = _clutch.simulate_observed(sc, obs)
    run = Run(columns, sc)
    est = {name: Estimates(cols, t=run.t) for name, cols in estimates}
    return recording_of(run, est, dict(obs))

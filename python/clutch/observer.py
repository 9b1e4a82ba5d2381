"""The observer: :func:`run_observer` for whole arrays (one call, the GIL released) and
the stepping :class:`~clutch.Observer` for one sample at a time."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, ClassVar, Optional

import numpy as np
import numpy.typing as npt

from . import _clutch
from ._clutch import ESTIMATE_FIELDS, STATUS_LABELS, Config, Estimate, Observer, ObserverState
from ._columns import Columns

__all__ = ["Estimates", "run_observer", "Observer", "Estimate", "ObserverState", "STATUS_LABELS", "ESTIMATE_FIELDS"]

F64 = npt.NDArray[np.float64]


class Estimates(Columns):
    """Every estimate of a run, one array per field, index-aligned with the input samples
    (index 0 is the initial estimate).

    Attributes:
        y_hat, v_hat, z_hat: position (m), velocity (m/s) and LuGre state estimates.
        m_hat_a, m_hat_b: chamber air-mass estimates, kg.
        p_hat_a, p_hat_b: chamber pressure estimates, Pa.
        theta_hat_1, theta_hat_2: load-parameter estimates.
        d_hat: damping estimate, N s/m.
        adapting: bool, whether adaptation ran in the sample's interval.
        status: uint8 status codes, indices into ``STATUS_LABELS`` (255: a label this
            version does not know, from a file written elsewhere).
        t: sample times, s, when known (from a recording), else ``None``.
    """

    # The scalar fields come from the Rust field table (``ESTIMATE_FIELDS``); their arrays
    # are float64 attributes of the same names.
    FIELDS: ClassVar[tuple[str, ...]] = (*ESTIMATE_FIELDS, "adapting", "status")
    adapting: npt.NDArray[np.bool_]
    status: npt.NDArray[np.uint8]
    t: Optional[F64]

    if TYPE_CHECKING:
        def __getattr__(self, name: str) -> F64: ...

    def __init__(self, columns: "dict[str, Any]", t: Optional[npt.ArrayLike] = None) -> None:
        super().__init__(columns)
        self.t = None if t is None else np.asarray(t, dtype=np.float64)

    def status_labels(self) -> npt.NDArray[np.str_]:
        """The status of every sample as its label (``"ok"``, ``"rejected_jump"``, ...)."""
        labels = np.array(list(STATUS_LABELS) + ["other"])
        codes = np.minimum(self.status.astype(np.intp), len(STATUS_LABELS))
        return labels[codes]

    def as_dict(self) -> "dict[str, npt.NDArray[Any]]":
        """The arrays by name, ``t`` first when known."""
        d = super().as_dict()
        return d if self.t is None else {"t": self.t, **d}


def run_observer(config: Config, position: npt.ArrayLike, u_supp: npt.ArrayLike, u_ex: npt.ArrayLike) -> Estimates:
    """Run the observer over a whole recording in one call, in Rust, the GIL released.

    ``position`` (m) and the duties ``u_supp``, ``u_ex`` (applied during the interval that
    ended at each sample) are 1-D float64 arrays of equal length (float32 is converted).
    Sample 0 starts the observer; every later one goes through ``Observer.update``. Bad
    arrays raise :class:`~clutch.InputError`, an unusable first sample
    :class:`~clutch.ConfigError`.
    """
    return Estimates(_clutch.run_observer(config, position, u_supp, u_ex))

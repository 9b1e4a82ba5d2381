"""Proposition 1's tools: the gain condition (30), the Lyapunov function (26) along a run,
and load curves from the basis of Appendix A."""

from __future__ import annotations

from typing import Any, Optional, Tuple

import numpy as np
import numpy.typing as npt

from . import _clutch
from ._clutch import GainCondition, Gains, Params, gain_condition

__all__ = ["GainCondition", "gain_condition", "lyapunov", "load_curve"]

_TRUTH = ("y", "v", "z", "m_a", "m_b")
_ESTIMATE = ("y_hat", "v_hat", "z_hat", "m_hat_a", "m_hat_b", "theta_hat_1", "theta_hat_2", "d_hat")


def _fields(obj: Any, names: Tuple[str, ...]) -> "dict[str, npt.NDArray[np.float64]]":
    get = obj.__getitem__ if isinstance(obj, dict) else lambda n: getattr(obj, n)
    return {n: np.atleast_1d(np.asarray(get(n), dtype=np.float64)) for n in names}


def lyapunov(
    params: Params, gains: Gains, truth: Any, estimate: Any, *, alpha: Optional[float] = None
) -> Optional[npt.NDArray[np.float64]]:
    """The Lyapunov function V of (26) for the true state ``truth`` and the estimate
    ``estimate``, elementwise.

    ``truth`` is anything with ``y``, ``v``, ``z``, ``m_a``, ``m_b`` (a
    :class:`~clutch.Run`, a :class:`~clutch.Truth`, a dict of floats or arrays); the true
    ``theta`` and ``d`` come from ``params`` (the truth's parameters). ``estimate`` has
    ``y_hat`` ... ``d_hat`` (an :class:`~clutch.Estimates`, an :class:`~clutch.Estimate`,
    a dict). ``alpha`` defaults to the best one of :func:`gain_condition`. Returns a
    float64 array, or ``None`` where (26) is undefined (``l_m = 0``).
    """
    return _clutch.lyapunov(params, gains, _fields(truth, _TRUTH), _fields(estimate, _ESTIMATE), alpha)


def load_curve(params: Params, y: npt.ArrayLike, theta: Tuple[float, float]) -> npt.NDArray[np.float64]:
    """The clutch load ``phi(y)^T theta`` (N) at positions ``y`` (m), with the load basis
    of ``params`` (its knots)."""
    phi1, phi2 = _clutch.load_basis(params, np.atleast_1d(np.asarray(y, dtype=np.float64)))
    return phi1 * theta[0] + phi2 * theta[1]

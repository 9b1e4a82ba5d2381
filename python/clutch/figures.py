"""The paper's figures from a recording (needs matplotlib: ``pip install clutch[figures]``).

- :func:`fig4`: estimates against the truth and the measurement over the last seconds
  (position, velocity, chamber-A pressure), as the paper's Fig. 4.
- :func:`fig5`: parameter convergence (``theta_hat_1``, ``theta_hat_2``, ``D_hat``) of
  every observer, both initial conditions, as Fig. 5.
- :func:`fig6`: the load curves ``phi(y)^T theta_hat`` at the end of the run against the
  true curve, as Fig. 6.
- :func:`figures`: all three as PNG files, from a :class:`~clutch.Recording` or an MCAP
  file; also ``python -m clutch figures run.mcap --out figs/``.

Rendering uses the non-interactive Agg backend: nothing is displayed.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, List, Optional, Union

import numpy as np

from .lyapunov import load_curve
from .recording import Recording, read_recording

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

__all__ = ["fig4", "fig5", "fig6", "figures"]

Source = Union[Recording, str, "os.PathLike[str]"]


def _figure(rows: int, height: float) -> "tuple[Figure, Any]":
    try:
        from matplotlib.figure import Figure
        from matplotlib.backends.backend_agg import FigureCanvasAgg
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("clutch.figures needs matplotlib: pip install 'clutch[figures]'") from e
    fig = Figure(figsize=(8.0, height), constrained_layout=True)
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    return fig, axes


def _load(source: Source) -> Recording:
    return source if isinstance(source, Recording) else read_recording(source)


def _pick(rec: Recording, observer: Optional[str]) -> str:
    if not rec.estimates:
        raise ValueError("the recording has no estimates: replay it with observers first")
    if observer is not None:
        if observer not in rec.estimates:
            raise KeyError(f"no estimates of {observer!r}; the recording has {sorted(rec.estimates)}")
        return observer
    full = sorted(n for n in rec.estimates if n.startswith("full"))
    return full[0] if full else sorted(rec.estimates)[0]


def fig4(source: Source, path: Union[str, "os.PathLike[str]", None] = None, *, last: float = 10.0,
         observer: Optional[str] = None) -> "Figure":
    """Fig. 4: position, velocity and chamber-A pressure of ``observer`` (default: the
    first full-order one) against the truth and the measurement over the last ``last``
    seconds. Saved as PNG to ``path`` if given."""
    rec = _load(source)
    name = _pick(rec, observer)
    est = rec.estimates[name]
    m = rec.measurements
    t = m.t
    sel = t >= t[-1] - last
    fig, (ax_y, ax_v, ax_p) = _figure(3, 7.5)
    ax_y.plot(t[sel], m.position[sel] * 1e3, color="0.6", lw=0.8, label="measured y")
    if np.isfinite(m.p_a_meas[sel]).any():
        ax_p.plot(t[sel], m.p_a_meas[sel] / 1e3, color="0.6", lw=0.6, label="measured $p_A$")
    if rec.truth is not None:
        ax_y.plot(t[sel], rec.truth.y[sel] * 1e3, "k", lw=1.0, label="true y")
        ax_v.plot(t[sel], rec.truth.v[sel] * 1e3, "k", lw=1.0, label="true v")
        ax_p.plot(t[sel], rec.truth.p_a[sel] / 1e3, "k", lw=1.0, label="true $p_A$")
    ax_y.plot(t[sel], est.y_hat[sel] * 1e3, "C0--", lw=1.0, label=r"$\hat y$")
    ax_v.plot(t[sel], est.v_hat[sel] * 1e3, "C0--", lw=1.0, label=r"$\hat v$")
    ax_p.plot(t[sel], est.p_hat_a[sel] / 1e3, "C0--", lw=1.0, label=r"$\hat p_A$")
    ax_y.set_ylabel("position [mm]")
    ax_v.set_ylabel("velocity [mm/s]")
    ax_p.set_ylabel("$p_A$ [kPa]")
    ax_p.set_xlabel("time [s]")
    for ax in (ax_y, ax_v, ax_p):
        ax.legend(loc="upper right", fontsize="small")
        ax.grid(alpha=0.3)
    ax_y.set_title(f"Fig. 4: estimates of {name} against truth and measurement")
    if path is not None:
        fig.savefig(os.fspath(path), dpi=120)
    return fig


def fig5(source: Source, path: Union[str, "os.PathLike[str]", None] = None) -> "Figure":
    """Fig. 5: ``theta_hat_1``, ``theta_hat_2`` and ``D_hat`` of every observer over the
    run, with the true values. Saved as PNG to ``path`` if given."""
    rec = _load(source)
    if not rec.estimates:
        raise ValueError("the recording has no estimates: replay it with observers first")
    truth = rec.true_params()
    fig, axes = _figure(3, 7.5)
    for i, (name, est) in enumerate(sorted(rec.estimates.items())):
        t = est.t if est.t is not None else rec.measurements.t
        style = "-" if name.startswith("full") else "--"
        for ax, y in zip(axes, (est.theta_hat_1, est.theta_hat_2, est.d_hat)):
            ax.plot(t, y, style, color=f"C{i}", lw=1.0, label=name)
    for ax, value, label in zip(axes, (truth.theta[0], truth.theta[1], truth.d),
                                (r"$\hat\theta_1$", r"$\hat\theta_2$", r"$\hat D$ [N s/m]")):
        ax.axhline(value, color="k", lw=0.8, ls=":", label="true")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize="small", ncol=2)
    axes[-1].set_xlabel("time [s]")
    axes[0].set_title("Fig. 5: parameter convergence from both initial conditions")
    if path is not None:
        fig.savefig(os.fspath(path), dpi=120)
    return fig


def fig6(source: Source, path: Union[str, "os.PathLike[str]", None] = None) -> "Figure":
    """Fig. 6: the load curve ``phi(y)^T theta_hat`` of every observer at the end of the
    run against the true curve ``phi(y)^T theta``. Saved as PNG to ``path`` if given."""
    rec = _load(source)
    if not rec.estimates:
        raise ValueError("the recording has no estimates: replay it with observers first")
    truth = rec.true_params()
    y = np.linspace(0.0, truth.y_max, 301)
    fig, (ax,) = _figure(1, 4.5)
    ax.plot(y * 1e3, load_curve(truth, y, truth.theta) / 1e3, "k", lw=1.5, label="true")
    for i, (name, est) in enumerate(sorted(rec.estimates.items())):
        theta = (float(est.theta_hat_1[-1]), float(est.theta_hat_2[-1]))
        style = "-" if name.startswith("full") else "--"
        ax.plot(y * 1e3, load_curve(truth, y, theta) / 1e3, style, color=f"C{i}", lw=1.0, label=name)
    ax.set_xlabel("position [mm]")
    ax.set_ylabel("clutch load [kN]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    ax.set_title("Fig. 6: estimated load curves at the end of the run")
    if path is not None:
        fig.savefig(os.fspath(path), dpi=120)
    return fig


def figures(source: Source, out: Union[str, "os.PathLike[str]"] = ".", *, last: float = 10.0) -> List[Path]:
    """Write ``fig4.png``, ``fig5.png`` and ``fig6.png`` for ``source`` (a
    :class:`~clutch.Recording` or the path of an MCAP file with estimates) into the
    directory ``out`` (created if needed); returns the paths."""
    rec = _load(source)
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / "fig4.png", out_dir / "fig5.png", out_dir / "fig6.png"]
    fig4(rec, paths[0], last=last)
    fig5(rec, paths[1])
    fig6(rec, paths[2])
    return paths

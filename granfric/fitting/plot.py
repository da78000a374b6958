"""Figures of fits to one run (matplotlib, Agg): data and fits, a zoom on the first step and the residuals
(:func:`plot_fits`); the profile likelihoods, one panel per parameter (:func:`plot_profiles`)."""
from __future__ import annotations

import io
from collections.abc import Mapping, Sequence

import numpy as np

from granfric.fitting.lsq import FitResult
from granfric.fitting.profile import LEVELS, Profile

__all__ = ["plot_fits", "plot_profiles"]

#: the zoom shows this fraction of the time after the first step (and as much before it, at most 20 s)
ZOOM_FRACTION = 0.25


def plot_fits(results: Sequence[FitResult], fmt: str = "png") -> bytes:
    """The figure of ``results`` (fits of one run) as bytes in the format ``fmt`` (png, pdf, svg)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    first = results[0]
    t, mu = first.t, first.observed
    tb = first.segments.t[1]
    span = ZOOM_FRACTION * (t[-1] - tb)
    zoom = (t >= tb - min(20.0, span)) & (t <= tb + span)
    fig, (ax0, ax1, ax2) = plt.subplots(3, 1, figsize=(8, 9))
    for ax, keep in ((ax0, np.ones_like(t, dtype=bool)), (ax1, zoom)):
        ax.plot(t[keep], mu[keep], lw=0.4, color="0.5", label=f"data ({first.data})")
        for r in results:
            ax.plot(t[keep], r.fitted[keep], lw=1.2, label=f"{r.model} (rms {r.rms:.2g})")
        ax.set_ylabel("friction mu")
    for ts in first.segments.step_times:
        ax0.axvline(ts, color="0.8", lw=0.8, zorder=0)
    ax0.legend(fontsize=8)
    steps = ", ".join(f"{v:.3g}" for v in first.segments.V)
    ax0.set_title(f"{first.data}: load-point velocity {steps} um/s")
    ax1.set_title("zoom on the first step", fontsize=9)
    for r in results:
        ax2.plot(t, r.residuals, lw=0.4, label=r.model)
    ax2.axhline(0.0, color="k", lw=0.6)
    ax2.set_ylabel("residual mu")
    ax2.set_xlabel("t (s)")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=110)
    plt.close(fig)
    return buf.getvalue()


def plot_profiles(profiles: Sequence[tuple[str, Mapping[str, Profile]]], fmt: str = "png") -> bytes:
    """The profile likelihoods of fits, one row per ``(model, profiles)`` and one panel per parameter:
    ``Delta chi^2`` against the value held, the parabola of the linear error, the 68 % and 95 % levels."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ncol = max(len(p) for _, p in profiles)
    fig, axes = plt.subplots(len(profiles), ncol, figsize=(3.0 * ncol, 2.8 * len(profiles)), squeeze=False)
    for row, (model, prof) in zip(axes, profiles):
        for ax, p in zip(row, prof.values()):
            ax.plot(p.grid, p.delta_chi2, "o-", ms=3, lw=1.0, label="profile")
            if np.isfinite(p.error) and p.error > 0:
                x = np.linspace(p.grid[0], p.grid[-1], 200)
                ax.plot(x, ((x - p.value) / p.error) ** 2, lw=0.8, ls="--", color="0.4", label="linear")
            for level in LEVELS.values():
                ax.axhline(level, color="0.7", lw=0.6)
            ax.set_ylim(-0.5, max(10.0, min(30.0, float(np.nanmax(p.delta_chi2)) * 1.05)))
            ax.set_xlabel(f"{p.name} ({p.unit})")
            ax.set_title(f"{model}: {'determined' if p.determined else 'NOT determined'}", fontsize=8)
        row[0].set_ylabel("Delta chi^2")
        row[0].legend(fontsize=7)
        for ax in row[len(prof):]:
            ax.set_visible(False)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=110)
    plt.close(fig)
    return buf.getvalue()

"""A figure of fits to one run: data and fits, a zoom on the first step, the residuals (matplotlib, Agg)."""
from __future__ import annotations

import io
from collections.abc import Sequence

import numpy as np

from granfric.fitting.lsq import FitResult

__all__ = ["plot_fits"]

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

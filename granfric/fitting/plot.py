"""Figures of fits to one run (matplotlib, Agg): data and fits, a zoom on the first step and the residuals
(:func:`plot_fits`); the profile likelihoods, one panel per parameter (:func:`plot_profiles`); the corner
plot of an MCMC posterior (:func:`plot_corner`)."""
from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from granfric.fitting.lsq import FitResult
from granfric.fitting.profile import LEVELS, Profile

if TYPE_CHECKING:
    from granfric.fitting.posterior import Posterior

__all__ = ["plot_corner", "plot_fits", "plot_profiles"]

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


#: bins of the corner plot's histograms
CORNER_BINS = 30


def _ellipse(cov2: np.ndarray, n: int = 100) -> np.ndarray:
    """Points ``(2, n)`` of the 1-sigma ellipse ``d^T C^-1 d = 1`` of the 2x2 covariance ``cov2``."""
    vals, vecs = np.linalg.eigh(cov2)
    u = np.linspace(0.0, 2.0 * np.pi, n)
    return vecs @ (np.sqrt(np.clip(vals, 0.0, None))[:, None] * np.vstack([np.cos(u), np.sin(u)]))


def _corner_cell(ax, post: Posterior, cov: np.ndarray, i: int, j: int) -> None:
    """One panel below the diagonal: the samples of parameter ``j`` (x) and ``i`` (y) as a 2-D histogram,
    the optimum and its linear 1-sigma ellipse."""
    s = post.samples
    ax.hist2d(s[:, j], s[:, i], bins=CORNER_BINS, cmap="Greys")
    xj, xi = post.optimum[post.names[j]], post.optimum[post.names[i]]
    ax.plot(xj, xi, "+", color="tab:red", ms=9)
    c2 = cov[np.ix_([j, i], [j, i])]
    if np.all(np.isfinite(c2)) and np.all(np.diag(c2) > 0):
        e = _ellipse(c2)
        ax.plot(xj + e[0], xi + e[1], color="tab:red", lw=0.9)


def _corner_diagonal(ax, post: Posterior, i: int) -> None:
    """A diagonal panel: the marginal histogram, its 16/50/84 % quantiles, the optimum and its linear +-1 sigma."""
    n = post.names[i]
    ax.hist(post.samples[:, i], bins=CORNER_BINS, histtype="step", color="k", density=True)
    for q in (post.q16[n], post.median[n], post.q84[n]):
        ax.axvline(q, color="k", ls="--", lw=0.7)
    x, e = post.optimum[n], post.linear_error[n]
    ax.axvline(x, color="tab:red", lw=1.0)
    if np.isfinite(e):
        ax.axvspan(x - e, x + e, color="tab:red", alpha=0.12, lw=0)
    ax.set_yticks([])
    ax.set_title(f"{n} = {post.median[n]:.4g} -{post.median[n] - post.q16[n]:.2g} +{post.q84[n] - post.median[n]:.2g}",
                 fontsize=7)


def plot_corner(post: Posterior, covariance: np.ndarray, title: str = "", fmt: str = "png") -> bytes:
    """The corner plot of an MCMC posterior: marginal histograms on the diagonal (dashed: the 16, 50, 84 %
    quantiles), 2-D histograms of each pair below it; in red the least-squares optimum, its linear +-1 sigma
    band and the 1-sigma ellipses of the linear ``covariance`` (order of ``post.names``)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = len(post.names)
    fig, axes = plt.subplots(p, p, figsize=(1.9 * p + 1, 1.9 * p + 1), squeeze=False)
    for i in range(p):
        for j in range(p):
            ax = axes[i, j]
            if j > i:
                ax.set_visible(False)
            elif i == j:
                _corner_diagonal(ax, post, i)
            else:
                _corner_cell(ax, post, covariance, i, j)
            if i == p - 1:
                ax.set_xlabel(f"{post.names[j]} ({post.units[post.names[j]]})", fontsize=7)
            if j == 0 and i > 0:
                ax.set_ylabel(f"{post.names[i]} ({post.units[post.names[i]]})", fontsize=7)
            ax.tick_params(labelsize=5)
    fig.suptitle(title or f"posterior: {post.walkers} walkers x {post.steps} steps (red: optimum, linear 1 sigma)",
                 fontsize=9)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=110)
    plt.close(fig)
    return buf.getvalue()

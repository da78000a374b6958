"""The computed cycles of the report: the bifurcation diagram at k = 800 N/m and the bistable zone.

The continuation of :mod:`granfric.cycles` replaces what long runs could only bracket: the
branch of unstable cycles born at the subcritical Hopf point V_H, its grazing (the cycle first
touches v = 0 and sticks) and the fold of cycles V_F where it meets the stable stick-slip branch.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from granfric.report.html import Markup, figure, number, paragraph, table

if TYPE_CHECKING:
    from granfric.cycles.continuation import CycleContinuation

__all__ = ["CyclesResult", "Windows", "bistable_windows", "compute_cycles", "cycles_parts"]

#: the V range of the continuation at k = 800 N/m (the fig:f7 sweep's ends, m/s)
F7_RANGE = (90e-6, 115e-6)
#: Hopf velocities of the fold curve drawn on the f12 phase diagram (m/s; the subcritical part of dry_fit)
FOLD_CURVE_V = tuple(np.geomspace(1e-5, 6e-4, 6))


#: each window's continuation in V looks for the fold in V_H < V < FOLD_SEARCH V_H
FOLD_SEARCH = 1.5


@dataclass(frozen=True)
class Windows:
    """The bistable windows ``V_H .. V_F`` at ``k = k*(V_H)`` (SI; NaN where no fold, ``notes`` say why)."""

    k: np.ndarray
    V_hopf: np.ndarray
    V_fold: np.ndarray
    notes: list


def bistable_windows(p, V) -> Windows:
    """At each Hopf velocity ``V_H`` of ``V``: ``k = k*(V_H)`` and the first fold of the branch in V from it.

    Each is a continuation of :func:`granfric.continue_cycles` in V at fixed k, from the Hopf point
    ``V_H`` and ended at its first fold; a supercritical Hopf point has no fold beside it.
    """
    from granfric.analysis.hopf import hopf_curve
    from granfric.cycles.continuation import continue_cycles

    V = np.asarray(V, dtype=float)
    ks = np.asarray(hopf_curve(p, V, certify="none").k_star, dtype=float)
    V_fold, notes = np.full(V.shape, np.nan), []
    for i, (Vh, k) in enumerate(zip(V, ks)):
        res = continue_cycles(p.replace(k=float(k)), "V", Vh * (1 - 1e-3), Vh * FOLD_SEARCH, start="hopf",
                              stop_at="fold", progress=False)
        hopf = res.special("hopf")[0]
        folds = res.special("fold")
        if "supercritical" in hopf.note or not folds:
            notes.append(f"V = {Vh:.6g} m/s: no fold of cycles below {FOLD_SEARCH} V_H ({hopf.note.split(',')[0]})")
            continue
        V_fold[i] = folds[0].value
    return Windows(k=ks, V_hopf=V, V_fold=V_fold, notes=notes)


@dataclass(frozen=True)
class CyclesResult:
    """The continuation at k = 800 N/m, the fold curve of the f12 preset, and their cost (s)."""

    continuation: CycleContinuation
    windows: Windows | None
    seconds: float
    fold_seconds: float


def compute_cycles(k: float, f12=None, quick: bool = False, progress: bool = False) -> CyclesResult:
    """Continue the dry set's cycles in V at ``k``; the fold curve of f12's preset when ``f12`` is given.

    ``quick``: every other point of :data:`FOLD_CURVE_V`.
    """
    from granfric.cycles.continuation import continue_cycles
    from granfric.model.params import preset

    t0 = time.perf_counter()
    cont = continue_cycles(preset("dry").replace(k=k), "V", *F7_RANGE, progress=progress)
    t1 = time.perf_counter()
    fc = None
    if f12 is not None:
        fc = bistable_windows(f12.result.params, FOLD_CURVE_V[::2] if quick else FOLD_CURVE_V)
    return CyclesResult(cont, fc, t1 - t0, time.perf_counter() - t1)


def _f7_points(f7) -> list:
    """The final states of the fig:f7 sweep: (V, (max - min)/2 of the spring force, label)."""
    out = []
    for r in f7.result.runs:
        s = r.summary
        if s is None or not np.isfinite(s.force_amplitude):
            continue
        lab = f"simulated, dz = {r.dz * 1e6:.3g} um" if r.dz is not None else "simulated"
        out.append((r.sweep_value, s.force_amplitude, lab))
    return out


def _bifurcation_png(res: CyclesResult, f7, VH: float) -> bytes:
    from granfric.report.cycle_plots import bifurcation_axes
    from granfric.report.plots import figure_bytes, pyplot

    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.4), gridspec_kw=dict(width_ratios=[1.4, 1]))
    try:
        pts = _f7_points(f7) if f7 is not None else None
        bifurcation_axes(axes[0], res.continuation, scale=VH, xlabel="V / V_H", points=pts, half=True)
        axes[0].set_title("k = 800 N/m (dry): cycles against V", fontsize=9)
        bifurcation_axes(axes[1], res.continuation, scale=VH, xlabel="V / V_H", half=True)
        fold = res.continuation.special("fold")
        if fold:
            w = fold[0].value / VH - 1
            axes[1].set_xlim(1 - 0.5 * w, 1 + 1.5 * w)
        axes[1].set_title("the window V_H .. V_F", fontsize=9)
        axes[1].get_legend().remove()
        fig.tight_layout()
        return figure_bytes(fig, "png")
    finally:
        plt.close(fig)


def _phase_png(f12, fc) -> bytes:
    from granfric.report.plots import figure_bytes, pyplot

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8.0, 4.8))
    try:
        f12.result.phase.plot(ax=ax, title="f12 (dry_fit): the simulated phase diagram with the fold of cycles")
        ok = np.isfinite(fc.V_fold)
        if ok.any():
            ax.plot(fc.V_fold[ok], fc.k[ok], color="tab:orange", lw=1.8, marker="D", ms=4,
                    label="fold of cycles (edge of the bistable zone)")
            for vh, vf, k in zip(fc.V_hopf[ok], fc.V_fold[ok], fc.k[ok]):
                ax.plot([vh, vf], [k, k], color="tab:orange", lw=4, alpha=0.35, solid_capstyle="butt")
        ax.legend(fontsize=7, loc="best")
        fig.tight_layout()
        return figure_bytes(fig, "png")
    finally:
        plt.close(fig)


def _window_rows(cont, VH: float) -> list:
    rows = []
    for sp in cont.special_points:
        mu = "" if sp.cycle is None else ", ".join(f"{abs(m):.6f}" for m in sp.cycle.multipliers)
        rows.append([sp.type, f"{sp.value:.10g}", f"{sp.value / VH - 1:+.6e}", number(sp.period, 9),
                     number(0.5 * sp.amplitude, 6), mu, sp.note])
    return rows


def cycles_parts(res: CyclesResult, f7, f12, VH: float, bench_upper: float | None) -> list[Markup]:
    """The paragraphs, table and figures of the computed cycles."""
    cont = res.continuation
    fold, graze = cont.special("fold"), cont.special("grazing")
    out = [paragraph(
        f"Cycles computed as objects (granfric.cycles): Newton on the return map of the section v = V, its "
        f"Jacobian from the engine's variational equations with their jumps at every stick and release, "
        f"followed by pseudo-arclength continuation in V from the Hopf point ({cont.stats['points']} cycles, "
        f"{cont.stats['engine_runs']} engine runs, {res.seconds:.1f} s in this run).")]
    if fold:
        VF = fold[0].value
        txt = (f"The branch of unstable cycles born at V_H grows, grazes v = 0 at V_G = "
               f"{graze[0].value:.10g} m/s" if graze else "The branch grows")
        out.append(paragraph(
            txt + f" and turns at the fold of cycles V_F = {VF:.10g} m/s, where it meets the stable stick-slip "
            f"branch: the bistable window is V_H .. V_F = [{VH:.10g}, {VF:.10g}] m/s, width {VF - VH:.4g} m/s = "
            f"{(VF - VH) / VH:.4%} of V_H."
            + (f" The brute-force benchmark (continuation of long runs plus bisection) recorded V_upper = "
               f"{bench_upper:.7g} m/s: {abs(VF - bench_upper) / VF:.1e} from V_F." if bench_upper else "")))
    out.append(table(["point", "V (m/s)", "V/V_H - 1", "period (s)", "amplitude (max-min)/2 (N)",
                      "|multipliers|", "note"], _window_rows(cont, VH),
                     caption="Special points of the branch at k = 800 N/m"))
    out.append(figure(_bifurcation_png(res, f7, VH),
                      "Bifurcation diagram at k = 800 N/m (dry): stable cycles solid, unstable dashed, steady "
                      "sliding on the axis; the crosses are the final states of the fig:f7 sweep for its two "
                      "perturbations. Right: the window V_H .. V_F enlarged.", anchor="fig-bifurcation"))
    fc = res.windows
    if fc is not None and f12 is not None and f12.result.phase is not None:
        ok = np.isfinite(fc.V_fold)
        rows = [[f"{k:.6g}", f"{vh:.6g}", f"{vf:.6g}" if np.isfinite(vf) else "—",
                 f"{vf / vh - 1:.4e}" if np.isfinite(vf) else "—"] for k, vh, vf in zip(fc.k, fc.V_hopf, fc.V_fold)]
        out.append(paragraph(
            f"The fold of cycles across the subcritical Hopf points of f12's preset ({int(ok.sum())} of "
            f"{len(fc.k)} points, {res.fold_seconds:.1f} s): each point is a continuation in V at k = k*(V_H) "
            "ended at its first fold. Between k*(V) and this curve steady sliding and stick-slip are both "
            "stable; the phase diagram's single small perturbation reads that zone as steady."
            + (" " + " ".join(fc.notes) if fc.notes else "")))
        out.append(table(["k (N/m)", "V_H (m/s)", "V_F (m/s)", "V_F/V_H - 1"], rows,
                         caption="Fold of cycles, dry_fit"))
        out.append(figure(_phase_png(f12, fc), "The f12 phase diagram with k*(V) and the fold of cycles: the "
                          "shaded segments are the bistable windows V_H .. V_F.", anchor="fig-fold-curve"))
    return out

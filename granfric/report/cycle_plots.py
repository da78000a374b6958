"""Bifurcation diagrams of cycles and the fold-of-cycles curve, rendered with matplotlib (Agg)."""
from __future__ import annotations

import numpy as np

from granfric.report.plots import figure_bytes, pyplot

__all__ = ["bifurcation_axes", "bifurcation_plot", "fold_curve_axes", "fold_curve_plot"]

#: marker per special point type
_MARKS = {"hopf": ("o", "k", "Hopf"), "grazing": ("s", "tab:purple", "grazing"),
          "fold": ("D", "tab:orange", "fold of cycles"), "period_doubling": ("^", "tab:green", "period doubling")}


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Maximal runs ``[i, j]`` (inclusive) of equal values of ``mask``."""
    out, i = [], 0
    while i < len(mask):
        j = i
        while j + 1 < len(mask) and mask[j + 1] == mask[i]:
            j += 1
        out.append((i, j))
        i = j + 1
    return out


def _filled(flags: list) -> list[bool]:
    """Undecided stabilities (None) take the last decided one (the next one at the start)."""
    first = next((f for f in flags if f is not None), False)
    out, last = [], first
    for f in flags:
        last = last if f is None else f
        out.append(bool(last))
    return out


def _steady_axes(ax, cont, scale: float) -> None:
    """Steady sliding at amplitude 0: solid where it is stable, dashed where it is not."""
    from granfric.analysis.hopf import jacobian_at

    vals = np.concatenate([np.asarray(b.values) for b in cont.branches]) if cont.branches else np.array([cont.lo])
    x = np.linspace(min(vals.min(), cont.lo), max(vals.max(), cont.hi), 200)
    values = [cont.params.replace(**{cont.name: float(v)}) for v in x]
    st = np.array([np.all(np.linalg.eigvals(jacobian_at(q)).real < 0) for q in values])
    for i, j in _runs(st):
        ax.plot(x[max(i - 1, 0):j + 1] / scale, np.zeros(j + 1 - max(i - 1, 0)), color="0.3", lw=1.2,
                ls="-" if st[i] else "--")
    ax.plot([], [], color="0.3", lw=1.2, label="steady sliding (solid: stable)")


def bifurcation_axes(ax, cont, *, scale: float = 1.0, xlabel: str | None = None, points=None,
                     half: bool = False) -> None:
    """Spring-force amplitude against the parameter: stable branches solid, unstable dashed, points marked.

    Parameters
    ----------
    ax : matplotlib Axes
    cont : CycleContinuation
    scale : float
        The parameter axis is ``value / scale`` (e.g. ``V_H`` for V in units of the Hopf velocity).
    points : list of (value, amplitude, label), optional
        Simulated final states drawn over the branches (in the units of the amplitude axis).
    half : bool
        Plot ``(max - min)/2`` of the spring force (the convention of fig:f7) instead of ``max - min``.
    """
    f = 0.5 if half else 1.0
    for b in cont.branches:
        x = np.asarray(b.values) / scale
        y = f * np.array([c.amplitude for c in b.points])
        st = np.array(_filled([c.stable for c in b.points]))
        for i, j in _runs(st):
            lo, hi = max(i - 1, 0), j  # join the runs at their common point
            ax.plot(x[lo:hi + 1], y[lo:hi + 1], color="tab:blue", lw=1.8, ls="-" if st[i] else "--",
                    label=None)
    _steady_axes(ax, cont, scale)
    ax.plot([], [], color="tab:blue", lw=1.8, ls="-", label="stable cycles")
    ax.plot([], [], color="tab:blue", lw=1.8, ls="--", label="unstable cycles")
    for kind, (mk, col, lab) in _MARKS.items():
        sps = cont.special(kind)
        if sps:
            ax.plot([s.value / scale for s in sps], [f * s.amplitude for s in sps], ls="none", marker=mk, color=col,
                    ms=7, mfc="white" if kind == "grazing" else col, label=lab)
    labels = sorted({lab for _v, _a, lab in points or []})
    for lab, col in zip(labels, ("tab:red", "tab:green", "tab:brown", "tab:pink")):
        pts = [(v, a) for v, a, la in points or [] if la == lab]
        ax.plot([v / scale for v, _a in pts], [a for _v, a in pts], ls="none", marker="x", color=col, ms=7,
                label=lab)
    ax.set_xlabel(xlabel or cont.name)
    ax.set_ylabel("spring-force amplitude " + ("(max - min)/2" if half else "max - min") + " (N)")
    ax.legend(fontsize=8)


def bifurcation_plot(cont, path: str, title: str, *, scale: float = 1.0, xlabel: str | None = None,
                     points=None) -> bytes:
    """:func:`bifurcation_axes` on a new figure, rendered for ``path``'s format."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.4))
    try:
        bifurcation_axes(ax, cont, scale=scale, xlabel=xlabel, points=points)
        ax.set_title(title)
        fig.tight_layout()
        return figure_bytes(fig, path)
    finally:
        plt.close(fig)


def fold_curve_axes(ax, fc, *, label: str = "fold of cycles (edge of the bistable zone)") -> None:
    """The fold curve ``(p1, p2)`` of a :class:`~granfric.cycles.fold_curve.FoldCurve`, its Bautin end marked."""
    ax.plot([pt.p1 for pt in fc.points], [pt.p2 for pt in fc.points], color="tab:orange", lw=1.8, marker="D",
            ms=3, label=label)
    for sp in fc.special("bautin"):
        ax.plot([sp.p1], [sp.p2], ls="none", marker="o", color="k", ms=6, label="Bautin point")


def fold_curve_plot(fc, path: str, title: str) -> bytes:
    """The fold curve with the Hopf curve ``k*(V)`` when its parameters are ``(V, k)``, for ``path``'s format."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 4.4))
    try:
        if fc.names == ("V", "k"):
            from granfric.analysis.hopf import hopf_curve

            p1 = np.array([pt.p1 for pt in fc.points])
            V = np.linspace(p1.min(), p1.max(), 60) if p1.size > 1 else p1
            hopf = hopf_curve(fc.params, V, certify="none")
            ax.plot(V, hopf.k_star, "k-", lw=1.5, label=r"Hopf curve $k^*(V)$")
        fold_curve_axes(ax, fc)
        ax.set_xlabel(f"{fc.names[0]} ({fc.units[0]})")
        ax.set_ylabel(f"{fc.names[1]} ({fc.units[1]})")
        ax.set_title(title)
        ax.legend(fontsize=8)
        fig.tight_layout()
        return figure_bytes(fig, path)
    finally:
        plt.close(fig)

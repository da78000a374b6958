"""A 2-D slice of a scan store: the regime of every point, with the analytic k*(V) when the axes are V and k.

k*(V) is the store's own ``k_star`` along the slice (:func:`granfric.analysis.hopf.critical_stiffness` at each
point; for the paper's model Eq. 9, Eq. 10 without inertia).
"""
from __future__ import annotations

import json
import os

import numpy as np

from granfric.model.params import ParameterError

__all__ = ["REGIME_COLOURS", "plot_scan", "plot_slice", "select_slice"]

#: regime name -> colour of its cells
REGIME_COLOURS = {"not computed": "white", "failed": "black", "steady": "tab:blue", "stick-slip": "tab:red",
                  "oscillating": "tab:green", "undecided": "tab:gray", "v reached 0": "tab:purple"}


def select_slice(ds, x: str, y: str, at: dict[str, float] | None = None):
    """``(slice, chosen)``: the Dataset ``ds`` at the coordinates nearest ``at`` (every axis
    other than ``x`` and ``y`` must be given, unless it has one value), and those coordinates.

    Raises
    ------
    ParameterError
        ``x``, ``y`` or a name of ``at`` not an axis of the store, ``x == y``, an axis not fixed.
    """
    at = dict(at or {})
    axes = list(ds.regime.dims)
    ds = ds.drop_dims([d for d in ds.dims if d not in axes])
    for name in (x, y, *at):
        if name not in axes:
            raise ParameterError(f"{name!r} is not an axis of the store; its axes: {', '.join(axes)}")
    if x == y:
        raise ParameterError(f"--x and --y are both {x!r}: a slice needs two different axes")
    if x in at or y in at:
        raise ParameterError(f"--at fixes {x if x in at else y!r}, an axis of the plot")
    for name in axes:
        if name not in (x, y) and name not in at:
            if ds.sizes[name] != 1:
                raise ParameterError(f"axis {name!r} has {ds.sizes[name]} values: fix it with --at {name}=VALUE")
            at[name] = float(ds[name].values[0])
    sl = ds.sel({n: v for n, v in at.items()}, method="nearest") if at else ds
    chosen = {n: float(sl[n].values) for n in at}
    return sl.transpose(y, x), chosen


def _edges(c: np.ndarray, log: bool) -> np.ndarray:
    """Cell edges around the coordinates ``c`` (geometric means on a log axis)."""
    if c.size == 1:
        return np.array([c[0] / 1.2, c[0] * 1.2]) if log else np.array([c[0] - 0.5, c[0] + 0.5])
    t = np.log(c) if log else c
    mid = 0.5 * (t[1:] + t[:-1])
    e = np.concatenate([[2 * t[0] - mid[0]], mid, [2 * t[-1] - mid[-1]]])
    return np.exp(e) if log else e


def plot_slice(store: str | os.PathLike, x: str, y: str, at: dict[str, float] | None = None, out=None):
    """Draw the regime over the ``(x, y)`` slice of the scan ``store`` at ``at`` (nearest values).

    Over a (V, k) slice the store's analytic k*(V) at the slice's V is drawn.
    Returns the matplotlib Axes; with ``out`` the figure is
    also written there (format from the suffix).
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    from granfric.scan.store import open_scan
    ds = open_scan(store)
    sl, chosen = select_slice(ds, x, y, at)
    legend = {int(k): v for k, v in json.loads(ds.regime.attrs["legend"]).items()}
    codes = sorted(legend)
    cmap = ListedColormap([REGIME_COLOURS.get(legend[c], "tab:purple") for c in codes])
    idx = np.searchsorted(codes, sl.regime.values.astype(int))
    logs = {n: ds[n].attrs.get("spacing") == "log" or _all_positive_geometric(ds[n].values) for n in (x, y)}
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    ex, ey = _edges(sl[x].values, logs[x]), _edges(sl[y].values, logs[y])
    ax.pcolormesh(ex, ey, idx, cmap=cmap, vmin=-0.5, vmax=len(codes) - 0.5, shading="flat")
    for c in codes:
        if (sl.regime.values == c).any():
            ax.plot([], [], "s", color=cmap(codes.index(c)), label=legend[c])
    _draw_k_star(ax, sl, x, y)
    ax.set_xlim(ex[0], ex[-1])
    ax.set_ylim(ey[0], ey[-1])
    ax.set_xscale("log" if logs[x] else "linear")
    ax.set_yscale("log" if logs[y] else "linear")
    ax.set_xlabel(f"{x} ({ds[x].attrs.get('units', '')})")
    ax.set_ylabel(f"{y} ({ds[y].attrs.get('units', '')})")
    if chosen:
        ax.set_title(", ".join(f"{n} = {v:.4g} {ds[n].attrs.get('units', '')}" for n, v in chosen.items()),
                     fontsize=9)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    fig.tight_layout()
    if out is not None:
        fig.savefig(out, dpi=120)
    return ax


#: the public name of :func:`plot_slice`
plot_scan = plot_slice


def _all_positive_geometric(c: np.ndarray) -> bool:
    """An explicit axis that is evenly spaced in log (e.g. a phase diagram's)."""
    if c.size < 3 or np.any(c <= 0):
        return False
    r = np.diff(np.log(c))
    return bool(np.allclose(r, r[0], rtol=1e-9))


def _draw_k_star(ax, sl, x: str, y: str) -> None:
    """k*(V) over a (V, k) slice: the store's ``k_star`` along V (k* does not depend on k: any computed k of
    each V; with inertia, or without for a quasi-static scan)."""
    if {x, y} != {"V", "k"}:
        return
    ks = sl.k_star.transpose("k", "V").values
    line = np.array([col[np.isfinite(col)][0] if np.isfinite(col).any() else np.nan for col in ks.T])
    if not np.isfinite(line).any():
        return
    V = sl["V"].values
    label = r"$k^*(V)$, analytic (store)"
    if x == "V":
        ax.plot(V, line, "k-", lw=1.5, label=label)
    else:
        ax.plot(line, V, "k-", lw=1.5, label=label)

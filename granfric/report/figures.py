"""Figures of the paper regenerated from the built-in scenes (matplotlib, Agg, PNG).

:func:`make_figure` runs the built-in scene named after a figure's LaTeX label
(``"f2"`` or ``"fig:f2"``) and draws it with :func:`plot_scene`; the plot kind
is the scene's ``[output] plot``:

``timeseries``
    one panel per requested series (``s``, ``x``, ``spring_force``, ``v``,
    ``z``) against time, one line per run (e.g. per perturbation ``dz``);
``force_velocity``
    friction force ``F(z, v)`` (Eq. 2) against slider velocity over the last
    complete slip (``fig:f1``);
``slip_velocity``
    slider velocity during the last complete slip of each run, aligned at the
    slip start (``fig:f3``);
``amplitude``
    spring-force amplitude ``(max - min)/2`` after the transient against the
    swept parameter, one curve per perturbation (``fig:f7``), with the
    analytic Hopf velocity where ``k*(V) = k``;
``phase_diagram``
    the simulated (V, k) diagram with ``k*(V)`` (Eq. 9) and ``k*_qs(V)``
    (Eq. 10) drawn over it (``fig:f11``, ``fig:f12``).

Files are written atomically (temporary file, then rename).
"""
from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np

from granfric.report.plots import figure_bytes, pyplot

__all__ = ["FIGURE_LABELS", "make_all", "make_figure", "plot_scene", "save_figure"]

#: the paper's figure labels that have a built-in scene
FIGURE_LABELS = ("f1", "f2", "f3", "f4", "f5", "f6", "f7", "f8", "f9", "f10", "f11", "f12", "frelax")

#: series name -> (axis label, factor from SI)
_SERIES = {
    "s": ("spring elongation s (um)", 1e6),
    "x": ("horizontal position x (um)", 1e6),
    "spring_force": ("spring force k s (mN)", 1e3),
    "v": ("slider velocity v (um/s)", 1e6),
    "z": ("vertical position z (um)", 1e6),
}


@cache
def _friction():
    """``F(z, v, *params)`` of Eq. (2) (N), lambdified from :func:`granfric.model.equations.friction`."""
    import sympy as sp

    from granfric.model.equations import PARAM_SYMBOLS, STATE, friction
    _s, v, z = STATE
    return sp.lambdify((z, v, *PARAM_SYMBOLS), friction(z, v), modules="numpy")


def _title(result) -> str:
    import textwrap
    sc = result.scene
    fig = f"{sc.figure}: " if sc.figure else ""
    return textwrap.fill(f"{fig}{sc.description}", 90)


def _label(run) -> str:
    """Legend label of a run: the swept value and/or the perturbation, with units."""
    parts = []
    if run.sweep_value is not None:
        param = run.label.split("=")[0]
        if param == "V":
            parts.append(f"V = {run.sweep_value * 1e6:.4g} um/s")
        elif param == "k":
            parts.append(f"k = {run.sweep_value:.4g} N/m")
        else:
            parts.append(f"{param} = {run.sweep_value:.4g}")
    if run.dz is not None:
        parts.append(f"epsilon = {-run.dz * 1e6:.3g} um")
    return ", ".join(parts) or run.label


def _last_slip(res):
    """(t_start, t_stop) of the last complete slip (a slip followed by a stick), or None."""
    tr = list(res.transitions)
    for i in range(len(tr) - 1, 0, -1):
        if tr[i][1] == "stick" and tr[i - 1][1] == "slip":
            return tr[i - 1][0], tr[i][0]
    return None


def _slip_samples(result):
    """``(run, t_start, t, v, z)`` over the last complete slip of every run that has one."""
    for run in result.runs:
        r = run.result
        sl = _last_slip(r)
        if sl is None:
            continue
        t = np.asarray(r.t)
        m = (t >= sl[0]) & (t <= sl[1])
        yield run, sl[0], t[m], np.asarray(r.v)[m], np.asarray(r.z)[m]


def _timeseries(result, plt):
    sc = result.scene
    state = sc.params.model.state
    names = [n for n in (sc.output.series or ("s", "v", state[0])) if n in _SERIES or n in state]
    fig, axes = plt.subplots(len(names), 1, sharex=True, figsize=(7.0, 1.9 * len(names) + 0.8),
                             squeeze=False)
    win = sc.output.plot_window
    for run in result.runs:
        r = run.result
        t = np.asarray(r.t)
        sel = np.ones_like(t, dtype=bool) if win is None else (t >= win[0]) & (t <= win[1])
        for ax, name in zip(axes[:, 0], names):
            label, fac = _SERIES.get(name, (name, 1.0))      # a model file's state variable: as it is
            ax.plot(t[sel], fac * np.asarray(r.column(name) if name in state else getattr(r, name))[sel], lw=1.0,
                    label=_label(run) if len(result.runs) > 1 else None)
            ax.set_ylabel(label, fontsize=8)
    if sc.drive.hold_from is not None:
        for ax in axes[:, 0]:
            ax.axvline(sc.drive.hold_from, color="0.5", ls=":", lw=1)
    axes[-1, 0].set_xlabel("time t (s)")
    if len(result.runs) > 1:
        axes[0, 0].legend(fontsize=7)
    fig.suptitle(_title(result), fontsize=9)
    fig.tight_layout()
    return fig


def _force_velocity(result, plt):
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    for run, _t0, _t, v, z in _slip_samples(result):
        F = _friction()(z, v, *run.params.as_dict().values())
        ax.plot(1e6 * v, 1e3 * F, lw=1.2, label=_label(run) if len(result.runs) > 1 else None)
        i = int(np.argmax(v))
        ax.annotate("", xy=(1e6 * v[i // 2 + 1], 1e3 * F[i // 2 + 1]), xytext=(1e6 * v[i // 2], 1e3 * F[i // 2]),
                    arrowprops=dict(arrowstyle="->"))
    ax.set_xlabel("slider velocity v (um/s)")
    ax.set_ylabel("friction force F(z, v) (mN), Eq. (2)")
    ax.set_title(_title(result) + "\n(last complete slip; F_d = 0)", fontsize=9)
    if len(result.runs) > 1:
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def _slip_velocity(result, plt):
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    for run, t0, t, v, _z in _slip_samples(result):
        ax.plot(1e3 * (t - t0), 1e3 * v, lw=1.2, label=_label(run))
    ax.set_xlabel("time since slip start (ms)")
    ax.set_ylabel("slider velocity v (mm/s)")
    ax.set_title(_title(result), fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def _amplitude(result, plt):
    sc = result.scene
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    dzs = sorted({run.dz for run in result.runs}, key=lambda d: (d is None, abs(d or 0)))
    for d in dzs:
        runs = [r for r in result.runs if r.dz == d]
        x = np.array([r.sweep_value for r in runs])
        amp = np.array([np.nan if r.summary is None else r.summary.force_amplitude for r in runs])
        reg = [r.summary.regime if r.summary else None for r in runs]
        lab = "" if d is None else f"epsilon = {-d * 1e6:.3g} um"
        line, = ax.plot(x * (1e6 if sc.sweep.param == "V" else 1.0), 1e3 * amp, "-o", ms=4, label=lab)
        for xi, ai, ri in zip(x, amp, reg):
            if ri == "stick-slip":
                ax.plot(xi * (1e6 if sc.sweep.param == "V" else 1.0), 1e3 * ai, "o", ms=7, mfc="none",
                        mec=line.get_color())
    if sc.sweep.param == "V":
        from scipy.optimize import brentq

        from granfric.analysis.numeric import k_star
        p = result.params
        lo, hi = min(sc.sweep.values), max(sc.sweep.values)
        f = lambda V: float(k_star(p, V=V)) - p.k
        try:
            if np.sign(f(lo)) != np.sign(f(hi)):
                vc = brentq(f, lo, hi, xtol=1e-12 * hi)
                ax.axvline(vc * 1e6, color="k", ls="--", lw=1,
                           label=f"Hopf point k*(V) = k: V = {vc * 1e6:.4g} um/s")
        except ValueError:
            pass
        ax.set_xlabel("drive velocity V (um/s)")
    else:
        ax.set_xlabel(sc.sweep.param)
    ax.set_ylabel("spring-force amplitude (max - min)/2 (mN)")
    ax.set_title(_title(result) + "\n(open circles: stick-slip)", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def plot_scene(result, kind: str | None = None):
    """Draw a :class:`granfric.SceneResult`; returns the matplotlib Figure.

    Parameters
    ----------
    result : SceneResult
    kind : str, optional
        Plot kind (module docstring); default the scene's ``[output] plot``,
        or ``"timeseries"`` when it has none.

    Raises
    ------
    ValueError
        When the result has nothing to draw for that kind.
    """
    plt = pyplot()
    kind = kind or result.scene.output.plot or ("phase_diagram" if result.phase is not None else "timeseries")
    if kind == "phase_diagram":
        if result.phase is None:
            raise ValueError(f"scene {result.scene.name!r} has no phase diagram to plot")
        ax = result.phase.plot(title=_title(result))
        return ax.figure
    if not result.runs:
        raise ValueError(f"scene {result.scene.name!r} did no integration: nothing to plot")
    if kind == "amplitude":
        if result.scene.sweep is None:
            raise ValueError("plot kind 'amplitude' needs a [sweep]")
        return _amplitude(result, plt)
    if any(getattr(r.result, "t", None) is None for r in result.runs):
        raise ValueError(f"plot kind {kind!r} needs trajectories; this scene keeps summaries only")
    if kind == "timeseries":
        return _timeseries(result, plt)
    if kind == "force_velocity":
        return _force_velocity(result, plt)
    if kind == "slip_velocity":
        return _slip_velocity(result, plt)
    raise ValueError(f"unknown plot kind {kind!r}")


def save_figure(fig, path: str | Path) -> Path:
    """Save ``fig`` atomically (format from the file suffix, PNG by default) and close it."""
    from granfric._io import atomic_write
    return atomic_write(path, figure_bytes(fig, path, close=True))


def make_figure(label: str, outdir: str | Path, *, progress: bool | None = False,
                return_result: bool = False):
    """Regenerate one paper figure from its built-in scene as ``outdir/<label>.png``.

    Parameters
    ----------
    label : str
        The figure's LaTeX label, ``"f2"`` or ``"fig:f2"`` (see :data:`FIGURE_LABELS`).
    outdir : str or Path
        Output directory (created if needed).
    return_result : bool
        Also return the :class:`SceneResult` (for its summary).

    Returns
    -------
    Path, or (Path, SceneResult)
    """
    from granfric.scenes.scene import load_scene, run_scene
    name = label[4:] if label.startswith("fig:") else label
    scene = load_scene(name)
    result = run_scene(scene, progress=progress)
    path = save_figure(plot_scene(result), Path(outdir) / f"{name}.png")
    return (path, result) if return_result else path


def make_all(outdir: str | Path, labels=FIGURE_LABELS, *, progress: bool | None = False) -> dict:
    """Every figure of :data:`FIGURE_LABELS` into ``outdir``; returns ``{label: path}``."""
    return {lab: make_figure(lab, outdir, progress=progress) for lab in labels}

"""``granfric phase PRESET --model NAME_OR_PATH``: the simulated (V, k) phase diagram of any model file.

JSON contract (one object, SI units, ``null`` where undefined): ``model``,
``preset``, ``params`` (the base values; ``V`` and ``k`` are replaced on the
grid), ``V``, ``k`` (the axes), ``regime`` and ``reason`` (``len(k)`` rows of
``len(V)``), ``t_end`` and ``sigma`` (per point), ``k_star`` (analytic, per
V), ``disagreement`` (``fraction``, ``worst_distance`` = largest ``|k/k* -
1|`` on the wrong side, ``wrong_side`` per point, ``n_undecided``),
``method``, ``rtol``, ``n_steps``, ``wall_time``
(:class:`granfric.scenes.model_phase.ModelPhaseDiagram`).
"""
from __future__ import annotations

from granfric.cli.common import UsageError, dump_json, model_params_from_args, write_files
from granfric.cli.model_simulate import check_model_method

__all__ = ["phase_model_command"]

#: one character per regime on the text grid
SYMBOLS = {"steady": ".", "oscillating": "o", "stick-slip": "S", "v reached 0": "0", "undecided": "?",
           "failed": "X"}


def _json(pd, preset: str) -> dict:
    out = pd.to_json()
    out["preset"] = preset
    out["disagreement"] = {"fraction": out.pop("disagreement"), "worst_distance": out.pop("worst_distance"),
                           "wrong_side": out.pop("wrong_side"), "n_undecided": out.pop("n_undecided")}
    return out


def _print_grid(pd, preset: str) -> None:
    print(f"model {pd.model!r}, preset {preset!r}: {len(pd.k)} k x {len(pd.V)} V points, {pd.method} "
          f"(rtol {pd.rtol:g}), {pd.n_steps} steps, {pd.wall_time:.3g} s")
    for i in range(len(pd.k) - 1, -1, -1):
        print(f"  k = {pd.k[i]:9.4g} N/m  " + " ".join(SYMBOLS.get(r, "?") for r in pd.regime[i]))
    print(f"  V from {pd.V[0]:.3g} to {pd.V[-1]:.3g} m/s (log); . steady, o oscillating, S stick-slip, "
          "0 v reached 0 (cannot stick), ? undecided (run longer), X failed")
    ks = ", ".join("-" if k != k else f"{k:.6g}" for k in pd.k_star)
    print(f"  analytic k*(V) = [{ks}] N/m; on the wrong side of it: {pd.disagreement:.3g} of the points "
          f"(largest |k/k* - 1| = {pd.worst_distance:.3g}); undecided or failed: {pd.n_undecided}")


def _plot(pd, preset: str, path: str) -> bytes:
    import numpy as np

    from granfric.model.params import ParameterError
    from granfric.report.plots import figure_bytes, pyplot

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8.0, 4.8))
    styles = {"steady": ("o", "white", "tab:blue"), "oscillating": ("s", "tab:green", "tab:green"),
              "stick-slip": ("o", "tab:red", "tab:red"), "v reached 0": ("v", "tab:purple", "tab:purple"),
              "undecided": ("$?$", "tab:gray", "tab:gray"), "failed": ("x", "k", "k")}
    VV, KK = np.meshgrid(pd.V, pd.k)
    for name, (marker, face, edge) in styles.items():
        sel = pd.regime == name
        if sel.any():
            ax.plot(VV[sel], KK[sel], ls="none", ms=5, marker=marker, mfc=face, mec=edge, label=name)
    if np.isfinite(pd.k_star).any():
        ax.plot(pd.V, pd.k_star, "k-", lw=1.5, label=r"analytic $k^*(V)$")
    ax.set(xscale="log", yscale="log", xlabel="drive velocity V (m/s)", ylabel="spring stiffness k (N/m)")
    ax.set_title(f"model {pd.model}, preset {preset}: simulated phase diagram", fontsize=9)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    fig.tight_layout()
    try:
        return figure_bytes(fig, path, close=True)
    except ParameterError as exc:
        raise UsageError(f"--plot: {exc}") from None


def phase_model_command(args) -> int:
    """The ``--model`` branch of ``granfric phase`` (``PRESET`` names one of the model's presets)."""
    import numpy as np

    from granfric.scenes.model_phase import model_phase_diagram

    if args.dz or args.periods is not None or args.quasistatic:
        bad = "--dz" if args.dz else "--periods" if args.periods is not None else "--quasistatic"
        raise UsageError(f"{bad} applies to the paper's model only; with --model use --t-end and --rtol")
    for name in ("v_min", "v_max", "k_min", "k_max"):
        if not (getattr(args, name) > 0):
            raise UsageError(f"--{name.replace('_', '-')} must be > 0, got {getattr(args, name)!r}")
    method = check_model_method(args.method)
    model, p = model_params_from_args(args)
    V = np.geomspace(args.v_min, args.v_max, args.n_v or args.n)
    k = np.geomspace(args.k_min, args.k_max, args.n_k or args.n)
    pd = model_phase_diagram(model, p, V, k, t_end=args.t_end, method=method, rtol=args.rtol,
                             progress=False if args.no_progress else None)
    if args.plot:
        write_files([(args.plot, _plot(pd, args.preset, args.plot))])
    if args.json:
        print(dump_json(_json(pd, args.preset)))
    else:
        _print_grid(pd, args.preset)
    return 0

"""granfric: certified answers for the Lacombe-Zapperi-Herrmann friction model.

The public API is flat (``import granfric as gf; gf.simulate(...)``) and lazy:
a name is imported from its subpackage the first time it is used (PEP 562),
so ``import granfric`` and the command line start without loading sympy,
scipy, numba or matplotlib.

Subpackages, each importing only the ones listed before it:

- :mod:`granfric.model`: parameters, the symbolic equations (Eqs. 1-3, 7), their
  derivations, the paper's printed forms, exports;
- :mod:`granfric.analysis`: numeric checkers, the Hopf normal form, the Hopf curve;
- :mod:`granfric.simulation`: drives, results, the integrators and compiled kernels, batches, summaries;
- :mod:`granfric.cycles`: periodic orbits of any model on the engine, their Floquet multipliers, branches, folds;
- :mod:`granfric.fitting`: fits of friction laws to laboratory velocity steps;
- :mod:`granfric.scenes`: declarative experiments (TOML) and phase diagrams;
- :mod:`granfric.scan`: N-dimensional parameter scans on Dask into Zarr stores;
- :mod:`granfric.report`: figures, work-precision, the report;
- :mod:`granfric.cli`: the command line (the library never imports it).
"""
from __future__ import annotations

import importlib

#: public name -> module that defines it
_API: dict[str, str] = {
    **dict.fromkeys(("Params", "ParameterError", "PRESETS", "PARAM_INFO", "preset"), "granfric.model.params"),
    **dict.fromkeys(("derive", "Derivation"), "granfric.model.derivation"),
    **dict.fromkeys(("Model", "Parameter"), "granfric.model.spec"),
    "ModelParams": "granfric.model.values",
    **dict.fromkeys(("GranfricError", "ModelError"), "granfric.model.errors"),
    **dict.fromkeys(("load_model", "builtin_models", "model_from_toml"), "granfric.model.catalog"),
    **dict.fromkeys(("StabilityPoint", "stability_point"), "granfric.analysis.stability"),
    "CannotStickError": "granfric.simulation.engine_run",
    **dict.fromkeys(("model_sensitivity", "ModelSensitivity"), "granfric.simulation.engine.sensitivity"),
    **dict.fromkeys(
        ("lambdified", "fixed_point", "k_star", "k_star_quasistatic", "hopf_omega", "crossing_speed",
         "steady_friction", "steady_friction_slope", "jacobian", "eigenvalues", "has_hopf", "is_stable"),
        "granfric.analysis.numeric"),
    **dict.fromkeys(("HopfNormalForm", "first_lyapunov_coefficient", "second_lyapunov_coefficient"),
                    "granfric.analysis.normal_form"),
    **dict.fromkeys(("HopfCurve", "BautinPoint", "hopf_curve", "bautin_points", "critical_stiffness",
                     "steady_values", "jacobian_at"), "granfric.analysis.hopf"),
    "hopf_summary": "granfric.analysis.compiled",
    "stability_report": "granfric.analysis.stability",
    "fixed_point_state": "granfric.simulation.state",
    "simulate": "granfric.simulation.integrate",
    **dict.fromkeys(("SimResult", "Event", "IntegrationError"), "granfric.simulation.result"),
    **dict.fromkeys(("simulate_batch", "BatchSummary"), "granfric.simulation.batch"),
    **dict.fromkeys(("find_cycle", "Cycle", "CycleError"), "granfric.cycles.cycle"),
    **dict.fromkeys(("lyapunov_exponents", "LyapunovExponents"), "granfric.cycles.exponents"),
    **dict.fromkeys(("continue_cycles", "CycleContinuation"), "granfric.cycles.continuation"),
    **dict.fromkeys(("fold_curve", "FoldCurve"), "granfric.cycles.fold_curve"),
    "Drive": "granfric.simulation.drive",
    **dict.fromkeys(("summarize", "Summary"), "granfric.simulation.summary"),
    **dict.fromkeys(("fit", "FitResult"), "granfric.fitting.lsq"),
    **dict.fromkeys(("fit_posterior", "Posterior"), "granfric.fitting.posterior"),
    **dict.fromkeys(("load_velocity_step", "VelocityStep"), "granfric.fitting.labdata"),
    **dict.fromkeys(("phase_diagram", "PhaseDiagram"), "granfric.scenes.phase"),
    **dict.fromkeys(("run_scan", "ScanReport"), "granfric.scan.engine"),
    **dict.fromkeys(("ScanSpec", "parse_axis"), "granfric.scan.grid"),
    "open_scan": "granfric.scan.store",
    "plot_scan": "granfric.scan.plot",
    "load_scene": "granfric.scenes.load",
    "run_scene": "granfric.scenes.run",
    "Scene": "granfric.scenes.schema",
    "SceneResult": "granfric.scenes.result",
    "SceneError": "granfric.scenes.builtin",
}

__all__ = sorted(_API)


def _version() -> str:
    """The installed version (pyproject.toml is its one source), read from the package metadata."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("granfric")
    except PackageNotFoundError:  # a source tree that was never installed
        return "0+unknown"


def __getattr__(name: str):
    if name == "__version__":
        globals()[name] = value = _version()
        return value
    try:
        modname = _API[name]
    except KeyError:
        raise AttributeError(f"module 'granfric' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(modname), name)
    globals()[name] = value  # later lookups skip __getattr__
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_API) | {"__version__"})

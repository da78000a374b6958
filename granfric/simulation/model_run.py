"""Names of the model-file route kept importable for the engine's sensitivity runs and the cycles layer.

:func:`granfric.simulate` integrates every model; the setup it shares with
:func:`granfric.simulation.engine.sensitivity.model_sensitivity` lives in
:mod:`granfric.simulation.engine_run`.  One line per name below.
"""
from __future__ import annotations

import math

from granfric.model.spec import Model, ModelParams
from granfric.simulation.drive import Drive
from granfric.simulation.engine_run import (
    METHODS,  # the engine's values of method= (engine_run.METHODS)
    PERTURBATION,  # default relative perturbation of y0="steady" (engine/sensitivity.py)
    CannotStickError,  # v reached 0 in a model that cannot stick (engine_run.CannotStickError)
    RunSetup,  # the checked setup of an engine run (engine/sensitivity.py)
    check_run,  # range and status check of an engine run (engine/sensitivity.py)
    check_run_args,  # checks of t_end, rtol, n_out, max_step, max_steps (engine/sensitivity.py)
    default_atol,  # per-column atol of the engine (cycles/cycle.py, cycles/exponents.py)
    prepare_run,  # the setup of an engine run (engine/sensitivity.py)
    resolve_method,  # method="auto" resolved at constant drive (cycles/cycle.py, cycles/exponents.py)
    run_events,  # the events of a driver run (engine/sensitivity.py)
    sample_grid,  # t_eval checked as the driver's grid (engine/sensitivity.py)
    state_bounds,  # the stated ranges of the state at p (engine_run.state_bounds)
    state_units,  # units of (s, v, q...) (cycles/continuation.py, cycles/fold_curve.py, cli/cycles.py)
)
from granfric.simulation.result import Event as ModelEvent  # an event of a run (engine/sensitivity.py)
from granfric.simulation.result import SimResult as ModelRun  # the result of simulate, for every model

__all__ = ["METHODS", "PERTURBATION", "CannotStickError", "ModelEvent", "ModelRun", "RunSetup", "check_run",
           "check_run_args", "default_atol", "prepare_run", "resolve_method", "run_events", "sample_grid",
           "simulate_model", "state_bounds", "state_units"]


def simulate_model(model: Model, p: ModelParams, t_end: float, *, y0=None, perturbation: float = PERTURBATION,
                   method: str = "auto", rtol: float = 1e-10, atol=None, n_out: int | None = None,
                   max_step: float = math.inf, drive: Drive | None = None, max_steps: int = 10_000_000,
                   t_eval=None) -> ModelRun:
    """The run of ``p`` (values of ``model``) on the compiled engine, from steady sliding by default, for
    cycles/exponents.py: the engine's steppers for every model file, the paper's too (``y0`` None:
    ``"steady"``; the arguments as for :func:`granfric.simulate`)."""
    import time

    import numpy as np

    from granfric.model.params import ParameterError
    from granfric.simulation.engine_run import run_engine

    t_wall = time.perf_counter()
    if p.model.name != model.name:
        raise ParameterError(f"p holds values of model {p.model.name!r}, not of {model.name!r}")
    if method not in METHODS:
        raise ParameterError(f"method = {method!r}; valid methods for a model: {', '.join(METHODS)}")
    t_end = check_run_args(t_end, rtol, n_out, max_step, max_steps)
    if drive is None:
        drive = Drive()
    elif not isinstance(drive, Drive):
        raise ParameterError(f"drive must be a granfric Drive or None, got {type(drive).__name__}")
    grid = sample_grid(t_eval, t_end) if t_eval is not None else (
        None if n_out is None else np.linspace(0.0, t_end, int(n_out)))
    return run_engine(p, t_end, y0="steady" if y0 is None else y0, perturbation=float(perturbation), drive=drive,
                      method=method, rtol=float(rtol), atol=atol, grid=grid, max_step=float(max_step),
                      max_steps=int(max_steps), partial=False, on_range="raise", t_wall=t_wall)

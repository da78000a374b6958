"""The run of a model from steady sliding on the compiled engine: :func:`simulate_model`.

The cycles layer, the fitting's forward model and the scenes' model runs start from steady sliding and take
the engine's steppers for every model file (the paper's too); :func:`granfric.simulate` is the public entry
point of every other run.  The setup both share lives in :mod:`granfric.simulation.engine_run`.
"""
from __future__ import annotations

import math
import time

import numpy as np

from granfric.model.params import ParameterError
from granfric.model.spec import Model, ModelParams
from granfric.simulation.drive import Drive
from granfric.simulation.engine_run import METHODS, PERTURBATION, check_run_args, run_engine, sample_grid
from granfric.simulation.result import SimResult

__all__ = ["simulate_model"]


def simulate_model(model: Model, p: ModelParams, t_end: float, *, y0=None, perturbation: float = PERTURBATION,
                   method: str = "auto", rtol: float = 1e-10, atol=None, n_out: int | None = None,
                   max_step: float = math.inf, drive: Drive | None = None, max_steps: int = 10_000_000,
                   t_eval=None) -> SimResult:
    """The run of ``p`` (values of ``model``) on the compiled engine, from steady sliding by default, for
    cycles/exponents.py: the engine's steppers for every model file, the paper's too (``y0`` None:
    ``"steady"``; ``m = 0``: the quasi-static system; the arguments as for :func:`granfric.simulate`)."""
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
                      max_steps=int(max_steps), partial=False, on_range="raise", t_wall=t_wall,
                      inertia=p["m"] > 0)

"""Weighted least-squares fit of a model file to a velocity-step run, with errors from the Jacobian.

:func:`fit` minimises ``sum (w_i (mu_i - mu(t_i; p)))^2`` over the free
parameters ``p`` (lab units, :mod:`granfric.fitting.forward`) with
``scipy.optimize.least_squares`` (trust-region reflective, inside the bounds of
the model file's parameter ranges), its Jacobian from the compiled parameter
sensitivities of the forward run (:meth:`Problem.jacobian`).  At the optimum: the covariance
``s^2 (J^T J)^-1`` with ``s^2 = RSS / (n - p)``, the 1-sigma errors and the
correlation matrix; the residual RMS; ``AIC = n ln(RSS/n) + 2p`` and ``BIC = n
ln(RSS/n) + p ln n`` (Gaussian errors of unknown variance).  A parameter along
a direction the Jacobian does not see (singular value below
:data:`SINGULAR_RTOL` of the largest) gets an infinite error; it, and any
parameter whose error exceeds its magnitude, is listed in ``undetermined``.
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from granfric.fitting.forward import MASS, RTOL, Experiment
from granfric.fitting.labdata import VelocityStep, load_velocity_step
from granfric.fitting.steps import Segments, find_steps
from granfric.model.catalog import load_model
from granfric.model.errors import GranfricError
from granfric.model.params import ParameterError
from granfric.model.spec import Model

__all__ = ["FitError", "FitResult", "Problem", "fit", "start_values"]

#: singular values of the Jacobian below this fraction of the largest: undetermined directions
SINGULAR_RTOL = 1e-8
#: residual (friction) returned for a parameter point where the forward run fails
PENALTY = 10.0
#: least-squares iterations (function evaluations) allowed
MAX_NFEV = 200


class FitError(GranfricError, RuntimeError):
    """The fit could not be computed (the forward model fails at the start or around the optimum)."""


@dataclass(eq=False)
class Problem:
    """The weighted least-squares problem of a fit: the experiment, the run and the weights.

    Attributes
    ----------
    exp : Experiment
    data : VelocityStep
    w : ndarray
        Weight of each sample.
    n_forward : int
        Forward runs made so far (residuals and Jacobians).
    """

    exp: Experiment
    data: VelocityStep
    w: np.ndarray
    n_forward: int = 0

    def residual(self, free: list[str], base: Mapping[str, float]) -> Callable[[np.ndarray], np.ndarray]:
        """The weighted residual as a function of the ``free`` values, the others from ``base`` (lab units);
        :data:`PENALTY` where the forward run fails."""
        d, w = self.data, self.w

        def r(x: np.ndarray) -> np.ndarray:
            self.n_forward += 1
            try:
                mu = self.exp.friction({**base, **dict(zip(free, x))})
            except GranfricError:
                return np.full(len(d), PENALTY) * w
            return w * (d.friction - mu)
        return r

    def jacobian(self, free: list[str], base: Mapping[str, float]) -> Callable[[np.ndarray], np.ndarray]:
        """``d residual / d x`` of :meth:`residual` as a function of the ``free`` values: ``-w d mu/d x`` from the
        compiled sensitivities of the run (:meth:`~granfric.fitting.forward.Experiment.friction_jacobian`, one
        run for every column); :class:`FitError` where that run fails."""
        w = self.w[:, None]

        def jac(x: np.ndarray) -> np.ndarray:
            self.n_forward += 1
            lab = {**base, **dict(zip(free, x))}
            try:
                _mu, dmu = self.exp.friction_jacobian(lab, free)
            except GranfricError as exc:
                values = ", ".join(f"{n} = {v:.6g}" for n, v in zip(free, x))
                raise FitError(f"the sensitivity run failed at {values}: {exc}") from None
            return -w * dmu
        return jac

    def solve(self, free: list[str], base: Mapping[str, float], max_nfev: int = MAX_NFEV, tol: float = 1e-10):
        """``(solution, jacobian function)``: scipy's trust-region least squares over ``free`` from ``base``
        inside the ranges (``solution.x`` in the order of ``free``; ``tol`` its x, f and g tolerances)."""
        residual = self.residual(free, base)
        x0 = np.array([base[n] for n in free], dtype=float)
        scale = np.array([_scale(n, v) for n, v in zip(free, x0)])
        lo, hi = _bounds(self.exp, free, x0)
        x0 = np.clip(x0, lo, hi)
        jac = self.jacobian(free, base)
        sol = least_squares(residual, x0, jac=jac, bounds=(lo, hi), x_scale=scale, method="trf",
                            xtol=tol, ftol=tol, gtol=tol, max_nfev=max_nfev)
        sol.at_bound = (np.abs(sol.x - lo) <= 1e-6 * scale) | (np.abs(hi - sol.x) <= 1e-6 * scale)
        return sol, jac


@dataclass(frozen=True, eq=False)
class FitResult:
    """A fit of one model to one run (lab units; ``units`` names them).

    Attributes
    ----------
    model, data : str
        The model's name and the run's name.
    free : tuple of str
        The fitted parameters, in the order of ``correlation``.
    values, units : dict
        Every parameter of the forward model (fitted and fixed) and its unit.
    errors : dict
        1-sigma error of each fitted parameter (inf: undetermined).
    fixed : tuple of str
    correlation : ndarray
    covariance : ndarray
        ``s^2 (J^T J)^-1`` in the order of ``free`` (lab units; rows of undetermined parameters unreliable).
    undetermined : tuple of str
        Fitted parameters the data do not determine: along a direction the Jacobian does not see, or with a
        1-sigma error larger than their magnitude.
    at_bound : tuple of str
        Fitted parameters that ended on a bound of their range (within 1e-6 of their scale).
    rms : float
        Root mean square of the residual mu (unweighted).
    n : int
        Samples.
    aic, bic : float
    converged : bool
    message : str
        The optimiser's reason for stopping.
    n_forward : int
        Forward runs (optimiser and Jacobians).
    seconds : float
        Wall time of the fit.
    mass, mass_effect : float
        The slider mass (kg) and the largest change of the fitted mu when it is halved.
    segments : Segments
    t, observed, fitted : ndarray
    source : str
    problem : Problem or None
        The least-squares problem solved (to re-optimise around the optimum, e.g. for profiles).
    """

    model: str
    data: str
    free: tuple[str, ...]
    values: dict[str, float]
    units: dict[str, str]
    errors: dict[str, float]
    fixed: tuple[str, ...]
    correlation: np.ndarray
    covariance: np.ndarray
    undetermined: tuple[str, ...]
    at_bound: tuple[str, ...]
    rms: float
    n: int
    aic: float
    bic: float
    converged: bool
    message: str
    n_forward: int
    seconds: float
    mass: float
    mass_effect: float
    segments: Segments
    t: np.ndarray = field(repr=False)
    observed: np.ndarray = field(repr=False)
    fitted: np.ndarray = field(repr=False)
    source: str = ""
    problem: Problem | None = field(default=None, repr=False)

    @property
    def rss(self) -> float:
        """Weighted residual sum of squares at the optimum."""
        w = self.problem.w if self.problem is not None else 1.0
        r = w * self.residuals
        return float(np.sum(r * r))

    @property
    def residuals(self) -> np.ndarray:
        return self.observed - self.fitted

    def as_dict(self) -> dict:
        """The JSON content: every number with its unit."""
        params = {n: {"value": self.values[n], "error": self.errors.get(n), "unit": self.units[n],
                      "fixed": n in self.fixed} for n in self.values}
        return {
            "model": self.model, "data": self.data, "source": self.source,
            "parameters": params, "free": list(self.free),
            "correlation": {"order": list(self.free), "matrix": self.correlation.tolist()},
            "undetermined": list(self.undetermined), "at_bound": list(self.at_bound),
            "rms": {"value": self.rms, "unit": "1 (friction)"}, "n": self.n, "aic": self.aic, "bic": self.bic,
            "converged": self.converged, "message": self.message, "n_forward": self.n_forward,
            "seconds": {"value": self.seconds, "unit": "s"},
            "mass": {"value": self.mass, "unit": "kg", "effect_of_halving": self.mass_effect,
                     "effect_unit": "1 (friction)"},
            "steps": {"t": {"value": list(self.segments.t), "unit": "s"},
                      "V": {"value": list(self.segments.V), "unit": "um/s"},
                      "displacement_rms": {"value": self.segments.rms, "unit": "um"}},
        }


def _mean_between(t: np.ndarray, y: np.ndarray, t0: float, t1: float) -> float:
    keep = (t >= t0) & (t <= t1)
    return float(np.mean(y[keep])) if keep.any() else float(y[np.argmin(np.abs(t - t0))])


def _k_start(data: VelocityStep, seg: Segments, mu_ss: float) -> float:
    """The loading slope dmu/dX (1/um) just after the first step, from a running mean; 0.01 if not > 0."""
    tb = seg.t[1]
    t_end = seg.t[2] if len(seg.t) > 2 else data.t[-1]
    after = (data.t >= tb) & (data.t <= t_end)
    mu = np.convolve(data.friction[after], np.ones(9) / 9, mode="same")
    X = data.displacement[after]
    rise = mu - mu_ss
    if rise.size < 20 or not np.any(rise > 0):
        return 0.01
    j = int(np.argmax(rise > 0.5 * np.max(rise[4:-4])))
    dX = X[j] - X[0]
    k = float(rise[j] / dX) if dX > 0 else 0.0
    return k if math.isfinite(k) and k > 0 else 0.01


def start_values(exp: Experiment, data: VelocityStep) -> dict[str, float]:
    """A starting point from the data: mu0 from the first segment's second half, a - b from the two steady
    levels, k from the loading slope after the step; the model's defaults for the rest."""
    seg = exp.segments
    t1 = seg.t[1]
    mu1 = _mean_between(data.t, data.friction, 0.5 * t1, t1)
    t_last = seg.t[-1]
    mu2 = _mean_between(data.t, data.friction, t_last + 0.8 * (data.t[-1] - t_last), data.t[-1])
    out = {p.name: p.value for p in exp.parameters}
    if "mu0" in out:
        out["mu0"] = mu1
    elif "offset" in out:
        out["offset"] = mu1 - float(exp.friction({**out, "offset": 0.0})[0])
    if {"a", "b"} <= set(out):
        amb = (mu2 - mu1) / math.log(seg.V[-1] / seg.V[0])
        out["a"] = max(0.01, amb + 0.005)
        out["b"] = max(out["a"] - amb, 1e-4)
    out["k"] = _k_start(data, seg, mu1)
    return out


def _bounds(exp: Experiment, free: list[str], x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of the free parameters; an open bound is moved inside by 1e-6 of the start's magnitude."""
    lo, hi = np.full(len(free), -np.inf), np.full(len(free), np.inf)
    for i, name in enumerate(free):
        p = exp.parameter(name)
        pad = 1e-6 * max(abs(x0[i]), 1e-12)
        if p.low is not None:
            lo[i] = p.low + (pad if p.low_open else 0.0)
        if p.high is not None:
            hi[i] = p.high - (pad if p.high_open else 0.0)
    return lo, hi


def _covariance(J: np.ndarray, rss: float, dof: int) -> tuple[np.ndarray, np.ndarray]:
    """``(covariance, undetermined mask)`` from the SVD of J, scaled by ``rss / dof``."""
    col = np.linalg.norm(J, axis=0)
    col[col == 0] = 1.0
    _U, s, Vt = np.linalg.svd(J / col, full_matrices=False)
    good = s > SINGULAR_RTOL * s.max()
    inv = np.where(good, 1.0 / np.where(good, s, 1.0) ** 2, 0.0)
    cov = (Vt.T * inv) @ Vt / np.outer(col, col) * (rss / max(dof, 1))
    bad = np.zeros(J.shape[1], dtype=bool)
    for j in np.flatnonzero(~good):
        bad |= np.abs(Vt[j]) > 0.1
    return cov, bad


def _resolve(model: Model | str, data: VelocityStep | str) -> tuple[Model, VelocityStep]:
    m = model if isinstance(model, Model) else load_model(model)
    d = data if isinstance(data, VelocityStep) else load_velocity_step(data)
    return m, d


def _free_and_start(exp: Experiment, data: VelocityStep, fix: Mapping[str, float] | None,
                    start: Mapping[str, float] | None) -> tuple[list[str], dict[str, float]]:
    fix = dict(fix or {})
    for name, val in fix.items():
        exp.parameter(name).check(val)
    values = start_values(exp, data)
    for name, val in (start or {}).items():
        values[name] = exp.parameter(name).check(val)
    values.update({n: float(v) for n, v in fix.items()})
    return [n for n in exp.names if n not in fix], values


def fit(data: VelocityStep | str, model: Model | str = "rate-state-ageing", *,
        fix: Mapping[str, float] | None = None, start: Mapping[str, float] | None = None,
        detrend: bool = False, per_step: str = "none", weights=None, segments: Segments | None = None,
        mass: float = MASS,
        rtol: float = RTOL, max_nfev: int = MAX_NFEV) -> FitResult:
    """Fit ``model`` to the velocity-step run ``data`` by weighted least squares (lab units).

    Parameters
    ----------
    data : VelocityStep or str
        A run, a bundled name (``sepiolite``, ``basalt``) or a file path.
    model : Model or str
        A model or the name or path of a model file.
    fix : mapping, optional
        Parameters held at a value (lab units), e.g. ``{"k": 0.01}``.
    start : mapping, optional
        Starting values (lab units); the others from :func:`start_values`.
    detrend : bool
        Fit a linear trend of mu in the load-point displacement (``trend``, 1/um) too.
    weights : array_like, optional
        Weight of each sample (default 1).
    segments : Segments, optional
        The load-point history; default :func:`~granfric.fitting.steps.find_steps` on the data.
    mass : float
        Slider mass of the forward model (kg).
    rtol : float
        Relative tolerance of the forward runs.
    max_nfev : int
        Most residual evaluations of the optimiser.

    Returns
    -------
    FitResult
        ``converged`` False when the optimiser stopped without meeting its tolerances.

    Raises
    ------
    ParameterError
        An unknown parameter, or a fixed or start value outside its range (named).
    DataError
        Unusable data (no step found, bad weights).
    FitError
        The forward model fails at the starting point.
    """
    clock = time.perf_counter()
    m, d = _resolve(model, data)
    seg = segments or find_steps(d.t, d.displacement)
    exp = Experiment(m, seg, d.t, detrend=detrend, per_step=per_step, mass=mass, rtol=rtol)
    prob = Problem(exp, d, _weights(weights, len(d)))
    free, values = _free_and_start(exp, d, fix, start)
    if not free:
        raise ParameterError("every parameter is fixed: nothing to fit")
    x0 = np.array([values[n] for n in free])
    lo, hi = _bounds(exp, free, x0)
    _check_start(exp, {**values, **dict(zip(free, np.clip(x0, lo, hi)))})
    sol, jac = prob.solve(free, values, max_nfev)
    return _result(prob, free, values, sol, jac, clock, tuple(np.array(free)[sol.at_bound].tolist()))


def _weights(weights, n: int) -> np.ndarray:
    from granfric.fitting.labdata import DataError

    if weights is None:
        return np.ones(n)
    w = np.asarray(weights, dtype=float).ravel()
    if w.size != n or not np.all(np.isfinite(w) & (w > 0)):
        raise DataError(f"weights: need {n} finite values > 0, one per sample")
    return w


def _scale(name: str, value: float) -> float:
    """A parameter's typical size: its start's magnitude, or a floor for ``offset`` and ``trend``."""
    floor = {"offset": 1e-3, "trend": 1e-6}.get(name.split("_")[0], 1e-6)
    return max(abs(value), floor)


def _check_start(exp: Experiment, lab: dict[str, float]) -> None:
    try:
        exp.friction(lab)
    except GranfricError as exc:
        raise FitError(f"the forward model fails at the starting point of the fit of {exp.model.name!r}: "
                       f"{exc}") from None


def _result(prob: Problem, free: list[str], values: dict[str, float], sol, jac, clock: float,
            at_bound: tuple[str, ...]) -> FitResult:
    exp, d, w = prob.exp, prob.data, prob.w
    best = {**values, **dict(zip(free, sol.x))}
    fitted = exp.friction(best)
    r = w * (d.friction - fitted)
    rss, n, k = float(r @ r), len(d), len(free)
    J = jac(sol.x)
    cov, bad = _covariance(J, rss, n - k)
    err = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    err[bad] = np.inf
    bad |= err > np.abs(sol.x)
    denom = np.outer(err, err)
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = np.where(np.isfinite(denom) & (denom > 0), cov / denom, np.nan)
    effect = float(np.max(np.abs(exp.friction(best, mass=exp.mass / 2) - fitted)))
    prob.n_forward += 2
    units = {p.name: p.unit for p in exp.parameters}
    return FitResult(
        model=exp.model.name, data=d.name, free=tuple(free), values=best, units=units,
        errors=dict(zip(free, err.tolist())), fixed=tuple(n for n in exp.names if n not in free),
        correlation=corr, covariance=cov, undetermined=tuple(np.array(free)[bad].tolist()), at_bound=at_bound,
        rms=float(np.sqrt(np.mean((d.friction - fitted) ** 2))), n=n,
        aic=n * math.log(rss / n) + 2 * k, bic=n * math.log(rss / n) + k * math.log(n),
        converged=bool(sol.success), message=str(sol.message), n_forward=prob.n_forward,
        seconds=time.perf_counter() - clock,
        mass=exp.mass, mass_effect=effect, segments=exp.segments, t=d.t, observed=d.friction, fitted=fitted,
        source=d.source, problem=prob)

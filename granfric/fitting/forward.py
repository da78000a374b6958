"""The forward model of a velocity-step experiment: a model file's spring-slider driven by the load point.

The experimentalist's units at the interface (the *lab* units): friction mu
(dimensionless), stiffness ``k`` in 1/um (mu per um of load-point
displacement), lengths in um, velocities in um/s.  Inside, the model runs in
SI (:func:`~granfric.simulation.integrate.simulate`, the compiled engine) with a normal force
``sigma = 1 N``, so that forces are friction coefficients: ``k_SI = k_lab 1e6
N/m``, and the observable is ``mu(t) = k s(t) / sigma`` at the data's sample
times (each a sub-step of the compiled method).

The run starts at steady sliding at the first segment's velocity; a model
with a reference velocity ``V0`` gets ``V0 = V1``, so that ``mu0`` is the
steady friction at the start.  A model without ``mu0`` gets a fitted additive
``offset``; ``detrend=True`` adds ``trend * X(t)`` (``X``: load-point
displacement since the start, um).  The slider mass :data:`MASS` is small
(the inertial term ``m V^2/(sigma a Dc)`` is about 1e-8 at 10 um/s and Dc = 10
um), so the run is stiff and ``method="auto"`` takes radau5.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from granfric.fitting.steps import Segments
from granfric.model.params import ParameterError
from granfric.model.spec import Model, ModelParams, Parameter
from granfric.simulation.drive import Drive
from granfric.simulation.integrate import simulate

__all__ = ["MASS", "PER_STEP", "RTOL", "SIGMA", "Experiment", "LabParameter"]

#: slider mass of the forward model (kg)
MASS = 1e-5
#: relative tolerance of the forward runs
RTOL = 1e-8
#: normal force of the forward model (N): forces are friction coefficients
SIGMA = 1.0
#: SI unit -> (lab unit, SI value of one lab unit)
LAB_UNITS = {"m": ("um", 1e-6), "m/s": ("um/s", 1e-6)}
#: parameters set by the experiment, never fitted: the normal force and the reference velocity
SET_BY_RUN = ("sigma", "V0")
#: what each step of a run adds to the shared parameters (see :class:`Experiment`)
PER_STEP = ("none", "mu0", "trend")


@dataclass(frozen=True)
class LabParameter(Parameter):
    """A parameter of the forward model in lab units: a :class:`~granfric.model.spec.Parameter` (its range
    and its one-line refusal, in lab units) with the SI value of one lab unit.

    Attributes
    ----------
    factor : float
        SI value of one lab unit (1 for ``offset`` and ``trend``, which are not model parameters).
    """

    factor: float = 1.0


def _lab(p: Parameter) -> LabParameter:
    unit, f = LAB_UNITS.get(p.unit, (p.unit, 1.0))
    scale = lambda x: None if x is None else x / f
    return LabParameter(p.name, unit, p.value / f, scale(p.low), scale(p.high), p.low_open, p.high_open,
                        p.description, factor=f)


def lab_parameters(model: Model, detrend: bool = False, per_step: str = "none",
                   n_segments: int = 2) -> tuple[LabParameter, ...]:
    """The forward model's parameters in lab units: the model's own (not ``sigma``, ``V0``), ``k``,
    ``offset`` when the model has no ``mu0``, ``trend`` when ``detrend``, and the per-step ones
    (``offset_1 ...`` for ``per_step="mu0"``, ``trend_0 ...`` for ``"trend"``) of ``n_segments``."""
    if per_step not in PER_STEP:
        raise ParameterError(f"per_step = {per_step!r}: need one of {', '.join(PER_STEP)}")
    if per_step == "trend" and detrend:
        raise ParameterError("detrend = True with per_step = 'trend': need one of them (detrend is the "
                             "one-segment trend)")
    out = [_lab(p) for p in model.parameters if p.name not in SET_BY_RUN]
    out.append(LabParameter("k", "1/um", 0.01, 0.0, None, True, False, "spring stiffness (mu per um)",
                            factor=1e6 * SIGMA))
    if "mu0" not in model.parameter_names:
        out.append(LabParameter("offset", "1", 0.0))
    if detrend:
        out.append(LabParameter("trend", "1/um", 0.0))
    if per_step == "mu0":
        out.extend(LabParameter(f"offset_{i}", "1", 0.0) for i in range(1, n_segments))
    if per_step == "trend":
        out.extend(LabParameter(f"trend_{i}", "1/um", 0.0) for i in range(n_segments))
    return tuple(out)


@dataclass(frozen=True, eq=False)
class Experiment:
    """A velocity-step run of ``model``: the load point follows ``segments``, mu is sampled at ``t``.

    Parameters
    ----------
    model : Model
    segments : Segments
        Load-point history (s, um/s).
    t : ndarray
        Sample times (s, increasing, from 0).
    detrend : bool
        Add the fitted linear trend ``trend * X(t)``.
    per_step : str
        ``"none"``, ``"mu0"`` (an offset of mu on each segment after the first) or ``"trend"`` (a slope of
        mu in the load-point displacement on each segment).
    mass : float
        Slider mass (kg).
    rtol : float
        Relative tolerance of the run.
    method : str
        The engine's method (``"auto"``: radau5 for these stiff runs).
    """

    model: Model
    segments: Segments
    t: np.ndarray
    detrend: bool = False
    per_step: str = "none"
    mass: float = MASS
    rtol: float = RTOL
    method: str = "auto"
    parameters: tuple[LabParameter, ...] = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", np.asarray(self.t, dtype=float))
        object.__setattr__(self, "parameters", lab_parameters(self.model, self.detrend, self.per_step,
                                                              len(self.segments.V)))

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters)

    def parameter(self, name: str) -> LabParameter:
        for p in self.parameters:
            if p.name == name:
                return p
        raise ParameterError(f"unknown parameter {name!r} of the fit of {self.model.name!r}; "
                             f"its parameters: {', '.join(self.names)}")

    def drive(self) -> Drive:
        """The load-point history as a :class:`Drive` (SI)."""
        return Drive(tuple((t0, v * 1e-6) for t0, v in zip(self.segments.t, self.segments.V)))

    def si_values(self, lab: dict[str, float], mass: float | None = None) -> ModelParams:
        """The model's values (SI) for the lab values ``lab`` (every name of :attr:`names`)."""
        own = {p.name for p in self.model.parameters}
        vals = {p.name: lab[p.name] * p.factor for p in self.parameters if p.name in own}
        if "sigma" in self.model.parameter_names:
            vals["sigma"] = SIGMA
        if "V0" in self.model.parameter_names:
            vals["V0"] = self.segments.V[0] * 1e-6
        vals.update(k=lab["k"] * 1e6 * SIGMA, m=self.mass if mass is None else mass, V=self.segments.V[0] * 1e-6)
        return self.model.values(None, **vals)

    def friction(self, lab: dict[str, float], mass: float | None = None) -> np.ndarray:
        """mu at the sample times for the lab values ``lab``.

        Raises
        ------
        GranfricError
            A bad value (ParameterError) or a run that failed (IntegrationError, CannotStickError).
        """
        p = self.si_values(lab, mass)
        run = simulate(p, float(self.t[-1]), y0="steady", perturbation=0.0, drive=self.drive(),
                       method=self.method, rtol=self.rtol, t_eval=self.t)
        sigma = p["sigma"] if "sigma" in self.model.parameter_names else SIGMA
        return p["k"] * run.column("s") / sigma + self._additive(lab)

    @property
    def model_names(self) -> tuple[str, ...]:
        """The parameters of :attr:`names` that are the model's (in :attr:`names` order): those the compiled
        sensitivities differentiate (one generated module for every subset of them that is fitted)."""
        own = set(self.model.parameter_names)
        return tuple(n for n in self.names if n in own)

    def friction_jacobian(self, lab: dict[str, float], names) -> tuple[np.ndarray, np.ndarray]:
        """mu at the sample times and its derivatives ``d mu / d x`` for each lab value ``x`` of ``names``.

        The model's parameters are differentiated by the compiled sensitivities of the run
        (:func:`~granfric.simulation.engine.sensitivity.model_sensitivity`, at the tolerance of the run):
        ``d y(t)/d p = S(t) + Phi(t) d y0/d p``, where the start ``y0`` (steady sliding at the first velocity,
        ``f(y0; p) = 0``) moves with ``p`` as ``d y0/d p = -J(y0)^-1 df/dp(y0)``; then ``mu = k s / sigma``
        gives ``d mu/d p = (k/sigma) ds/dp`` (plus ``s/sigma`` for ``k``), times the SI value of one lab unit.
        The offsets and trends enter mu linearly and are differentiated by hand.

        Returns
        -------
        mu : ndarray, shape (T,)
        jac : ndarray, shape (T, len(names))
        """
        p = self.si_values(lab)
        own = self.model_names
        dy_dp, run = self._state_sensitivity(p, own)
        sigma = p["sigma"] if "sigma" in self.model.parameter_names else SIGMA
        s = run.y[:, 0]
        mu = p["k"] * s / sigma + self._additive(lab)
        cols = []
        for name in names:
            if name in own:
                j = own.index(name)
                d = p["k"] / sigma * dy_dp[:, 0, j] + (s / sigma if name == "k" else 0.0)
                cols.append(d * self.parameter(name).factor)
            else:
                cols.append(self._additive_column(name))
        return mu, np.column_stack(cols) if cols else np.empty((self.t.size, 0))

    def _state_sensitivity(self, p: ModelParams, own: tuple[str, ...]):
        """``(d y(t)/d p, run)`` for the parameters ``own``, the start included (see :meth:`friction_jacobian`)."""
        from granfric.analysis.hopf import steady_values
        from granfric.simulation.engine.field_code import compiled_field
        from granfric.simulation.engine.sensitivity import model_sensitivity
        from granfric.simulation.engine.variational import compiled_variational

        y0 = np.array(steady_values(p)[0], dtype=float)
        run = model_sensitivity(self.model, p, float(self.t[-1]), params=own, y0=y0, drive=self.drive(),
                                method=self.method, rtol=self.rtol, t_eval=self.t)
        cf, cv = compiled_field(self.model), compiled_variational(self.model, own)
        par, V, n = cf.pack(p), self.segments.V[0] * 1e-6, y0.size
        J = np.empty((n, n))
        cf.slide_jac(y0, par, V, J)
        Y0 = np.concatenate([y0, np.zeros(n * n + n * len(own))])
        F = np.empty(Y0.size)
        cv.slide(Y0, par, V, F)           # at Phi = S = 0 the S rows are df/dp
        dy0 = -np.linalg.solve(J, F[n + n * n:].reshape(n, len(own)))
        return run.S + run.Phi @ dy0, run

    def _additive(self, lab: dict[str, float]) -> np.ndarray:
        """The part of mu that is not the spring: the offset, the trend and the per-step terms."""
        mu = np.zeros_like(self.t)
        if "offset" in lab:
            mu = mu + lab["offset"]
        if self.detrend:
            mu = mu + lab["trend"] * self.segments.position(self.t)
        return mu + self.drift(lab)

    def _additive_column(self, name: str) -> np.ndarray:
        """``d mu / d name`` for an offset or a trend (mu is linear in each)."""
        basis = {n: 0.0 for n in self.names}
        basis[name] = 1.0
        return self._additive(basis)

    def drift(self, lab: dict[str, float]) -> np.ndarray:
        """The per-step part of mu at the sample times: offsets or slopes of each segment (0 for ``none``)."""
        seg, out = self.segments, np.zeros_like(self.t)
        ends = (*seg.t[1:], np.inf)
        for i, (t0, t1) in enumerate(zip(seg.t, ends)):
            if self.per_step == "mu0" and i > 0:
                out += lab[f"offset_{i}"] * (self.t >= t0)
            elif self.per_step == "trend":
                out += lab[f"trend_{i}"] * seg.V[i] * np.clip(self.t - t0, 0.0, t1 - t0)
        return out

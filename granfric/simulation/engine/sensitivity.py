"""Sensitivities of a run of any model file: ``d y(t)/d y(0)`` and ``d y(t)/d p``, through the one hybrid driver.

:func:`model_sensitivity` integrates the augmented state ``Y = (y, Phi, S)``
of :mod:`granfric.simulation.engine.variational` with the hybrid driver
(the same phases, events, drive and stepper choice as
:func:`~granfric.simulation.integrate.simulate`, whose setup it shares:
:func:`~granfric.simulation.engine_run.prepare_run`), the jump of ``Phi`` and
``S`` applied at each stick, release and hold.  ``Phi(0) = I``, except at a
start at rest (stuck or held, a model that can stick), where the slider is
held at ``v = 0`` and ``Phi(0) = I - e_v e_v^T``; ``S(0) = 0``: the
sensitivities are at a fixed initial state ``y0`` (the default steady sliding
state's own dependence on the parameters is not included).

Error control: the steppers' error norm covers every component of ``Y``
(the safer choice for a fit's Jacobian: ``Phi`` and ``S`` get the accuracy
asked for, not only ``y``).  Their absolute tolerances
(:func:`~granfric.simulation.engine.variational.augmented_atol`):
``rtol atol_i/atol_j`` for ``Phi_ij`` and ``atol_i/|p_j|`` for ``S_ij``, so each is
measured in the units of ``y_i`` per unit of relative change of ``y_j`` or
``p_j``.  The cost, measured (``benchmarks/bench_sensitivity.py``): the
augmented run takes more steps than the plain one (the README has the
numbers); a run controlled on ``y`` alone would take the plain run's steps
with sensitivities of unknown accuracy.

``"V"`` as a sensitivity parameter is the derivative with respect to a
constant drive velocity: it is refused (:class:`ParameterError`) with
velocity steps or a hold.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from granfric.model.params import ParameterError
from granfric.model.spec import Model, ModelParams
from granfric.simulation.codes import HOLD, SLIDE, STUCK
from granfric.simulation.drive import Drive
from granfric.simulation.engine import driver
from granfric.simulation.engine.linalg import block_atol
from granfric.simulation.engine.variational import augmented_atol, compiled_variational, sensitivity_parameters
from granfric.simulation.engine_run import PERTURBATION, check_run, check_run_args, prepare_run, run_events, sample_grid
from granfric.simulation.result import Event

__all__ = ["ModelSensitivity", "model_sensitivity"]


@dataclass(frozen=True, eq=False)
class ModelSensitivity:
    """A run of :func:`model_sensitivity` (SI units).

    Attributes
    ----------
    t : ndarray, shape (T,)
        Sample times (s).
    y : ndarray, shape (T, n)
        The state ``(s, v, q...)``.
    Phi : ndarray, shape (T, n, n)
        ``Phi[k, i, j] = d y_i(t_k) / d y_j(0)``.
    S : ndarray, shape (T, n, np)
        ``S[k, i, j] = d y_i(t_k) / d p_j`` at fixed ``y(0)``.
    params : tuple of str
        The parameters ``p_j``, the columns of ``S``.
    names : tuple of str
        ``("s", "v", *model.state)``.
    stuck : ndarray of bool
        True where the slider is at rest at that sample.
    events : tuple of Event
        The stick, slip and hold events (the state ``y`` after each).
    n_steps, n_rhs, n_jac : int
        Accepted steps, field and Jacobian evaluations of the augmented run.
    method : str
    rtol : float
    atol : ndarray
        Per component of ``Y = (y, Phi, S)``.
    model : Model
    p : ModelParams
    """

    t: np.ndarray
    y: np.ndarray
    Phi: np.ndarray
    S: np.ndarray
    params: tuple[str, ...]
    names: tuple[str, ...]
    stuck: np.ndarray
    events: tuple[Event, ...]
    n_steps: int
    n_rhs: int
    n_jac: int
    method: str
    rtol: float
    atol: np.ndarray
    model: Model
    p: ModelParams

    def of(self, param: str) -> np.ndarray:
        """``d y(t)/d param`` at every sample, shape (T, n)."""
        if param not in self.params:
            raise KeyError(f"no sensitivity to {param!r}; the run has {', '.join(self.params)}")
        return self.S[:, :, self.params.index(param)]


def _check_drive_velocity(params: tuple[str, ...], seg_t: np.ndarray, hold_from: float) -> None:
    if "V" in params and (seg_t.size > 1 or math.isfinite(hold_from)):
        raise ParameterError("sensitivity to V is that of a constant drive velocity: not defined with velocity "
                             "steps or a hold (drop 'V' from params or run a constant drive)")


def _initial_augmented(y0: np.ndarray, phase0: int, can_stick: bool, n_par: int) -> np.ndarray:
    """``(y0, Phi(0), S(0) = 0)``; ``Phi(0) = I``, its ``v`` row and column 0 at a start at rest."""
    n = y0.size
    phi = np.eye(n)
    if can_stick and phase0 != SLIDE:
        phi[1, 1] = 0.0
    return np.concatenate([y0, phi.ravel(), np.zeros(n * n_par)])


def model_sensitivity(model: Model, p: ModelParams, t_end: float, *, params=None, y0=None,
                      perturbation: float = PERTURBATION, method: str = "auto", rtol: float = 1e-10, atol=None,
                      t_eval=None, drive: Drive | None = None, max_step: float = math.inf,
                      max_steps: int = 10_000_000) -> ModelSensitivity:
    """The run of ``model`` at ``p`` (as :func:`~granfric.simulation.integrate.simulate`) with its
    sensitivities ``Phi = dy(t)/dy(0)`` and ``S = dy(t)/dp`` (see the module docstring).

    Parameters
    ----------
    model : Model
    p : ModelParams
    t_end : float
        Duration (s).
    params : sequence of str, optional
        The parameters ``p_j`` (names of ``model.parameter_names``, possibly none); default the friction
        law's own (every name but ``m``, ``k``, ``V``).
    y0, perturbation, method, rtol, drive, max_step, max_steps
        As for :func:`~granfric.simulation.integrate.simulate`.
    atol : float or array_like, optional
        Per column of ``y``; those of ``Phi`` and ``S`` follow (module docstring).
    t_eval : array_like, optional
        Sample times (s), increasing, in ``[0, t_end]``; default every accepted step and every event.

    Returns
    -------
    ModelSensitivity

    Raises
    ------
    ParameterError
        A bad argument, an unknown parameter name, or ``"V"`` with a drive that is not constant.
    IntegrationError, CannotStickError
        As for :func:`~granfric.simulation.integrate.simulate`.
    """
    names = sensitivity_parameters(model, tuple(n for n in model.parameter_names if n not in ("m", "k", "V"))
                                   if params is None else params)
    t_end = check_run_args(t_end, rtol, None, max_step, max_steps)
    s = prepare_run(model, p, y0=y0, perturbation=perturbation, method=method, rtol=rtol, atol=atol, drive=drive)
    _check_drive_velocity(names, s.seg_t, s.hold_from)
    cv = compiled_variational(model, names)
    values = np.array([p[n] for n in names], dtype=float)
    Y0 = _initial_augmented(s.y0, s.phase0, model.can_stick, len(names))
    N, n = Y0.size, s.y0.size
    lo, hi = np.full(N, -np.inf), np.full(N, np.inf)
    lo[:n], hi[:n] = s.lo, s.hi
    # the structure (n) rides on atol for every method: the driver locates the extrema of the n state columns
    # only, and an implicit method takes its block stepper (driver.BLOCK_STEPPERS)
    stepper, aug_atol = s.method, block_atol(augmented_atol(s.atol, s.rtol, values), n)
    stepper = driver.BLOCK_STEPPERS.get(stepper, stepper)
    r = driver.run(cv, s.par, Y0, s.phase0, t_end, stepper, s.rtol, aug_atol, s.seg_t, s.seg_V, s.hold_from,
                   sample_grid(t_eval, t_end), int(max_steps), s.vtol, float(max_step), lo, hi, jump=cv.jump)
    check_run(s, r, int(max_steps))
    return _result(s, cv, r, names)


def _result(s, cv, r: driver.HybridRun, names: tuple[str, ...]) -> ModelSensitivity:
    n, T = cv.n, r.t.size
    events = run_events(r, n)
    stuck = (r.phase == STUCK) | ((r.phase == HOLD) & s.model.can_stick)
    return ModelSensitivity(t=r.t, y=r.y[:, :n].copy(), Phi=r.y[:, n:n + n * n].reshape(T, n, n).copy(),
                            S=r.y[:, n + n * n:].reshape(T, n, len(names)).copy(), params=names,
                            names=("s", "v", *s.model.state), stuck=stuck, events=events, n_steps=r.n_steps,
                            n_rhs=r.n_field, n_jac=r.n_jac, method=s.method, rtol=s.rtol,
                            atol=augmented_atol(s.atol, s.rtol, np.array([s.p[m] for m in names], dtype=float)),
                            model=s.model, p=s.p)

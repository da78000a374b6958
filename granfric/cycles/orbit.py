r"""Periodic orbits of any model file, by Newton on the return map of the section ``v = V``, ``dv/dt > 0``.

For a :class:`~granfric.model.spec.Model` the state is ``y = (s, v, q...)``.
On the section :math:`\Sigma = \{v = V,\ \dot v > 0\}` (the slider overtakes
the drive: crossed once per period by the smooth cycles around steady sliding
and, in its slip, by a stick-slip cycle) a point is ``x = (s, q...)``, and the
return map :math:`P(x)` is the state at the next crossing, reached after the
return time :math:`T(x)`.  Both come from one run of the compiled engine
(:mod:`granfric.simulation.engine`) that stops at the located crossing, with
the model's real stick phase where it can stick.  A cycle is a zero of
:math:`P(x) - x`, solved by Newton's method with the Jacobian :math:`DP` from
central differences of the return map (steps :data:`FD_REL_STEP` of each
variable's scale; Newton's corrections are measured in units of the scale plus
the variable's size); the Floquet multipliers of the cycle are the eigenvalues
of :math:`DP` at the solution (the trivial multiplier 1 of the flow direction
is not among them, being off the section).  A multiplier within the
differences' accuracy of the unit circle leaves ``stable`` undecided (None).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from granfric.analysis.model_stability import steady_values
from granfric.model.errors import GranfricError
from granfric.model.params import ParameterError
from granfric.model.spec import Model, ModelParams
from granfric.simulation.codes import SLIDE, ST_OK, VTOL_REL
from granfric.simulation.engine import driver
from granfric.simulation.engine.field_code import CompiledField, compiled_field
from granfric.simulation.engine.hybrid import EV_SECTION
from granfric.simulation.model_run import default_atol, resolve_method

__all__ = ["FD_REL_STEP", "NEWTON_MAXITER", "NEWTON_XTOL", "Orbit", "OrbitError", "find_orbit", "return_map"]

#: relative tolerance of the runs of the return map
ORBIT_RTOL = 1e-11
#: central-difference step of the return map's Jacobian, relative to each variable's scale
FD_REL_STEP = 1e-6
#: Newton stops when the scaled correction is below this ...
NEWTON_XTOL = 1e-9
#: ... or gives up after this many iterations
NEWTON_MAXITER = 12
#: a multiplier within this many times rtol / FD_REL_STEP (the differences' round-off) of the unit circle
#: leaves the stability undecided
STABILITY_MARGIN = 100.0
#: an orbit whose velocity swings by less than this fraction of V about V is steady sliding (which lies on the
#: section), not a cycle: the differenced return map resolves no smaller orbit
MIN_AMPLITUDE = 100.0 * FD_REL_STEP
#: longest return time searched, in periods of the guess (a run that finds no crossing by then fails)
MAX_RETURN_FACTOR = 4.0


class OrbitError(GranfricError, RuntimeError):
    """No periodic orbit was found from the given start (the message says why): a search that did not
    succeed, not a bad parameter."""


@dataclass(frozen=True, eq=False)
class Orbit:
    """A periodic orbit of a model file on the section ``v = V``, ``dv/dt > 0`` (SI units).

    Attributes
    ----------
    model : Model
    params : ModelParams
    period : float
        The return time (s).
    y0 : ndarray
        The state ``(s, V, q...)`` on the section.
    multipliers : ndarray of complex
        Eigenvalues of the return map's Jacobian (the nontrivial Floquet multipliers), largest modulus first.
    jacobian : ndarray
        ``DP``, the return map's Jacobian in ``(s, q...)``.
    stable : bool or None
        All multipliers inside the unit circle; None when one lies within its accuracy of it.
    residual : float
        ``|P(x) - x|`` in units of the variables' scales at the solution.
    kind : str
        ``"stick-slip"`` when the slider sticks in a period, else ``"oscillation"``.
    t, y : ndarray
        One period sampled at every step, from the section to the section.
    iterations : int
        Newton iterations taken.
    method, rtol : str, float
        The engine's stepper and tolerance.
    """

    model: Model
    params: ModelParams
    period: float
    y0: np.ndarray
    multipliers: np.ndarray
    jacobian: np.ndarray
    stable: bool | None
    residual: float
    kind: str
    t: np.ndarray
    y: np.ndarray
    iterations: int
    method: str
    rtol: float


@dataclass(frozen=True)
class _Map:
    """What :func:`return_map` needs besides the point: compiled functions, packed values, tolerances."""

    model: Model
    params: ModelParams
    cf: CompiledField
    par: np.ndarray
    atol: np.ndarray
    scale: np.ndarray
    method: str
    rtol: float


def _setup(model: Model, p: ModelParams, method: str, rtol: float) -> _Map:
    if p["m"] <= 0:
        raise ParameterError(f"m = {p['m']!r} kg: a cycle of the inertial flow needs m > 0")
    y_ss, _route = steady_values(model, p)
    scale = default_atol(model, p, y_ss, 1.0)
    cf = compiled_field(model)
    return _Map(model, p, cf, cf.pack(p), rtol * scale, scale, resolve_method(model, p, method, rtol), rtol)


def _run(mp: _Map, y: np.ndarray, t_end: float, count: int, t_after: float = 0.0) -> driver.HybridRun:
    """The engine from ``y`` (sliding, or stuck where at rest) until the ``count``-th crossing of the section."""
    V = mp.params["V"]
    phase = SLIDE
    return driver.run(mp.cf, mp.par, y, phase, t_end, mp.method, mp.rtol, mp.atol, np.array([0.0]),
                      np.array([V]), np.inf, None, 50_000_000, VTOL_REL * V, section=(V, count, t_after))


def _section_point(mp: _Map, x: np.ndarray) -> np.ndarray:
    """The state ``(s, V, q...)`` of the section point ``x = (s, q...)``."""
    return np.concatenate([x[:1], [mp.params["V"]], x[1:]])


def return_map(mp: _Map, x: np.ndarray, T_guess: float) -> tuple[np.ndarray, float, driver.HybridRun]:
    """``(P(x), T(x), run)``: the next crossing of the section from ``x = (s, q...)`` on it."""
    r = _run(mp, _section_point(mp, x), MAX_RETURN_FACTOR * T_guess, 1)
    if r.status != ST_OK or not np.any(r.ev_kind == EV_SECTION):
        raise OrbitError(f"model {mp.model.name!r}: no return to the section v = V within "
                         f"{MAX_RETURN_FACTOR:g} x {T_guess:.6g} s from s = {x[0]:.6g} m (status {r.status}): "
                         "the start is not near a cycle")
    y1 = r.y[-1]
    return np.concatenate([y1[:1], y1[2:]]), float(r.t[-1]), r


def _jacobian(mp: _Map, x: np.ndarray, T: float) -> np.ndarray:
    """``DP`` at ``x`` by central differences of the return map."""
    sc = np.concatenate([mp.scale[:1], mp.scale[2:]])
    J = np.empty((x.size, x.size))
    for i in range(x.size):
        d = np.zeros(x.size)
        d[i] = FD_REL_STEP * sc[i]
        J[:, i] = (return_map(mp, x + d, T)[0] - return_map(mp, x - d, T)[0]) / (2.0 * d[i])
    return J


def guess(model: Model, p: ModelParams, t_settle: float, *, method: str = "auto", rtol: float = 1e-9,
          perturbation: float = 1e-3) -> tuple[np.ndarray, float]:
    """``(x, T)``: a section point and return time after ``t_settle`` s from perturbed steady sliding."""
    mp = _setup(model, p, method, rtol)
    y_ss, _route = steady_values(model, p)
    y = np.array(y_ss, dtype=float)
    y[0] *= 1.0 + perturbation
    r = _run(mp, y, 10.0 * t_settle, 2, t_after=t_settle)
    sec = np.flatnonzero(r.ev_kind == EV_SECTION)
    if r.status != ST_OK or sec.size < 2:
        raise OrbitError(f"model {model.name!r}: the run from steady sliding does not cross v = V twice "
                         f"after {t_settle:.6g} s: it settles (steady sliding is stable) or stops; "
                         "give a guess or a longer t_settle")
    y1 = r.ev_y[sec[-1]]
    return np.concatenate([y1[:1], y1[2:]]), float(r.ev_t[sec[-1]] - r.ev_t[sec[-2]])


def find_orbit(model: Model, p: ModelParams, *, start: tuple[np.ndarray, float] | None = None,
               t_settle: float | None = None, method: str = "auto", rtol: float = ORBIT_RTOL) -> Orbit:
    """The periodic orbit of ``model`` at ``p`` through the section ``v = V`` (module docstring).

    Parameters
    ----------
    model : Model
    p : ModelParams
        Values with ``m > 0``.
    start : (x, T), optional
        A section point ``(s, q...)`` and its return time; default :func:`guess` after ``t_settle``.
    t_settle : float, optional
        Settling time of the default guess (s); needed without ``start``.
    method : {"auto", "dp8", "rodas4", ...}
        The engine's stepper.
    rtol : float
        Tolerance of the return map's runs.

    Returns
    -------
    Orbit

    Raises
    ------
    OrbitError
        No return to the section, Newton does not converge, or it converges to steady sliding (which
        lies on the section; the message says which).
    """
    if start is None:
        if t_settle is None or not t_settle > 0:
            raise ParameterError("find_orbit needs start=(x, T) or t_settle > 0 (s) for the default guess")
        start = guess(model, p, float(t_settle), method=method)
    mp = _setup(model, p, method, rtol)
    x, T = np.array(start[0], dtype=float), float(start[1])
    base = np.concatenate([mp.scale[:1], mp.scale[2:]])
    iterations = 0
    for _ in range(NEWTON_MAXITER):
        iterations += 1
        Px, T, _ = return_map(mp, x, T)
        J = _jacobian(mp, x, T)
        dx = np.linalg.solve(J - np.eye(x.size), -(Px - x))
        x = x + dx
        sc = base + np.abs(x)
        if np.max(np.abs(dx) / sc) < NEWTON_XTOL:
            break
    else:
        raise OrbitError(f"model {model.name!r}: Newton on the return map did not converge in "
                         f"{NEWTON_MAXITER} iterations (last correction {np.max(np.abs(dx) / sc):.3g} scales)")
    Px, T, run = return_map(mp, x, T)
    swing = float(np.max(np.abs(run.y[:, 1] - p["V"]))) / p["V"]
    if swing < MIN_AMPLITUDE:
        raise OrbitError(f"model {model.name!r}: Newton converged to steady sliding, not a cycle (the orbit's "
                         f"velocity swings by {swing:.2g} of V, below the {MIN_AMPLITUDE:g} the differenced "
                         "return map resolves); start nearer a cycle")
    J = _jacobian(mp, x, T)
    sc = base + np.abs(x)
    mult = np.linalg.eigvals(J)
    mult = mult[np.argsort(-np.abs(mult))]
    accuracy = STABILITY_MARGIN * mp.rtol / FD_REL_STEP
    mod = np.abs(mult)
    stable = None if np.any(np.abs(mod - 1.0) <= accuracy) else bool(np.all(mod < 1.0))
    kind = "stick-slip" if np.any(run.phase != SLIDE) else "oscillation"
    return Orbit(model=model, params=p, period=T, y0=_section_point(mp, x), multipliers=mult, jacobian=J,
                 stable=stable, residual=float(np.max(np.abs(Px - x) / sc)), kind=kind, t=run.t, y=run.y,
                 iterations=iterations, method=mp.method, rtol=mp.rtol)

"""Sensitivities of the hybrid stick-slip flow: the state transition matrix across stick and slip events.

:func:`flow_sensitivity` integrates the inertial hybrid system (constant drive)
with the compiled Dormand-Prince 8(5,3) on the state and its variational
equation (kernel ``sens_run`` of :mod:`granfric.simulation.sensitivity_template`)
and returns ``Phi = d y(t_end) / d y(0)``, the derivative of the final state
with respect to the initial one, as needed by shooting on stick-slip cycles.

Between events ``dPhi/dt = J(y) Phi`` with the generated Jacobian ``jac``; in
the stuck phase Phi is in closed form; at each event the perturbation is
mapped across the switching surface by a saltation matrix (see
:func:`flow_sensitivity`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from granfric.model.params import ParameterError, Params
from granfric.simulation.codes import EVENT_NAMES, SLIDE, ST_OK, STATUS_NAMES, STUCK, VTOL_REL
from granfric.simulation.kernels import kernels_for
from granfric.simulation.stiffness import state_scales

__all__ = ["FlowSensitivity", "flow_sensitivity"]

#: names of the statistics vector of the kernel (``S_STEPS`` ... of the adaptive template)
_STAT_NAMES = ("n_steps", "n_rhs", "n_rejected", "n_jac", "n_lu", "n_substeps")


@dataclass(frozen=True)
class FlowSensitivity:
    """The final state of a hybrid run and its derivative with respect to the initial state.

    Attributes
    ----------
    t_end : float
        End time (s).
    y : ndarray, shape (3,)
        Final state ``(s, v, z)`` (m, m/s, m).
    stm : ndarray, shape (3, 3)
        State transition matrix ``Phi[i, j] = d y_i(t_end) / d y_j(0)``, with the saltation
        matrices of the events composed in time order.
    events : list of (float, str)
        The events ``(t, kind)``, kind ``"stick"`` or ``"slip"`` (release).
    event_states : list of ndarray
        The state (3,) at each event (a stick's v is the residual of the located v = 0, the
        sliding field f- of its saltation is evaluated there).
    saltations : list of ndarray
        The (3, 3) saltation matrix applied at each event, in the order of ``events``.
    pieces : list of ndarray
        The (3, 3) state transition matrices of the smooth pieces between the events (one more
        than the events, the last one ending at ``t_end``): ``stm = pieces[n] S_n ... S_1 pieces[0]``.
    stats : dict
        ``n_steps`` (accepted), ``n_rejected``, ``n_rhs`` (field evaluations), ``n_jac``
        (Jacobian evaluations), ``n_substeps`` (event location), ``rtol``, ``atol``.
    """

    t_end: float
    y: np.ndarray
    stm: np.ndarray
    events: list = field(default_factory=list)
    event_states: list = field(default_factory=list)
    saltations: list = field(default_factory=list)
    pieces: list = field(default_factory=list)
    stats: dict = field(default_factory=dict)


def _check(params: Params, y0, t_end: float, rtol: float) -> np.ndarray:
    """The validated start state (a float array of 3); :class:`ParameterError` otherwise."""
    if not (isinstance(t_end, (int, float, np.floating, np.integer)) and math.isfinite(t_end) and t_end > 0):
        raise ParameterError(f"t_end = {t_end!r}: need a finite time > 0 (s)")
    if not (math.isfinite(rtol) and 0 < rtol < 1):
        raise ParameterError(f"rtol = {rtol!r}: need a finite value in (0, 1)")
    if not params.m > 0:
        raise ParameterError(f"m = {params.m!r}: the sensitivities need the inertial system (m > 0)")
    y = np.asarray(y0, dtype=float)
    if y.shape != (3,) or not np.all(np.isfinite(y)):
        raise ParameterError(f"y0 = {y0!r}: need three finite values (s, v, z)")
    if y[1] < 0:
        raise ParameterError(f"y0 = {y0!r}: need v >= 0 (v = 0 starts stuck)")
    return y


def flow_sensitivity(params: Params, y0, t_end: float, *, rtol: float = 1e-10, atol=None,
                     model=None) -> FlowSensitivity:
    """Final state of the hybrid stick-slip flow and its state transition matrix ``d y(t_end)/d y(0)``.

    The inertial system (Eq. 1) with the constant drive ``params.V`` and the stick phase on is
    integrated from ``y0`` by the compiled DOP853 of ``simulate(..., method="dp8")`` (the same
    steps, event location and stuck phase) together with the variational equation
    ``dPhi/dt = J(y) Phi``, ``Phi(0) = I``; the error control is on both (the scale of
    ``Phi_ij`` is ``rtol (atol_i/atol_j + |Phi_ij|)``: controlling y alone leaves Phi
    inaccurate where the motion is small against ``|y|``, near a fixed point), so the steps
    are those of ``simulate`` or shorter.

    Parameters
    ----------
    params : Params
        SI parameters, inertial (``m > 0``); use ``A = 0`` or not, the coupling follows ``A != 0``.
    y0 : array_like (s, v, z)
        Start state: sliding when ``v > 0``, stuck when ``v = 0``.  For a stuck start the v column
        of the result is 0 (the stuck flow does not depend on v).
    t_end : float
        End time (s), finite and > 0.
    rtol : float
        Relative tolerance of the steps.
    atol : float or array_like (3,), optional
        Absolute tolerance per ``(s, v, z)``; default ``rtol (F_0/k, V, z_m)``,
        ``F_0`` = :func:`~granfric.simulation.stiffness.compacted_threshold`.
    model : Model, optional
        Its kernels (:func:`~granfric.simulation.kernels.kernels_for`); default LZH2000.

    Returns
    -------
    FlowSensitivity

    Raises
    ------
    ParameterError
        Invalid ``t_end``, ``y0`` (v < 0), ``rtol``, ``atol`` or a quasi-static ``params``.
    RuntimeError
        The integration stopped before ``t_end`` (status of the kernel).

    Notes
    -----
    The flow is piecewise smooth: at an event the field jumps from ``f-`` to ``f+`` on a
    surface ``h(y) = 0``.  A perturbation ``dy`` before it moves the event time by
    ``dt = -grad(h) . dy / (grad(h) . f-)``, and during that interval the perturbed trajectory
    follows the other field, so just after the event ``dy+ = S dy-`` with the saltation matrix

    .. math:: S = I + \\frac{(f_+ - f_-)\\, \\nabla h^T}{\\nabla h \\cdot f_-},

    which satisfies ``S f- = f+``.  The matrix of the whole run is ``Phi = Phi_n S_n ... S_1
    Phi_0``, the smooth pieces' matrices and the events' saltations in time order.

    stick
        ``h = v`` (``grad h = e_v``), ``f-`` the sliding field at the located v = 0, ``f+ = (V,
        0, G(s, 0, z))``: S zeroes the v row (the slider is held at v = 0).
    stuck
        ``ds/dt = V``, ``dz/dt = c z + a s + b``: ``Phi = [[1, 0, 0], [0, 0, 0], [a (e^{c tau} -
        1)/c, 0, e^{c tau}]]``.
    slip
        ``h = g = k s - F(z, 0)``, ``grad h = (k, 0, -F_z(z, 0))`` (taken as ``m grad(dv/dt)``
        from the generated Jacobian at v = 0), ``f-`` the stuck field, ``f+`` the sliding field;
        they differ by ``(0, g/m, 0)``, 0 at the release, so S is the identity to round-off.
    """
    y = _check(params, y0, t_end, rtol)
    p = params
    if atol is None:
        atol_a = rtol * state_scales(p)
    else:
        atol_a = np.broadcast_to(np.asarray(atol, dtype=float), (3,)).copy()
        if not np.all(np.isfinite(atol_a)) or np.any(atol_a <= 0):
            raise ParameterError(f"atol = {atol!r}: need finite values > 0 (scalar or per (s, v, z))")
    K = kernels_for(model)
    phase0 = SLIDE if y[1] > 0 else STUCK
    vtol = VTOL_REL * abs(float(p.V))
    t, yf, stm, ev_t, ev_k, ev_y, sal, pieces, st, status = K.sens_run(K.pack(p), bool(p.A != 0), y.copy(), phase0,
                                                          float(t_end), float(rtol), atol_a, vtol)
    if status != ST_OK:
        raise RuntimeError(f"flow_sensitivity stopped at t = {t:.6g} s: {STATUS_NAMES.get(int(status), status)}")
    stats: dict[str, object] = {name: int(v) for name, v in zip(_STAT_NAMES, st, strict=True)}
    stats.update(rtol=float(rtol), atol=tuple(float(a) for a in atol_a))
    events = [(float(te), EVENT_NAMES[int(k)]) for te, k in zip(ev_t, ev_k, strict=True)]
    return FlowSensitivity(t_end=float(t_end), y=np.array(yf), stm=np.array(stm), events=events,
                           event_states=[np.array(y) for y in ev_y],
                           saltations=[np.array(s) for s in sal], pieces=[np.array(q) for q in pieces],
                           stats=stats)

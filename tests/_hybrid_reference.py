"""An independent reference for the hybrid stick-slip system: scipy ``solve_ivp`` with events.

Independent of granfric's drivers and compiled kernels: the sliding field is
the sympy model lambdified by :func:`granfric.model.equations.numeric_rhs`; the
stuck phase is *integrated* (``ds/dt = V``, ``dz/dt = G(s, 0, z)``), not solved
in closed form; every event is a ``solve_ivp`` event on DOP853's dense output:

- stick: ``v = 0`` from above (terminal); at ``v = 0`` the slider slides on iff
  ``k s - F(z, 0) >= 0``;
- release: ``k s - F(z, 0) = 0`` from below while stuck (terminal);
- every extremum of s, v and z: their time derivative through zero (located,
  not terminal).

Inertial runs with a constant drive only (what the tests need).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from granfric.model import equations as eq

__all__ = ["RefRun", "reference_run"]

#: the reference's tolerances (relative; absolute per variable is this times its scale)
REF_RTOL = 1e-12


@dataclass
class RefRun:
    """The reference solution: transitions, located extrema, and the dense pieces."""

    transitions: list = field(default_factory=list)     # (t, "stick" | "slip")
    extrema: list = field(default_factory=list)          # (t, var 0/1/2, "min" | "max", value)
    pieces: list = field(default_factory=list)           # (t0, t1, sol, stuck)
    t_end: float = 0.0

    def state(self, t: float) -> np.ndarray:
        """``(s, v, z)`` at ``t`` from the dense pieces."""
        for t0, t1, sol, stuck in self.pieces:
            if t0 <= t <= t1:
                y = sol(t)
                return np.array([y[0], 0.0, y[1]]) if stuck else np.asarray(y)
        raise ValueError(f"t = {t} outside the reference run")

    def range_of(self, var: int, t0: float, t1: float) -> tuple[float, float]:
        """Min and max of variable ``var`` on ``[t0, t1]``: extrema, phase boundaries and the window ends."""
        vals = [self.state(t0)[var], self.state(t1)[var]]
        vals += [val for (t, vv, _k, val) in self.extrema if vv == var and t0 <= t <= t1]
        for a, b, _sol, _stuck in self.pieces:
            for tb in (a, b):
                if t0 <= tb <= t1:
                    vals.append(self.state(tb)[var])
        return min(vals), max(vals)


def _static_friction(params):
    """``F(z, 0)`` of Eq. (2) as a numpy function of z, lambdified from :func:`granfric.model.equations.friction`."""
    fn = sp.lambdify((eq.z, eq.PARAM_SYMBOLS), eq.friction(eq.z, 0), modules="numpy")
    pv = tuple(params.as_dict().values())
    return lambda zz: float(fn(zz, pv))


def _slide(params, f, Fs, t0, y0, t_end, scale, ref):
    """One sliding piece to a stick (or a grazing contact) or t_end; returns (t, y, stuck?)."""
    def stick(t, y):
        return y[1]
    stick.terminal, stick.direction = True, -1
    ext = [lambda t, y, i=i: f(y)[i] for i in range(3)]
    sol = solve_ivp(lambda t, y: f(y), (t0, t_end), y0, method="DOP853", rtol=REF_RTOL, atol=REF_RTOL * scale,
                    events=[stick, *ext], dense_output=True)
    graze = _first_graze(sol, t0)
    if graze is not None:
        te, ye = graze, sol.sol(graze)
    elif sol.status == 1 and len(sol.t_events[0]):
        te, ye = float(sol.t_events[0][0]), np.array(sol.y_events[0][0])
    else:
        te, ye = None, None
    t_stop = float(sol.t[-1]) if te is None else float(te)
    ref.pieces.append((t0, t_stop, sol.sol, False))
    for i in range(3):
        for tx, yx in zip(sol.t_events[i + 1], sol.y_events[i + 1]):
            if tx <= t_stop:
                h = 1e-9 * (1.0 + abs(tx))
                rising = f(sol.sol(tx + h))[i] > f(sol.sol(tx - h))[i]
                ref.extrema.append((float(tx), i, "min" if rising else "max", float(yx[i])))
    if te is None:
        return float(sol.t[-1]), sol.y[:, -1], False
    return _at_stick(params, Fs, te, ye, ref)


def _first_graze(sol, t0):
    """The first ``v = 0`` before a located minimum of v at or below 0 (a dip between steps), or None."""
    t_min = [te for te, ye in zip(sol.t_events[2], sol.y_events[2]) if ye[1] <= 0.0 and te > t0]
    if not t_min:
        return None
    tm = float(t_min[0])
    stick = sol.t_events[0]
    if len(stick) and stick[0] <= tm:
        return None                      # the terminal stick event comes first
    maxima = [te for te in sol.t_events[2] if te < tm and sol.sol(te)[1] > 0.0]
    ta = float(maxima[-1]) if maxima else t0
    return brentq(lambda tt: sol.sol(tt)[1], ta, tm, xtol=1e-15 * max(1.0, abs(tm)), rtol=4 * np.finfo(float).eps)


def _at_stick(params, Fs, te, ye, ref):
    """Tie rule at a located ``v = 0``: slide on iff ``k s - F(z, 0) >= 0``, else stick."""
    ye = np.array(ye, dtype=float)
    ye[1] = 0.0
    if params.k * ye[0] - Fs(ye[2]) >= 0.0:
        return float(te), ye, False
    ref.transitions.append((float(te), "stick"))
    return float(te), ye, True


def _stuck(params, f, Fs, t0, y0, t_end, scale, ref):
    """One stuck piece (integrated) to the release or t_end."""
    V, k = params.V, params.k

    def rhs(t, y):
        return [V, f([y[0], 0.0, y[1]])[2]]

    def release(t, y):
        return k * y[0] - Fs(y[1])
    release.terminal, release.direction = True, 1
    sol = solve_ivp(rhs, (t0, t_end), [y0[0], y0[2]], method="DOP853", rtol=REF_RTOL,
                    atol=REF_RTOL * scale[[0, 2]], events=[release], dense_output=True)
    ref.pieces.append((t0, float(sol.t[-1]), sol.sol, True))
    if sol.status == 1 and len(sol.t_events[0]):
        te, ye = float(sol.t_events[0][0]), sol.y_events[0][0]
        ref.transitions.append((te, "slip"))
        return te, np.array([ye[0], 0.0, ye[1]]), False
    return float(sol.t[-1]), np.array([sol.y[0, -1], 0.0, sol.y[1, -1]]), True


def reference_run(params, t_end: float, y0, max_pieces: int = 1_000_000) -> RefRun:
    """The hybrid run of ``params`` from ``y0 = (s, v, z)`` (at rest iff ``v == 0`` and stuck) to ``t_end``."""
    f = eq.numeric_rhs(params, inertia=True)
    Fs = _static_friction(params)
    F_0 = abs(params.F_d) + params.beta * params.z_m / params.R
    scale = np.array([F_0 / params.k, params.V, params.z_m])
    ref = RefRun(t_end=float(t_end))
    t, y = 0.0, np.asarray(y0, dtype=float).copy()
    stuck = y[1] == 0.0 and params.k * y[0] - Fs(y[2]) <= 0.0
    for _ in range(max_pieces):
        if t >= t_end:
            break
        step = _stuck if stuck else _slide
        t, y, stuck = step(params, f, Fs, t, y, t_end, scale, ref)
    return ref

"""An independent reference for the hybrid run of any model file: scipy ``solve_ivp`` with its own events.

Independent of granfric's engine: the sliding field and the field at rest are
the model's sympy expressions lambdified here; each phase is one
``solve_ivp`` call whose terminal event ends it:

- sliding: ``v = 0`` from above; at ``v = 0`` the slider sticks iff
  ``k s - F(0, q) < 0``;
- stuck: ``k s - F(0, q) = 0`` from below (the release);
- drive segments and the hold start new calls at their times; held, a model
  that can stick keeps the slider at rest (``ds/dt = 0``), one that cannot
  slides on with the drive stopped.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

__all__ = ["ModelRef", "model_reference"]


@dataclass
class ModelRef:
    """The reference: transitions ``(t, kind)`` and the dense pieces ``(t0, t1, sol, phase)``."""

    transitions: list = field(default_factory=list)
    pieces: list = field(default_factory=list)

    def __call__(self, t: np.ndarray) -> np.ndarray:
        """The state at the times ``t`` (rows), from the piece that holds each time (the later one at a joint)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.empty((t.size, self.pieces[0][2].sol(self.pieces[0][0]).size))
        for i, tt in enumerate(t):
            for t0, t1, sol, _ in reversed(self.pieces):
                if t0 <= tt <= t1:
                    out[i] = sol.sol(tt)
                    break
        return out


def _functions(model, p):
    S = model.symbols
    ys, subs = model.state_symbols(True), p.subs()
    Vsym = sp.Symbol("V_run")
    rep = {**{k: v for k, v in subs.items() if k != S["V"]}, S["V"]: Vsym}
    slide = sp.lambdify([ys, Vsym], [sp.sympify(f).xreplace(rep) for f in model.field(True)])
    jac = sp.lambdify([ys, Vsym], sp.Matrix(model.field(True)).jacobian(ys).xreplace(rep).tolist())
    if not model.can_stick:
        return slide, jac, None, None
    rest = [Vsym, 0, *(g.subs(S["v"], 0) for g in model.evolution)]
    rest_f = sp.lambdify([ys, Vsym], [sp.sympify(f).xreplace(rep) for f in rest])
    g = sp.lambdify([ys], (S["k"] * S["s"] - model.static_friction()).xreplace(rep))
    return slide, jac, rest_f, g


def model_reference(model, p, y0, t_end: float, *, segments=(), hold_from=None, rtol: float = 1e-12, atol=None,
                    method: str = "DOP853") -> ModelRef:
    """The reference run of ``model`` at ``p`` from ``y0`` (module docstring); ``segments``: ``(t_i, V_i)``."""
    slide, jac, rest, g = _functions(model, p)
    segs = list(segments) or [(0.0, p["V"])]
    bounds = sorted({t for t, _ in segs[1:]} | ({hold_from} if hold_from is not None else set()) | {t_end})
    ref = ModelRef()
    t, y, phase = 0.0, np.array(y0, dtype=float), "slide"
    if rest is not None and y[1] == 0.0 and g(y) <= 0.0:
        phase = "stuck"
    while t < t_end:
        tb = min(b for b in bounds if b > t)
        V = 0.0 if hold_from is not None and t >= hold_from else [v for ts, v in segs if ts <= t][-1]
        held = hold_from is not None and t >= hold_from
        if held and rest is not None:
            y[1] = 0.0
            fun, ev, extra = (lambda tt, yy, V=V: rest(yy, V)), None, {}
        elif phase == "stuck":
            fun, extra = (lambda tt, yy, V=V: rest(yy, V)), {}
            ev = lambda tt, yy: g(yy)
            ev.terminal, ev.direction = True, 1.0
        else:
            fun = lambda tt, yy, V=V: slide(yy, V)
            extra = {"jac": (lambda tt, yy, V=V: np.array(jac(yy, V), dtype=float))} if method != "DOP853" else {}
            ev = (lambda tt, yy: yy[1]) if rest is not None else None
            if ev is not None:
                ev.terminal, ev.direction = True, -1.0
        sol = solve_ivp(fun, (t, tb), y, method=method, rtol=rtol, atol=atol, dense_output=True,
                        events=ev, **extra)
        assert sol.status >= 0, sol.message
        ref.pieces.append((t, float(sol.t[-1]), sol, phase))
        t, y = float(sol.t[-1]), sol.y[:, -1].copy()
        if sol.status == 1:
            if phase == "stuck":
                phase = "slide"
                ref.transitions.append((t, "slip"))
            else:
                y[1] = 0.0
                if g(y) < 0.0:
                    phase = "stuck"
                    ref.transitions.append((t, "stick"))
    return ref

"""The stability of the measured machine at the fitted parameters: its critical stiffness and ``k / k_c``.

Two routes to the critical stiffness ``k_c`` (lab units, 1/um: mu per um):

- the quasi-static Ruina formula ``sigma (b - a) / Dc`` of a one-state law with
  parameters ``a``, ``b``, ``Dc`` (``sigma = 1`` in friction units);
- for any model file, granfric's own stability analysis: the largest Hopf
  stiffness ``k*`` of :func:`granfric.analysis.hopf.critical_stiffness` (with
  the forward model's inertia) at each segment's load-point velocity, the
  model's values from :meth:`granfric.fitting.forward.Experiment.si_values`,
  converted back with ``k_lab = k_SI / (1e6 sigma)``.

The largest over the velocities is ``k_c``.  Its error and that of ``k / k_c``
are propagated from the fit's covariance (central differences of ``k_c`` in
each fitted parameter).  Steady sliding is stable for ``k > k_c``; with ``k <
k_c`` (which needs ``b > a`` for these laws) the machine would stick-slip;
``k_c <= 0`` or no Hopf stiffness at all means stable at any stiffness.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from granfric.analysis.hopf import critical_stiffness as hopf_stiffness
from granfric.fitting.forward import SIGMA
from granfric.fitting.lsq import FitError, FitResult
from granfric.model.errors import GranfricError

__all__ = ["Stability", "critical_stiffness", "machine_stability", "ruina_k_c"]

#: relative step of the central differences of k_c
DK_STEP = 1e-4
#: k/k_c within this many of its errors of 1 is called marginal
MARGIN = 2.0


@dataclass(frozen=True)
class Stability:
    """The critical stiffness of a fit and the machine's verdict (lab units: 1/um).

    Attributes
    ----------
    k, k_err : float
        The fitted (or fixed, error 0) machine stiffness.
    k_c, k_c_err : float or None
        Critical stiffness from the model file (None: no Hopf stiffness > 0) and its 1-sigma error.
    k_c_velocity : float or None
        The load-point velocity (um/s) at which ``k_c`` is largest.
    k_c_by_velocity : dict of float to float or None
    ruina, ruina_err : float or None
        ``sigma (b - a) / Dc`` for a one-state law with ``a, b, Dc`` (None otherwise) and its error.
    ratio, ratio_err : float or None
        ``k / k_c`` and its error (None unless ``k_c > 0``).
    verdict : str
    """

    k: float
    k_err: float
    k_c: float | None
    k_c_err: float | None
    k_c_velocity: float | None
    k_c_by_velocity: dict[float, float | None]
    ruina: float | None
    ruina_err: float | None
    ratio: float | None
    ratio_err: float | None
    verdict: str

    @property
    def stable(self) -> bool:
        return bool(self.k_c is None or self.k_c <= 0 or self.k > self.k_c)

    def as_dict(self) -> dict:
        unit = "1/um"
        return {"k": {"value": self.k, "error": self.k_err, "unit": unit},
                "k_c": {"value": self.k_c, "error": self.k_c_err, "unit": unit,
                        "velocity": {"value": self.k_c_velocity, "unit": "um/s"},
                        "by_velocity": [{"V": v, "k_c": k} for v, k in self.k_c_by_velocity.items()],
                        "route": "largest Hopf stiffness k* of the model file (granfric.analysis.hopf), "
                                 "with the forward model's inertia"},
                "ruina_quasistatic": {"value": self.ruina, "error": self.ruina_err, "unit": unit,
                                      "formula": "sigma (b - a) / Dc"},
                "k_over_k_c": {"value": self.ratio, "error": self.ratio_err, "unit": "1"},
                "stable": self.stable, "verdict": self.verdict}

    def describe(self) -> str:
        kc = "none (no Hopf stiffness > 0)" if self.k_c is None else f"{self.k_c:.4g} +- {_e(self.k_c_err)} 1/um"
        text = f"critical stiffness k_c {kc}"
        if self.ruina is not None:
            text += f" (Ruina sigma (b - a)/Dc = {self.ruina:.4g} +- {_e(self.ruina_err)})"
        if self.ratio is not None:
            text += f"; k/k_c = {self.ratio:.4g} +- {_e(self.ratio_err)}"
        return f"{text}: {self.verdict}"


def _e(x: float | None) -> str:
    return "?" if x is None else f"{x:.2g}"


def ruina_k_c(values: dict[str, float]) -> float:
    """``sigma (b - a) / Dc`` in 1/um (mu per um: sigma = 1 in friction units) for lab values with ``a``, ``b``,
    ``Dc`` (um)."""
    return float(values["b"] - values["a"]) / float(values["Dc"])


def critical_stiffness(result: FitResult, values: dict[str, float] | None = None) -> dict[float, float | None]:
    """k* (1/um) of the fit's model file at ``values`` (default the fit's) at each segment's velocity."""
    if result.problem is None:
        raise FitError("this fit result does not carry its experiment: use a result of fit()")
    exp = result.problem.exp
    lab = dict(result.values if values is None else values)
    out: dict[float, float | None] = {}
    for V in sorted(set(exp.segments.V)):
        p = exp.si_values(lab).replace(V=V * 1e-6)
        try:
            k = hopf_stiffness(p, inertia=exp.mass > 0)
        except GranfricError:
            k = None
        out[V] = None if k is None else float(k) / (1e6 * SIGMA)
    return out


def _gradient(fn, result: FitResult) -> np.ndarray:
    """Central differences of ``fn(values)`` in each fitted parameter (nan where ``fn`` is None)."""
    g = np.zeros(len(result.free))
    for i, name in enumerate(result.free):
        x = result.values[name]
        h = DK_STEP * max(abs(x), 1e-12)
        up, down = fn({**result.values, name: x + h}), fn({**result.values, name: x - h})
        g[i] = np.nan if up is None or down is None else (up - down) / (2 * h)
    return g


def _sd(g: np.ndarray, cov: np.ndarray) -> float | None:
    var = float(g @ cov @ g)
    return math.sqrt(var) if np.isfinite(var) and var >= 0 else None


def _k_c_at(result: FitResult, V: float):
    return lambda vals: critical_stiffness(result, vals)[V]


def machine_stability(result: FitResult) -> Stability:
    """``k_c``, ``k / k_c`` with errors from the covariance, and the verdict at the fitted values of ``result``."""
    by_v = critical_stiffness(result)
    known = {v: k for v, k in by_v.items() if k is not None}
    V = max(known, key=lambda v: known[v]) if known else None
    k_c = None if V is None else known[V]
    cov, vals, free = result.covariance, result.values, result.free
    k, k_err = float(vals["k"]), float(result.errors.get("k", 0.0))
    k_c_err = ratio = ratio_err = None
    if V is not None and k_c is not None:
        g = _gradient(_k_c_at(result, V), result)
        k_c_err = _sd(g, cov)
        if k_c > 0:
            ratio = k / k_c
            gk = np.array([1.0 if n == "k" else 0.0 for n in free])
            ratio_err = _sd((gk * k_c - k * g) / k_c**2, cov)
    ruina = ruina_err = None
    if {"a", "b", "Dc"} <= set(vals) and len(result.problem.exp.model.state) == 1:  # type: ignore[union-attr]
        ruina = ruina_k_c(vals)
        ruina_err = _sd(_gradient(ruina_k_c, result), cov)
    return Stability(k, k_err, k_c, k_c_err, V, by_v, ruina, ruina_err, ratio, ratio_err,
                     _verdict(k, k_c, ratio, ratio_err))


def _verdict(k: float, k_c: float | None, ratio: float | None, ratio_err: float | None) -> str:
    if k_c is None or k_c <= 0:
        return "stable steady sliding at any stiffness (no positive critical stiffness: not velocity weakening)"
    near = ratio is not None and ratio_err is not None and abs(ratio - 1.0) < MARGIN * ratio_err
    margin = f" (marginal: k/k_c within {MARGIN:g} errors of 1)" if near else ""
    if k > k_c:
        return f"stable steady sliding (k > k_c){margin}; a machine softer than k_c = {k_c:.3g} 1/um would stick-slip"
    return f"the machine would stick-slip at these values (k < k_c with b > a){margin}"

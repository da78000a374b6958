"""Benchmark: granfric's fit of the bundled basalt velocity step against a plain scipy script of the same fit.

Run:  python benchmarks/bench_fit.py [--data basalt] [--rtol 1e-8] [--max-nfev 300]

Both fit the quasi-static-equivalent ageing-law spring-slider (a, b, Dc, mu0, k free) to the same data,
load-point history (granfric's :func:`~granfric.fitting.steps.find_steps`) and starting point
(:func:`~granfric.fitting.lsq.start_values`), in lab units (mu, k in 1/um, Dc in um):

``granfric``
    :func:`granfric.fit` (the model file on the compiled radau5 with a 1e-5 kg slider, the Jacobian from
    the compiled parameter sensitivities, trust-region least squares).
``scipy``
    written here from the equations: ``dmu/dt = k (V_lp - V)``, ``dtheta/dt = 1 - V theta/Dc`` with ``V =
    V1 exp((mu - mu0 - b ln(V1 theta/Dc))/a)`` (quasi-static), integrated segment by segment with
    ``solve_ivp(method="Radau", rtol=--rtol)`` at the data's times, inside ``scipy.optimize.least_squares``
    (trf, bounds, its own 2-point finite-difference Jacobian).

Printed, never asserted: each one's wall time and their ratio, each parameter and the difference in
granfric's standard errors, and the two residual sums of squares.
"""
from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import least_squares

import granfric
from granfric.fitting.forward import Experiment
from granfric.fitting.labdata import load_velocity_step
from granfric.fitting.lsq import start_values
from granfric.fitting.steps import find_steps
from granfric.model.catalog import load_model

NAMES = ("a", "b", "Dc", "mu0", "k")


def plain_friction(x: np.ndarray, t: np.ndarray, seg_t, seg_V, rtol: float) -> np.ndarray:
    """mu at ``t`` of the quasi-static ageing-law spring-slider for ``x = (a, b, Dc, mu0, k)`` (lab units)."""
    a, b, Dc, mu0, k = x
    V1 = seg_V[0]
    out = np.empty_like(t)
    y = np.array([mu0, Dc / V1])
    ends = (*seg_t[1:], t[-1])
    for t0, t1, Vlp in zip(seg_t, ends, seg_V):
        def rhs(_t, y, Vlp=Vlp):
            V = V1 * math.exp((y[0] - mu0 - b * math.log(V1 * y[1] / Dc)) / a)
            return [k * (Vlp - V), 1.0 - V * y[1] / Dc]
        keep = (t >= t0) & (t < t1) if t1 < t[-1] else (t >= t0)
        sol = solve_ivp(rhs, (t0, t1), y, method="Radau", rtol=rtol, atol=[1e-12, 1e-10 * Dc / V1],
                        t_eval=np.append(t[keep], t1) if t1 < t[-1] else t[keep])
        if not sol.success:
            raise RuntimeError(sol.message)
        out[keep] = sol.y[0][: keep.sum()]
        y = sol.y[:, -1]
    return out


def plain_fit(data, seg, x0: np.ndarray, rtol: float, max_nfev: int):
    """scipy's least squares around :func:`plain_friction`: ``(x, rss, evaluations, seconds)``."""
    def residual(x):
        try:
            return data.friction - plain_friction(x, data.t, seg.t, seg.V, rtol)
        except (RuntimeError, OverflowError, ValueError):
            return np.full(data.t.size, 10.0)
    lo = np.array([1e-8, 0.0, 1e-8, -np.inf, 1e-10])
    clock = time.perf_counter()
    sol = least_squares(residual, x0, bounds=(lo, np.full(5, np.inf)), x_scale=np.abs(x0), method="trf",
                        max_nfev=max_nfev)
    return sol.x, float(sol.fun @ sol.fun), sol.nfev, time.perf_counter() - clock


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default="basalt")
    ap.add_argument("--rtol", type=float, default=1e-8)
    ap.add_argument("--max-nfev", type=int, default=300)
    args = ap.parse_args()
    data = load_velocity_step(args.data)
    seg = find_steps(data.t, data.displacement)
    exp = Experiment(load_model("rate-state-ageing"), seg, data.t)
    start = start_values(exp, data)
    granfric.fit(data, "rate-state-ageing", segments=seg, max_nfev=3)      # compile / load the kernels
    clock = time.perf_counter()
    r = granfric.fit(data, "rate-state-ageing", segments=seg, start=start, rtol=args.rtol)
    t_granfric = time.perf_counter() - clock
    x0 = np.array([start[n] for n in NAMES])
    x, rss, nfev, t_plain = plain_fit(data, seg, x0, args.rtol, args.max_nfev)
    print(f"{args.data}: {len(data)} samples, steps {seg.V} um/s; start {dict(zip(NAMES, x0.round(6)))}")
    print(f"granfric: {t_granfric:.2f} s, {r.n_forward} forward runs, converged {r.converged}, RSS {r.rss:.6e}")
    print(f"scipy   : {t_plain:.2f} s, {nfev} residual evaluations (+ its Jacobian's), RSS {rss:.6e}")
    print(f"wall-time ratio scipy / granfric: {t_plain / t_granfric:.1f}x; RSS ratio {rss / r.rss:.6f}")
    print(f"{'param':<6} {'granfric':>14} {'+-':>10} {'scipy':>14} {'diff / se':>10}")
    for name, xv in zip(NAMES, x):
        g, e = r.values[name], r.errors[name]
        print(f"{name:<6} {g:>14.6g} {e:>10.3g} {xv:>14.6g} {(xv - g) / e:>10.3f}")


if __name__ == "__main__":
    main()

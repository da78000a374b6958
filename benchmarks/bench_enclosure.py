"""Cost of a ball enclosure of l1 (and l2) against the double route, measured in one run.

Along the Hopf curves of the dry and wet presets: the vectorised double route
(``hopf_curve(..., certify="none")``, per point), the scalar double route at one
point (``hopf_summary(..., enclose=False)``), and the ball enclosure at one point
(:func:`granfric.analysis.hopf_balls.curve_enclosure`, l1 and l1 + l2); then the
generic engine (``first_lyapunov_coefficient`` with and without ``enclose``) on
the embedded planar normal form.  Prints the ratios.  Run:

    python benchmarks/bench_enclosure.py
"""
from __future__ import annotations

import time

import numpy as np
import sympy as sp

from granfric.analysis.compiled import hopf_summary
from granfric.analysis.hopf import hopf_curve
from granfric.analysis.hopf_balls import curve_enclosure
from granfric.analysis.normal_form import first_lyapunov_coefficient
from granfric.model.params import preset


def _per_call(fn, reps: int) -> float:
    fn()  # warm: generated modules, caches
    t0 = time.perf_counter()
    for _ in range(reps):
        fn()
    return (time.perf_counter() - t0) / reps


def curve_costs(name: str, n: int = 2000, n_ball: int = 200) -> dict:
    """Seconds per point of each route along the preset's Hopf curve."""
    p = preset(name)
    V = np.geomspace(1e-8, 1, n)
    hopf_curve(p, V[:10], certify="none")
    t0 = time.perf_counter()
    hopf_curve(p, V, certify="none")
    t_vec = (time.perf_counter() - t0) / n
    Vb = V[:: max(1, n // n_ball)]
    t_scalar = _per_call(lambda: hopf_summary(p.replace(V=float(Vb[0])), enclose=False), 50)
    curve_enclosure(p, float(Vb[0]))
    t0 = time.perf_counter()
    for v_ in Vb:
        curve_enclosure(p, float(v_))
    t_ball = (time.perf_counter() - t0) / len(Vb)
    t0 = time.perf_counter()
    for v_ in Vb[:40]:
        curve_enclosure(p, float(v_), second=True)
    t_ball2 = (time.perf_counter() - t0) / len(Vb[:40])
    return dict(vec=t_vec, scalar=t_scalar, ball=t_ball, ball_l2=t_ball2)


def engine_costs() -> dict:
    """Seconds per call of the generic engine, double only and with the enclosure."""
    x, y, w = sp.symbols("x y w", real=True)
    r2 = x**2 + y**2
    fld = [-y + (-0.4 * x - 0.3 * y) * r2, x + (0.3 * x - 0.4 * y) * r2, -1e12 * w + x**2 + x * y]
    at = {x: 0, y: 0, w: 0}
    t_d = _per_call(lambda: first_lyapunov_coefficient(fld, (x, y, w), at, enclose=False), 5)
    t_b = _per_call(lambda: first_lyapunov_coefficient(fld, (x, y, w), at), 5)
    return dict(double=t_d, ball=t_b)


def main() -> None:
    for name in ("dry", "wet"):
        c = curve_costs(name)
        print(f"{name}: vectorised double {c['vec'] * 1e6:.1f} us/point, scalar double {c['scalar'] * 1e3:.2f} ms, "
              f"ball l1 {c['ball'] * 1e3:.2f} ms, ball l1+l2 {c['ball_l2'] * 1e3:.2f} ms")
        print(f"   ratio ball l1 / vectorised double: {c['ball'] / c['vec']:.0f}x; "
              f"ball l1 / scalar double: {c['ball'] / c['scalar']:.1f}x")
    e = engine_costs()
    print(f"generic engine (sympy per call, stiff 3-D normal form): double {e['double'] * 1e3:.1f} ms, "
          f"with enclosure {e['ball'] * 1e3:.1f} ms, ratio {e['ball'] / e['double']:.2f}x")


if __name__ == "__main__":
    main()

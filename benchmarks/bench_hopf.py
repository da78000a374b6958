"""Time l1 at 10^4 points of the dry Hopf curve: vectorised (granfric.analysis.hopf.hopf_curve) vs naive.

The naive route calls the generic scalar engine
(granfric.analysis.normal_form.first_lyapunov_coefficient, symbolic derivatives per
call) at a sample of points and extrapolates to 10^4.  Run:

    python benchmarks/bench_hopf.py
"""
from __future__ import annotations

import time

import numpy as np

from granfric.analysis.compiled import _inertial, _param_arrays
from granfric.analysis.hopf import hopf_curve
from granfric.analysis.normal_form import first_lyapunov_coefficient
from granfric.model.equations import SYMBOLS
from granfric.model.params import preset


def main(n: int = 10_000, n_naive: int = 20) -> None:
    p = preset("dry")
    V = np.geomspace(1e-8, 1, n)
    t0 = time.perf_counter()
    _inertial(False)  # one-off symbolic preparation (cached)
    t_prep = time.perf_counter() - t0
    t0 = time.perf_counter()
    c = hopf_curve(p, V)
    t_vec = time.perf_counter() - t0
    sym = _inertial(False)
    idx = np.linspace(0, n - 1, n_naive).astype(int)
    t0 = time.perf_counter()
    naive = []
    for i in idx:
        pk = p.replace(V=float(c.V[i]), k=float(c.k_star[i]))
        pd = pk.as_dict()
        x0 = [float(x_) for x_ in sym["fp_fn"](*_param_arrays(pk))]
        at = dict(zip(sym["state"], x0))
        at.update({SYMBOLS[k_]: v_ for k_, v_ in pd.items()})
        naive.append(first_lyapunov_coefficient(sym["field"], sym["state"], at, tol=1e-7).l1)
    t_naive = (time.perf_counter() - t0) / n_naive * n
    dev = np.max(np.abs(np.array(naive) - c.l1[idx]) / np.abs(c.l1[idx]))
    print(f"symbolic preparation (once): {t_prep:.2f} s")
    print(f"vectorised l1 at {n} points: {t_vec * 1e3:.1f} ms")
    print(f"naive per-point engine, extrapolated to {n} points: {t_naive:.1f} s")
    print(f"speed-up: {t_naive / t_vec:.0f}x; max relative difference on {n_naive} points: {dev:.1e}")


if __name__ == "__main__":
    main()

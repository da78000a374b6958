"""Benchmark: sensitivities of a model run (``granfric.model_sensitivity``) against the runs they replace.

Run:  python benchmarks/bench_sensitivity.py [--repeat 3] [--rtol 1e-10] [--methods radau5,rodas4]

Two cases, each timed in this one run (best of ``--repeat`` after a warm-up
call, so sympy work and compilation are not counted), printed as ratios:

``ageing``
    ``rate-state-ageing``, preset ``lab`` at k = 450 N/m, 150 s from perturbed
    steady sliding, each implicit method of ``--methods`` (default radau5, rodas4); sensitivities in a, b,
    Dc, k (and Phi).
``lzh``
    the ``lzh`` file, preset ``dry``, 8 s from rest (four stick-slip cycles),
    dp8; sensitivities in nu, beta, k.

For each: the sensitivity run, one plain ``simulate`` run of the same
case, and the ``2 np + 1`` plain runs of central differences (which give
``S`` only, not ``Phi``); the steps of the augmented and the plain run (the
cost of including ``Phi`` and ``S`` in the error control).
"""
from __future__ import annotations

import argparse
import time

import numpy as np

import granfric as gf


def _best(fn, repeat: int) -> float:
    fn()
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _case(name, model, p, t_end, params, y0, method, rtol, repeat) -> None:
    def sens():
        return gf.model_sensitivity(model, p, t_end, params=params, y0=y0, method=method, rtol=rtol)

    def plain():
        return gf.simulate(p, t_end, y0=y0, method=method, rtol=rtol)

    def differences():
        for q in params:
            for sgn in (1, -1):
                gf.simulate(p.replace(**{q: p[q] * (1 + sgn * rtol ** (1 / 3))}), t_end, y0=y0,
                                  method=method, rtol=rtol)
        plain()

    t_s, t_p, t_d = _best(sens, repeat), _best(plain, repeat), _best(differences, repeat)
    r, q = sens(), plain()
    print(f"{name:7s} {method:7s} sensitivity {t_s * 1e3:8.1f} ms  plain {t_p * 1e3:8.1f} ms  "
          f"differences ({2 * len(params) + 1} runs) {t_d * 1e3:8.1f} ms  | sens/plain {t_s / t_p:5.2f}  "
          f"differences/sens {t_d / t_s:5.2f}  | steps {r.n_steps} against {q.n_steps} "
          f"({r.n_steps / q.n_steps:.2f}x)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--rtol", type=float, default=1e-10)
    ap.add_argument("--methods", default="radau5,rodas4", help="the ageing case's methods, comma-separated")
    a = ap.parse_args()
    m = gf.load_model("rate-state-ageing")
    p = m.values("lab", k=450.0)
    y0 = gf.simulate(p, 1.0, y0="steady", rtol=a.rtol).y[0]
    for method in a.methods.split(","):
        _case("ageing", m, p, 150.0, ("a", "b", "Dc", "k"), y0, method, a.rtol, a.repeat)
    m = gf.load_model("lzh")
    _case("lzh", m, m.values("dry"), 8.0, ("nu", "beta", "k"), np.zeros(3), "dp8", a.rtol, a.repeat)


if __name__ == "__main__":
    main()

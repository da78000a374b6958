"""Benchmark of the integrator: batch kernel rate and phase-diagram speed-up.

Run:  python benchmarks/bench_integrate.py [--n 20] [--t-end 10] [--repeat 3] [--sub 4x3]

1. ``simulate_batch`` on an n x n log grid of (V, k) for the ``dry_fit`` preset
   (V in [1e-5, 1e-1] m/s, k in [10, 1e4] N/m), t_end per point, default RK4
   step per point: point-steps per second, best of ``--repeat`` runs (after a
   warm-up call that compiles/loads the numba cache).  Wall time and process
   CPU time are both printed: on a shared machine the wall time depends on the
   other processes (``os.getloadavg`` is printed too).
2. The baseline: a Python loop of *plain* ``scipy.integrate.solve_ivp`` calls
   with a Python/numpy right-hand side, one call per phase, stick events as
   solve_ivp terminal events (sliding: v = 0 downwards; stuck: ``k s - F(z, 0) = 0``
   upwards), DOP853 at rtol = 1e-8 (the accuracy of the batch RK4 is better than
   that: periods agree with DOP853 at rtol 1e-9 to ~1e-8), followed by
   :func:`granfric.summarize` of the assembled trajectory.  Two right-hand
   sides: ``granfric.model.equations.numeric_rhs`` (the lambdified symbolic field) and a
   hand-written scalar one (faster, so the conservative baseline).  Timed on a
   ``--sub`` sub-lattice of the grid (default 4 x 3 = 12 points, spread over
   both axes) and extrapolated to the grid by the mean time per point; the
   ratio is measured in the same run.  The regimes the baseline finds are
   compared with the batch ones.
3. Single runs of the f2 (dry) and f8 (wet) parameters: summary and wall time.
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np
from scipy.integrate import solve_ivp

from granfric import SimResult, preset, simulate, simulate_batch, summarize
from granfric.model.equations import numeric_rhs


def _plain_rhs(p):
    """Hand-written sliding field, Eqs. (1)-(3) (Eq. 7 if A != 0), plain Python floats."""
    nu, eta, m, R, zm, beta, k, V, Fd, A = p.nu, p.eta, p.m, p.R, p.z_m, p.beta, p.k, p.V, p.F_d, p.A

    def f(t, y):
        s, v, z = y
        F = Fd - beta * (z - zm) / R - nu * v * (z - zm) / R
        return [V - v, (k * s - F) / m, -(z - A * k * s) / eta - v * (z - zm) / R]
    return f


def _lambdified_rhs(p):
    g = numeric_rhs(p, inertia=True)

    def f(t, y):
        return g(y)
    return f


def plain_solve_ivp_run(p, t_end, rhs_factory, rtol=1e-8):
    """Hybrid stick-slip run from rest with plain solve_ivp calls (one per phase)."""
    f_slide = rhs_factory(p)
    F0 = p.F_d + p.beta * p.z_m / p.R
    atol = rtol * np.array([F0 / p.k, p.V, p.z_m])

    def f_stuck(t, y):
        return [p.V, 0.0, -(y[2] - p.A * p.k * y[0]) / p.eta]

    def ev_stop(t, y):
        return y[1]
    ev_stop.terminal, ev_stop.direction = True, -1.0

    def ev_release(t, y):
        return p.k * y[0] - (p.F_d - p.beta * (y[2] - p.z_m) / p.R)
    ev_release.terminal, ev_release.direction = True, 1.0

    t, y, stuck = 0.0, np.zeros(3), True
    ts, ys, st, trans = [np.array([0.0])], [y[:, None]], [np.array([True])], []
    while t < t_end:
        if stuck:
            sol = solve_ivp(f_stuck, (t, t_end), y, method="DOP853", rtol=rtol, atol=atol,
                            events=ev_release)
        else:
            sol = solve_ivp(f_slide, (t, t_end), y, method="DOP853", rtol=rtol, atol=atol,
                            events=ev_stop)
        ts.append(sol.t[1:])
        ys.append(sol.y[:, 1:])
        st.append(np.full(sol.t.size - 1, stuck))
        t, y = float(sol.t[-1]), sol.y[:, -1].copy()
        if sol.status == 1:   # event
            if stuck:
                stuck = False
                trans.append((t, "slip"))
            else:
                g = ev_release(t, y)
                y[1] = 0.0
                if g < 0.0 or t - float(sol.t[0]) <= 1e-12 * t_end:
                    stuck = True
                    trans.append((t, "stick"))
            st[-1][-1] = stuck
        elif sol.status < 0:
            raise RuntimeError(sol.message)
    tt = np.concatenate(ts)
    Y = np.concatenate(ys, axis=1)
    return SimResult.from_states(tt, Y.T, p, stuck=np.concatenate(st), transitions=trans,
                                 stats={"method": "dop853", "rtol": rtol, "inertia": True})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20, help="grid points per axis")
    ap.add_argument("--t-end", type=float, default=10.0, help="duration per point (s)")
    ap.add_argument("--repeat", type=int, default=3, help="batch repetitions (best is reported)")
    ap.add_argument("--sub", default="4x3", help="baseline sub-lattice, points along k x V")
    ap.add_argument("--no-lambdified", action="store_true", help="skip the numeric_rhs baseline")
    a = ap.parse_args()

    p = preset("dry_fit")
    V = np.logspace(-5, -1, a.n)
    k = np.logspace(1, 4, a.n)
    VV, KK = np.meshgrid(V, k)      # rows: k, columns: V
    load0 = os.getloadavg()
    simulate_batch(p, 0.01, k=KK[:1, :2], V=VV[:1, :2])  # warm-up (numba cache)
    walls, cpus = [], []
    for _ in range(a.repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        b = simulate_batch(p, a.t_end, k=KK, V=VV)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    wall_b, cpu_b = min(walls), min(cpus)
    steps = int(b["n_steps"].sum())

    nk, nv = (int(q) for q in a.sub.lower().split("x"))
    ik = np.linspace(0, a.n - 1, nk + 2).round().astype(int)[1:-1] if nk < a.n else np.arange(a.n)
    iv = np.linspace(0, a.n - 1, nv + 2).round().astype(int)[1:-1] if nv < a.n else np.arange(a.n)
    pts = [(i, j) for i in ik for j in iv]
    baselines = [("hand-written scalar RHS", _plain_rhs)]
    if not a.no_lambdified:
        baselines.append(("granfric.model.equations.numeric_rhs", _lambdified_rhs))
    base_rows = []
    for name, fac in baselines:
        w = c = 0.0
        agree = 0
        for i, j in pts:
            q = p.replace(k=float(KK[i, j]), V=float(VV[i, j]))
            t0, c0 = time.perf_counter(), time.process_time()
            with np.errstate(over="ignore", invalid="ignore"):   # rejected trial stages may overflow
                sm = summarize(plain_solve_ivp_run(q, a.t_end, fac)).as_dict()
            w += time.perf_counter() - t0
            c += time.process_time() - c0
            agree += sm["regime"] == b["regime"][i, j]
        base_rows.append((name, w / len(pts) * KK.size, c / len(pts) * KK.size, agree))
    load1 = os.getloadavg()

    regimes = {r: int((b["regime"] == r).sum()) for r in np.unique(b["regime"])}
    rows = [
        ("cores (os.cpu_count)", f"{os.cpu_count()}; load average before/after "
                                 f"{load0[0]:.2f}/{load1[0]:.2f}"),
        ("grid", f"{a.n} x {a.n} (V 1e-5..1e-1 m/s, k 10..1e4 N/m), t_end {a.t_end:g} s, dry_fit"),
        ("regimes", ", ".join(f"{r}: {c}" for r, c in regimes.items())),
        ("batch point-steps", f"{steps:.4e}"),
        (f"batch wall time, best of {a.repeat} (s)", f"{wall_b:.3f}   (all: {', '.join(f'{x:.3f}' for x in walls)})"),
        ("batch rate, wall (point-steps/s)", f"{steps / wall_b:.3e}   (target >= 2e7)"),
        ("batch CPU time, best (s)", f"{cpu_b:.3f}  ->  {cpu_b / steps * 1e9:.1f} ns per point-step per core"),
    ]
    for name, w, c, agree in base_rows:
        rows += [
            (f"solve_ivp loop [{name}], extrapolated wall (s)",
             f"{w:.1f}   (timed on {len(pts)} points; regimes agree with the batch at {agree}/{len(pts)})"),
            ("  speed-up, wall", f"{w / wall_b:.0f}x"),
            ("  speed-up, CPU time", f"{c / cpu_b:.0f}x"),
        ]
    for name, pp, T in (("f2", preset("dry"), 12.0), ("f8", preset("wet"), 2000.0)):
        simulate(pp, T / 100)  # warm-up
        t0 = time.perf_counter()
        r = simulate(pp, T)
        w = time.perf_counter() - t0
        s = summarize(r).as_dict()
        rows.append((f"{name} simulate (auto -> {r.stats['method']}), t_end {T:g} s",
                     f"{w:.3f} s, regime {s['regime']}, period {s['period']:.6g} s, "
                     f"F {s['spring_force_min']:.4g}..{s['spring_force_max']:.4g} N, v_max {s['v_max']:.4g} m/s, "
                     f"stick fraction {s['stick_fraction']:.3f}"))
    w0 = max(len(r[0]) for r in rows)
    for name, val in rows:
        print(f"{name:<{w0}}  {val}")


if __name__ == "__main__":
    main()

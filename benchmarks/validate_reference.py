"""Every method against an independent reference on random points of the physical box.

Run:  python benchmarks/validate_reference.py [--n 12] [--seed 1] [--max-ref-steps 3e5]

Points: drawn with ``tests/_strategies.sample_physical`` (the box of the
tests, inertial, with a Hopf point), started alternately at rest and at the
fixed point with ``z0 = 0.9 z_c``; run for :func:`granfric.scenes.phase_plan.point_plan`'s
duration (40 slowest time scales, longer where the least damped mode needs
it), at least 8 loading times ``F_0/(k V)``.  Points whose reference would take more than ``--max-ref-steps``
explicit steps (stiff ones: the reference is explicit) are drawn again; how
many is printed.

Reference: ``tests/_hybrid_reference.reference_run`` (scipy DOP853 at rtol
1e-12 on the lambdified sympy field, stick, release and every extremum as
events, grazing minima tested, the stuck phase integrated); its regime is the
one rule (:func:`granfric.simulation.regime.decide`) applied to measurements
taken from the reference: rest in the late half, v ranges of the two halves
(extrema, boundaries, window ends), the fixed point's rate.

Per method of :data:`granfric.simulation.methods.METHODS`: the regime of
:func:`granfric.summarize` against the reference's, the period (relative
difference), and ``v_max``, ``spring_force_min``/``max``, ``z_min``/``max``
(difference in units of ``atol + rtol |x|`` with the method's own tolerances;
rk4: relative to the variable's scale ``F_0``, ``V``, ``z_m``) over the window,
its ends included.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _hybrid_reference import REF_RTOL, reference_run
from _strategies import sample_physical

from granfric import simulate, summarize
from granfric.scenes.phase_plan import point_plan
from granfric.simulation.batch import default_rk4_step
from granfric.simulation.methods import AUTO, METHODS
from granfric.simulation.regime import Window, decide, fixed_point_rate, noise_floor, velocity_noise
from granfric.simulation.state import fixed_point_state
from granfric.simulation.stiffness import DEFAULT_STEP_FACTOR

#: explicit steps the reference takes per unit of lambda_fast * t (DOP853's real stability bound ~ 6)
REF_STEPS_PER_STIFF_TIME = 1.0 / 6.0
#: runs last at least this many loading times F_0/(k V) (the spring reaching the static threshold from
#: rest), so that a slowly loaded point slips several times in its window
LOADING_TIMES = 8.0
#: fraction of the run discarded as transient (as summarize's default)
TRANSIENT = 0.5
#: initial states: at rest, or the fixed point with z0 = Z0_FRACTION z_c
Z0_FRACTION = 0.9
METRICS = ("v_max", "spring_force_min", "spring_force_max", "z_min", "z_max")
_VAR = {"v_max": 1, "spring_force_min": 0, "spring_force_max": 0, "z_min": 2, "z_max": 2}


def _points(rng, n: int, max_ref_steps: float):
    """``n`` (params, y0, t_end) whose explicit reference fits the step budget; and the count redrawn."""
    out, redrawn = [], 0
    while len(out) < n:
        p = sample_physical(rng)
        t_end = max(point_plan(p)[0], LOADING_TIMES * (p.F_d + p.beta * p.z_m / p.R) / (p.k * p.V))
        # the fastest rate of the RK4 rule, DEFAULT_STEP_FACTOR / its step (capped at t_end/1000: then below the budget)
        if DEFAULT_STEP_FACTOR / default_rk4_step(p, t_end) * t_end * REF_STEPS_PER_STIFF_TIME > max_ref_steps:
            redrawn += 1
            continue
        y0 = np.zeros(3) if len(out) % 2 == 0 else fixed_point_state(p)
        if len(out) % 2:
            y0[2] *= Z0_FRACTION
        out.append((p, y0, t_end))
    return out, redrawn


def _reference_summary(p, ref) -> dict:
    """Regime (the one rule on the reference's measurements), period and window extremes."""
    t_end = ref.t_end
    t_tr, t_mid = TRANSIENT * t_end, 0.5 * (1 + TRANSIENT) * t_end
    rest = any(t >= t_mid for t, _ in ref.transitions) or any(
        st and b > t_mid for a, b, _sol, st in ref.pieces)
    amps = [np.subtract(*ref.range_of(1, a, b)[::-1]) for a, b in ((t_tr, t_mid), (t_mid, t_end))]
    moved = any(t >= t_tr for t, _ in ref.transitions) or not any(st and a <= t_tr < b for a, b, _s, st in ref.pieces)
    win = Window(rest_late=rest, moved=moved, amp_early=float(amps[0]), amp_late=float(amps[1]), V=p.V,
                 floor=noise_floor("dop853", REF_RTOL), sigma=fixed_point_rate(p), half=0.5 * (t_end - t_tr),
                 v_noise=velocity_noise(p))
    verdict = decide(win)
    regime = verdict.regime
    slips = [t for t, k in ref.transitions if k == "slip" and t >= t_tr]
    ups = [t for t, var, kind, _v in ref.extrema if var == 0 and kind == "max" and t >= t_tr]
    ev = slips if regime == "stick-slip" else ups
    out = {"regime": regime, "reason": verdict.reason,
           "period": float(np.mean(np.diff(ev))) if len(ev) >= 2 else None}
    for key in METRICS:
        lo, hi = ref.range_of(_VAR[key], t_tr, t_end)
        val = hi if key.endswith("max") else lo
        out[key] = p.k * val if key.startswith("spring") else val
    return out


def _scaled(key: str, got: float, want: float, p, stats: dict) -> float:
    """Difference of one extreme value in units of the method's tolerance (rk4: of the variable's
    scale, ``F_0``, ``V`` or ``z_m``)."""
    var = _VAR[key]
    k = p.k if key.startswith("spring") else 1.0
    if "rtol" not in stats:
        scale = (p.F_d + p.beta * p.z_m / p.R, p.V, p.z_m)[var]
        return abs(got - want) / scale
    return abs(got - want) / (k * stats["atol"][var] + stats["rtol"] * abs(want))


def _compare(p, y0, t_end, ref_sum: dict) -> dict:
    """Per method: regime match, period difference, worst extreme difference."""
    rows = {}
    for name in METHODS:
        if name == AUTO:
            continue
        r = simulate(p, t_end, y0=y0, method=name, max_steps=10**8)
        s = summarize(r, transient=TRANSIENT).as_dict()
        dp = (abs(s["period"] - ref_sum["period"]) / ref_sum["period"]
              if s["period"] and ref_sum["period"] else None)
        worst = max(_scaled(k, s[k], ref_sum[k], p, r.stats) for k in METRICS)
        rows[name] = (s["regime"], dp, worst)
    return rows


def main(argv=None) -> None:
    """Draw the points, run the reference and every method, print the agreement."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=12)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--max-ref-steps", type=float, default=3e5)
    args = ap.parse_args(argv)
    pts, redrawn = _points(np.random.default_rng(args.seed), args.n, args.max_ref_steps)
    print(f"{args.n} points (seed {args.seed}; {redrawn} stiff points redrawn)")
    agree: dict[str, list] = {}
    for i, (p, y0, t_end) in enumerate(pts):
        t0 = time.perf_counter()
        ref_sum = _reference_summary(p, reference_run(p, t_end, y0))
        rows = _compare(p, y0, t_end, ref_sum)
        print(f"[{i}] V={p.V:.3g} k={p.k:.3g} m={p.m:.3g} t_end={t_end:.4g} s  ref: {ref_sum['regime']}, "
              f"period {ref_sum['period']}  ({time.perf_counter() - t0:.1f} s)\n      ({ref_sum['reason']})")
        for name, (reg, dp, worst) in rows.items():
            agree.setdefault(name, []).append((reg == ref_sum["regime"], dp, worst))
            print(f"      {name:7s} {reg:12s} period diff {dp if dp is None else f'{dp:.2e}'}  "
                  f"worst extreme {worst:.3g}")
    for name, res in agree.items():
        dps = [d for _ok, d, _w in res if d is not None]
        print(f"{name:7s} regimes {sum(ok for ok, _d, _w in res)}/{len(res)}, max period diff "
              f"{max(dps) if dps else float('nan'):.2e}, worst extreme {max(w for _o, _d, w in res):.3g}")


if __name__ == "__main__":
    main()

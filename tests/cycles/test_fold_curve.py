r"""The curve of folds of cycles of a model file in two parameters (:func:`granfric.cycles.fold_curve.fold_curve`)
against independent routes, on the ageing law near its Bautin point ``V_B`` (``lab`` values):

- points of the curve against one-parameter branches (:func:`continue_cycles` in V at the point's k): each is a
  fold of the branch through it;
- the curve's distance from the Hopf curve ``k*(V)`` (:func:`hopf_curve`) against the quintic normal form:
  ``k_F - k* = alpha_F / alpha_k`` with ``alpha_F = omega l1^2 / (4 l2)`` (test_orbit_branch's form, in k at fixed
  V): ``~ (V_B - V)^2``, slope 2 in log-log;
- the end: the Bautin point extrapolated to zero amplitude against ``V_B`` of :func:`model_bautin_points`.
"""
import numpy as np
import pytest
from _normal_form import normal_form_fold_offset

from granfric.analysis.hopf import hopf_curve
from granfric.cycles.continuation import SETTINGS, continue_cycles
from granfric.cycles.cycle import NEWTON_XTOL
from granfric.cycles.fold_curve import fold_curve
from granfric.model.catalog import load_model
from granfric.model.errors import GranfricError

#: the ageing law's lab Bautin point (model_bautin_points; l1 > 0 below it)
V_B = 1.1750369673e-3
#: relative distance below V_B of the start's Hopf point
D_START = 0.04


@pytest.fixture(scope="module")
def curve():
    model = load_model("rate-state-ageing")
    p = model.values("lab")
    V_H = V_B * (1 - D_START)
    k = float(hopf_curve(p, [V_H], certify="none").k_star[0])
    q = p.replace(k=k, V=V_H)
    br = continue_cycles(q, "V", V_H * (1 - 2e-3), V_H * (1 + 1e-3), stop_at="fold", progress=False)
    fb = fold_curve(q, params=("V", "k"), start=br, lo=0.9 * V_H, hi=1.05 * V_B, ds_max=0.05)
    print(f"\n  fold curve: {len(fb.points)} points, end {fb.end}, {fb.stats['wall_time']:.1f} s, "
          f"{fb.stats['sensitivity_runs']} sensitivity runs")
    return model, p, fb


def test_curve_is_folds_with_a_unit_multiplier(curve):
    _model, _p, fb = curve
    assert fb.end == "bautin" and len(fb.points) > 8
    for pt in fb.points:
        assert abs(pt.multipliers[np.argmin(np.abs(pt.multipliers - 1))] - 1) < 1e-8


def test_points_are_folds_of_one_parameter_branches(curve):
    _model, p, fb = curve
    V = np.array([pt.p1 for pt in fb.points])
    k = np.array([pt.p2 for pt in fb.points])
    slope = np.max(np.abs(np.diff(V) / V[1:] / (np.diff(k) / k[1:])))    # |dV/dk| in the scaled unknowns
    # each curve point is within the corrector's tolerance (NEWTON_XTOL, scaled) of the curve; at the point's
    # k the curve's V then moves by (1 + |dV/dk|) of it; the branch's fold is located far finer (1e-12)
    tol = 10 * NEWTON_XTOL * (1 + slope)
    for i in (len(fb.points) // 3, 2 * len(fb.points) // 3):
        pt = fb.points[i]
        q = p.replace(k=pt.p2, V=pt.p1)
        br = continue_cycles(q, "V", pt.p1 * (1 - 2e-3), pt.p1 * (1 + 2e-3), stop_at="fold", progress=False)
        (fold,) = br.special("fold")
        print(f"\n  k = {pt.p2:.10g}: curve V = {pt.p1:.13g}, branch fold V = {fold.value:.13g}, "
              f"rel {fold.value / pt.p1 - 1:.2g} (tol {tol:.2g}); period {pt.period:.12g} / {fold.period:.12g}")
        assert fold.value == pytest.approx(pt.p1, rel=tol)
        # the period is linear in the arclength through a fold: the branch's fold, located to 1e-6 of it
        # (SETTINGS.locate_tol), has its period within ~1e-6 of the period scale
        assert fold.period == pytest.approx(pt.period, rel=10 * SETTINGS.locate_tol)


def test_distance_from_the_hopf_curve_shrinks_like_the_square(curve):
    model, p, fb = curve
    V = np.array([pt.p1 for pt in fb.points])
    k = np.array([pt.p2 for pt in fb.points])
    k_star = hopf_curve(p, V, certify="none").k_star
    d = 1 - V / V_B
    dk = k - k_star
    assert np.all(dk > 0) and np.all(d > 0)         # beside the Hopf curve, below the Bautin point
    sel = d < 0.03
    slope = np.polyfit(np.log(d[sel]), np.log(dk[sel]), 1)[0]
    X = np.column_stack([np.ones(sel.sum()), np.log(d[sel]), d[sel]])
    coef = np.linalg.lstsq(X, np.log(dk[sel]), rcond=None)[0]
    print(f"\n  d {d[sel][[0, -1]]}, k_F - k* {dk[sel][[0, -1]]} N/m; slope {slope:.5f}, with the O(d) term "
          f"{coef[1]:.5f}")
    assert slope == pytest.approx(2.0, abs=0.05)
    assert coef[1] == pytest.approx(2.0, abs=0.02)
    idx = np.flatnonzero(sel)[[0, len(np.flatnonzero(sel)) // 2, -1]]
    ratio = np.array([dk[i] / normal_form_fold_offset(model, p.replace(V=V[i], k=float(k_star[i])), "k")[0]
                      for i in idx])
    print(f"  (k_F - k*) / normal form at d = {d[idx]}: {ratio}")
    assert np.all(np.abs(ratio - 1) < 3 * d[idx])   # the normal form's O(d) truncation


def test_curve_ends_at_the_bautin_point(curve):
    _model, _p, fb = curve
    (b,) = fb.special("bautin")
    print(f"\n  Bautin point extrapolated: V = {b.p1:.12g} m/s (V_B {V_B:.11g}, rel {b.p1 / V_B - 1:.2g}), "
          f"k = {b.p2:.10g} N/m")
    # quadratic in a^2 over 0.1 .. 0.3 V: the next term, a^6 ~ 1e-3 of a^2 there, against d ~ 3e-3
    assert b.p1 == pytest.approx(V_B, rel=1e-5)


def test_refusals(curve):
    _model, p, fb = curve
    with pytest.raises(GranfricError, match="params"):
        fold_curve(p, params=("V", "V"), start=(fb.points[0].y0, fb.points[0].period), lo=1e-3, hi=2e-3)
    with pytest.raises(GranfricError, match="direction"):
        fold_curve(p, start=(fb.points[0].y0, fb.points[0].period), lo=1e-3, hi=2e-3, direction=0)

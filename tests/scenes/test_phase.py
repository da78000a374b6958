"""Simulated phase diagrams against the analytic k*(V).

Where is the Hopf bifurcation supercritical?  The first Lyapunov coefficient
along the inertial Hopf curve (granfric.analysis.hopf) is negative on the dry
curve for V > 3.04e-3 m/s (the inertial branch, where k*(V) grows again with V)
and positive below; on the wet curve it is negative below 1.8e-6 m/s and above
4.08e-3 m/s (validated there by direct integration in tests/test_hopf_model.py).
The quasi-static system is a nonlinear centre at k* (l1 = 0 to all orders).
The first tests below use the dry inertial branch: a small and a large
perturbation end in the same regime at every grid point (no
perturbation-dependent zone), the unstable side carries small oscillations
without sticking, the supercritical picture; and there the simulated boundary
coincides with Eq. (9).
"""
from __future__ import annotations

import json

import numpy as np
import pytest

from granfric.analysis.numeric import k_star, k_star_quasistatic
from granfric.model.params import ParameterError, preset
from granfric.scenes.phase import combine_regimes, phase_diagram
from granfric.simulation.summary import summarize


@pytest.fixture(scope="module")
def inertial_branch():
    """Dry preset on the supercritical (inertial) branch, two perturbation sizes."""
    p = preset("dry")
    V = np.logspace(-2, -1, 3)                     # 10 ... 100 mm/s
    k = np.logspace(2, 4, 9)                       # 100 N/m ... 10 kN/m
    # 300 slowest time scales (bounded by 10x that where the growth is slow): with the default 40 the
    # large start at V = 31.6 mm/s, k = 0.705 k* is still growing onto its cycle (it settles after
    # ~150 s, 1.253 V peak to peak, by a 1500 s run); the small one there needs ~500 s more
    return p, phase_diagram(p, V=V, k=k, dz=(-0.002e-6, -0.4e-6), periods=300.0, progress=False)


@pytest.mark.slow  # a phase diagram on a fine grid
def test_boundary_matches_k_star_where_supercritical(inertial_branch):
    p, pd = inertial_branch
    ks = k_star(p, V=pd.V)                         # Eq. (9), the lead's lambdified derivation
    ratio = pd.k[:, None] / ks[None, :]
    assert np.all(np.abs(np.log(ratio)) > 0.15)   # no grid point sits on the line itself
    unstable = ratio < 1.0
    assert unstable.any() and (~unstable).any()
    for d in range(len(pd.dz)):
        simulated_unstable = pd.regime[d] != "steady"
        np.testing.assert_array_equal(simulated_unstable, unstable)


@pytest.mark.slow  # shares the fine phase diagram of the test above
def test_supercritical_zone_does_not_depend_on_the_perturbation(inertial_branch):
    _p, pd = inertial_branch
    assert not (pd.combined == "bistable").any()
    assert not (pd.combined == "failed").any()
    # just below k*, the cycle is a small oscillation without sticking: no start sticks or settles, and
    # every start that reaches its attractor within the run is oscillating (the others still grow)
    p = pd.params
    ks = k_star(p, V=pd.V)
    near = (pd.k[:, None] / ks[None, :] > 0.6) & (pd.k[:, None] < ks[None, :])
    assert near.any()
    starts = pd.regime[:, near]
    assert set(starts.ravel()) <= {"oscillating", "undecided"}
    assert (starts == "oscillating").any(axis=0).all()          # at each point, at least one start
    grows = pd.reason[:, near][starts == "undecided"]
    assert all("still grows" in r for r in grows)


def test_wet_quasistatic_small_perturbation_boundary_is_k_star_qs():
    # quasi-static 2-D system (m = 0; a nonlinear centre at k*, so no criticality): with the
    # small perturbation the simulated boundary is the linear-stability line Eq. (10)
    p = preset("wet")
    V = np.logspace(-8, -5, 4)
    k = np.logspace(0, 3, 7)
    pd = phase_diagram(p, V=V, k=k, inertia=False, progress=False)
    assert pd.inertia is False
    ks = k_star_quasistatic(p, V=V)
    ratio = pd.k[:, None] / ks[None, :]
    ok = np.abs(np.log(ratio)) > 0.15
    assert ok.sum() >= 0.8 * ratio.size
    np.testing.assert_array_equal((pd.regime[0] == "stick-slip")[ok], (ratio < 1)[ok])


def test_loop_over_simulate_agrees_with_the_batch_kernel():
    # two points on either side of k*(V = 100 um/s) = 804.5 N/m, by the batch RK4 kernel and by
    # an independent integrator (scipy DOP853 through simulate) with the same classification rule
    p = preset("dry")
    V, k = [1e-4], [300.0, 3000.0]
    a = phase_diagram(p, V=V, k=k, progress=False)
    b = phase_diagram(p, V=V, k=k, method="dop853", progress=False)
    assert b.method == "dop853"
    np.testing.assert_array_equal(a.regime, b.regime)
    assert list(a.regime[0, :, 0]) == ["stick-slip", "steady"]


def test_combined_regime_rule():
    assert combine_regimes(["steady", "steady"]) == "steady"
    assert combine_regimes(["steady", "stick-slip"]) == "bistable"
    assert combine_regimes(["oscillating", "steady"]) == "bistable"
    assert combine_regimes(["undecided", "stick-slip"]) == "undecided"   # attractors not comparable
    assert combine_regimes(["failed", "steady"]) == "failed"
    assert combine_regimes(["oscillating"]) == "oscillating"


def test_summarize_names_the_attractor_on_either_side_of_k_star():
    from granfric.simulation.integrate import fixed_point_state, simulate
    p = preset("dry", k=300.0, V=1e-4)
    r = simulate(p, 20.0, y0=fixed_point_state(p, -0.002e-6))
    assert summarize(r).regime == "stick-slip"
    q = preset("dry", k=3000.0, V=1e-4)
    r = simulate(q, 5.0, y0=fixed_point_state(q, -0.002e-6))
    assert summarize(r).regime == "steady"


def test_json_plot_and_progress(tmp_path, capsys):
    p = preset("wet")
    pd = phase_diagram(p, v_range=(1e-7, 1e-5, 2), k_range=(10.0, 500.0, 2), inertia=False,
                       progress=None)                      # stderr is not a terminal: no bar
    assert capsys.readouterr().err == ""
    d = pd.to_json()
    text = json.dumps(d, allow_nan=False)
    for key in ("V", "k", "dz", "regime", "combined", "k_star", "k_star_quasistatic", "t_end",
                "n_points", "wall_time", "method"):
        assert key in d
    assert d["n_points"] == 4 and len(d["regime"]) == 1 and len(d["regime"][0]) == 2
    assert "NaN" not in text
    ax = pd.plot(title="wet")
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("Eq. (9)" in s for s in labels) and any("Eq. (10)" in s for s in labels)
    ax.figure.savefig(tmp_path / "pd.png")
    assert (tmp_path / "pd.png").stat().st_size > 1000
    phase_diagram(p, V=[1e-6], k=[50.0], inertia=False, progress=True)
    assert "phase" in capsys.readouterr().err              # the tqdm bar, when asked for


def test_bad_arguments():
    p = preset("dry")
    with pytest.raises(ParameterError, match="v_range"):
        phase_diagram(p, k=[1.0])
    with pytest.raises(ParameterError, match=r"V range needs 0 < min < max"):
        phase_diagram(p, v_range=(1e-3, 1e-4, 3), k=[100.0])
    with pytest.raises(ParameterError, match=r"n >= 2"):
        phase_diagram(p, v_range=(1e-4, 1e-3, 1), k=[100.0])
    with pytest.raises(ParameterError, match=r"one or two"):
        phase_diagram(p, V=[1e-4], k=[100.0], dz=(1e-9, 2e-9, 3e-9))
    with pytest.raises(ParameterError, match=r"every k must be finite and > 0"):
        phase_diagram(p, V=[1e-4], k=[-1.0])
    with pytest.raises(ParameterError, match=r"unknown method 'euler'"):
        phase_diagram(p, V=[1e-4], k=[100.0], method="euler")
    with pytest.raises(ParameterError, match=r"RK4 steps .* quasi-static model"):
        phase_diagram(preset("wet"), v_range=(1e-8, 1e-6, 3), k_range=(1.0, 100.0, 3))


def test_a_perturbation_decaying_onto_a_limit_cycle_is_not_steady_nor_bistable():
    # V = 5 mm/s, k = 0.97 k*: the fixed point is unstable (k < k*, Eq. 9); the small start grows and
    # the large one decays, both onto the same stable cycle (spring-force peak-to-peak 4.6377e-3 N at
    # 290-300 s from both, by an independent DOP853 reference at rtol 1e-12)
    p = preset("dry").replace(V=5e-3)
    ks = float(k_star(p))
    pd = phase_diagram(p, V=[5e-3], k=[0.97 * ks], dz=(-0.002e-6, -0.4e-6), t_end=300.0, progress=False)
    assert list(pd.regime.ravel()) == ["oscillating", "oscillating"], pd.reason.ravel()
    assert pd.combined.ravel()[0] == "oscillating"
    np.testing.assert_allclose(2 * pd.amplitude.ravel(), 4.6377e-3, rtol=1e-3)
    # with the duration of the default plan the small start is still growing: undecided, not steady
    short = phase_diagram(p, V=[5e-3], k=[0.97 * ks], dz=(-0.002e-6, -0.4e-6), progress=False)
    assert "steady" not in short.regime and short.combined.ravel()[0] in ("oscillating", "undecided")
    assert "bistable" not in short.combined


@pytest.mark.parametrize("name", ["dry", "wet", "dry_fit"])
def test_the_generic_linear_analysis_is_eq_9_and_eq_10(name):
    """The diagram's k*(V) comes from the linear analysis of the model file at steady sliding
    (granfric.analysis.hopf.critical_stiffness); for the paper's model it is Eq. (9) with inertia and
    Eq. (10) without, wherever they exist."""
    from granfric.scenes.phase import analytic_boundary
    p = preset(name)
    V = np.logspace(-8, -1, 15)
    kb = analytic_boundary(p, V)
    eq9, eq10 = np.asarray(k_star(p, V=V), float), np.asarray(k_star_quasistatic(p, V=V), float)
    np.testing.assert_array_equal(np.isfinite(kb["k_star"]), np.isfinite(eq9))
    np.testing.assert_allclose(kb["k_star"][np.isfinite(eq9)], eq9[np.isfinite(eq9)], rtol=1e-10)
    np.testing.assert_allclose(kb["k_star_quasistatic"], eq10, rtol=1e-10)

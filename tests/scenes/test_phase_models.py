"""The simulated phase diagram of a model file against the Rice-Ruina critical stiffness, and its CLI."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from granfric.cli import main
from granfric.model.catalog import load_model
from granfric.scenes.phase import CANNOT_STICK, UNSTABLE_SIDE, disagreement, phase_diagram

#: points closer than this to k* (relative) may take longer than a run to decide
BAND = 0.1


def rice_ruina_k_star(p, V: float) -> float:
    """``sigma (b - a)/Dc [1 + m V^2/(sigma a Dc)]`` (Rice and Ruina 1983), N/m."""
    return p["sigma"] * (p["b"] - p["a"]) / p["Dc"] * (1.0 + p["m"] * V**2 / (p["sigma"] * p["a"] * p["Dc"]))


@pytest.fixture(scope="module")
def ageing():
    model = load_model("rate-state-ageing")
    p = model.values("lab")
    return model, p, phase_diagram(p, [1e-7, 1e-6, 1e-5], [250.0, 350.0, 700.0, 1000.0], method="auto",
                                   progress=False)


def test_analytic_k_star_is_rice_ruina(ageing):
    _model, p, pd = ageing
    expected = [rice_ruina_k_star(p, V) for V in pd.V]
    np.testing.assert_allclose(pd.k_star, expected, rtol=1e-10)


def test_regimes_agree_with_k_star_away_from_the_boundary(ageing):
    """Every point on its side of k* (none undecided: at k = 1000 N/m, V = 1e-7 m/s, twice k*, the late-half v
    range is 5.0e-20 m/s; the cubics of a 6300 s radau5 step once put two located extrema 5.1e-12 m/s above V,
    see :func:`granfric.simulation.engine.hybrid._hermite_extremum`)."""
    _model, p, pd = ageing
    regime, reason = pd.combined, pd.reason[0]
    checked = 0
    for i, k in enumerate(pd.k):
        for j, V in enumerate(pd.V):
            ks = rice_ruina_k_star(p, V)
            if abs(k / ks - 1.0) <= BAND:
                continue
            checked += 1
            if k > ks:
                assert regime[i, j] == "steady", (k, V, reason[i, j])
            else:
                assert regime[i, j] in UNSTABLE_SIDE, (k, V, reason[i, j])
    assert checked == regime.size
    wrong, fraction, worst = pd.sides()
    assert fraction == 0.0 and worst == 0.0 and not wrong.any()
    assert pd.n_undecided == 0


def test_disagreement_counts_sides_and_leaves_undecided_out():
    k = np.array([100.0, 1000.0])
    k_star = np.array([500.0, 500.0, np.nan])
    regime = np.array([[CANNOT_STICK, "steady", "steady"],          # k < k*: unstable side
                       ["oscillating", "undecided", "oscillating"]])  # k > k*: stable side
    wrong, fraction, worst = disagreement(regime, k, k_star)
    assert wrong.tolist() == [[False, True, False], [True, False, False]]
    assert fraction == pytest.approx(2 / 6)
    assert worst == pytest.approx(1.0)             # max(|100/500 - 1|, |1000/500 - 1|); no k* in column 3


def _run(capsys, *argv):
    rc = main(list(argv))
    out = capsys.readouterr()
    return rc, out.out, out.err


GRID = ("--v-min", "1e-6", "--v-max", "1e-5", "--k-min", "250", "--k-max", "1000", "--n", "2", "--no-progress")


def test_cli_json_contract(capsys, tmp_path):
    plot = tmp_path / "phase.png"
    rc, out, err = _run(capsys, "phase", "lab", "--model", "rate-state-ageing", *GRID, "--json",
                        "--plot", str(plot))
    assert rc == 0, err
    d = json.loads(out, parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))
    assert {"model", "preset", "params", "V", "k", "regime", "reason", "t_end", "sigma", "k_star",
            "disagreement", "method", "rtol", "n_steps", "wall_time"} <= set(d)
    assert (d["model"], d["preset"]) == ("rate-state-ageing", "lab") and d["method"].startswith("radau5")
    assert d["V"] == pytest.approx([1e-6, 1e-5]) and d["k"] == pytest.approx([250.0, 1000.0])
    p = load_model("rate-state-ageing").values("lab")
    assert d["k_star"] == pytest.approx([rice_ruina_k_star(p, V) for V in d["V"]], rel=1e-10)
    assert d["combined"][1] == ["steady", "steady"] and d["regime"][0][1] == ["steady", "steady"]
    assert all(r in UNSTABLE_SIDE for r in d["combined"][0])
    assert d["disagreement"] == {"fraction": 0.0, "worst_distance": 0.0, "wrong_side": [[False, False]] * 2,
                                 "n_undecided": 0}
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("argv, names", [
    (("phase", "lab", "--model", "no-such-model", *GRID), "no-such-model"),
    (("phase", "nope", "--model", "rate-state-ageing", *GRID), "nope"),
    (("phase", "lab", "--model", "rate-state-ageing", "--method", "rk4", *GRID), "--method rk4"),
    (("phase", "lab", "--model", "rate-state-ageing", "--t-end", "10", "--periods", "8", *GRID), "--periods"),
    (("phase", "lab", "--model", "rate-state-ageing", "--set", "z_m=1", *GRID), "z_m"),
    (("phase", "lab", "--model", "rate-state-ageing", "--dz=nan", *GRID), "dz"),
    (("phase", "lab", "--model", "rate-state-ageing", *GRID, "--v-min", "-1"), "--v-min"),
])
def test_cli_bad_input_is_one_line(capsys, argv, names):
    rc, out, err = _run(capsys, *argv)
    assert rc == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("granfric: error:") and names in err


def test_cli_model_needs_a_preset(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["phase", "--model", "rate-state-ageing", *GRID])
    assert exc.value.code == 2
    assert "PRESET" in capsys.readouterr().err


# ---------------------------------------------------------------------------- scenes of a model file
SCENE = """
[scene]
name = "ageing-lab"
description = "rate-and-state ageing law from steady sliding"

[params]
model = "rate-state-ageing"
preset = "lab"
k = {k}

[run]
t_end = {t_end}
"""


def _scene(tmp_path, k: float, t_end: float, extra: str = "") -> str:
    path = tmp_path / "ageing.toml"
    path.write_text(SCENE.format(k=k, t_end=t_end) + extra, encoding="utf-8")
    return str(path)


@pytest.mark.parametrize("k, t_end", [(300.0, 2000.0), (1000.0, 500.0)])
def test_model_scene_regime_is_on_the_side_of_k_star(tmp_path, k, t_end):
    from granfric.scenes.run import run_scene
    from granfric.scenes.schema import Scene

    res = run_scene(_scene(tmp_path, k, t_end))
    assert isinstance(res.scene, Scene) and res.scene.params.model.name == "rate-state-ageing"
    assert res.scene.initial.state == "steady"          # the default of a law that cannot stick
    p = res.scene.params
    assert (p["k"], res.method, res.runs[0].result.t[-1]) == (k, "radau5", t_end)
    if k < rice_ruina_k_star(p, p["V"]):
        assert res.summary.regime in UNSTABLE_SIDE, res.summary.reason
    else:
        assert res.summary.regime == "steady", res.summary.reason


def test_model_scene_json_and_overrides(tmp_path, capsys):
    rc, out, err = _run(capsys, "simulate", _scene(tmp_path, 300.0, 2000.0), "--set", "params.k=1000",
                        "--set", "run.t_end=500", "--json")
    assert rc == 0, err
    d = json.loads(out)
    assert d["scene"] == "ageing-lab" and d["params"]["k"] == 1000.0 and d["method"] == "radau5"
    assert d["summary"]["regime"] == "steady" and d["summary"]["transient"] == 250.0
    assert d["stats"]["rtol"] == 1e-8 and d["stats"]["n_steps"] > 0


@pytest.mark.parametrize("extra, names", [
    ("inertia_note = 'measure'\n", "[run] inertia_note"),
    ("method = 'rk5'\n", "[run] method"),
    ("[initial]\nstate = 'rest'\n", "[initial] state"),
    ("[initial]\nstate = 'explicit'\ns = 0.0\nz = 1e-6\n", "'z' in [initial]"),
    ("[initial]\nstate = 'explicit'\ns = 0.0\n", "needs 'theta'"),
    ("[effects]\nstress_coupling = false\n", "[effects] stress_coupling"),
    ("[output]\nplot = 'force_velocity'\n", "[output] plot"),
    ("[output]\nplot = 'amplitude'\n", "[output] plot"),
    ("[output]\nseries = ['z']\n", "[output] series"),
    ("[sweep]\nparam = 'nu'\nvalues = [1.0]\n", "[sweep] param"),
])
def test_model_scene_paper_only_keys_are_one_line_errors(tmp_path, capsys, extra, names):
    """What needs the paper's model (its state z, its closed forms, its time scales, its A) is refused for the
    ageing law with one line naming the key."""
    rc, out, err = _run(capsys, "simulate", _scene(tmp_path, 300.0, 10.0, extra))
    assert rc == 2 and out == ""
    assert err.count("\n") == 1 and names in err


def test_model_scene_needs_t_end_and_a_known_model(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text("[params]\nmodel = 'rate-state-ageing'\npreset = 'lab'\n", encoding="utf-8")
    rc, _out, err = _run(capsys, "simulate", str(path))
    assert rc == 2 and err.count("\n") == 1 and "t_end" in err
    path.write_text("[params]\nmodel = 'no-such-model'\n[run]\nt_end = 1.0\n", encoding="utf-8")
    rc, _out, err = _run(capsys, "simulate", str(path))
    assert rc == 2 and err.count("\n") == 1 and "no-such-model" in err


def test_model_scene_velocity_steps_end_in_steady_sliding_at_the_last_velocity(tmp_path):
    """``[drive] steps`` of a model scene: 1 -> 10 um/s at t = 100 s, k = 1000 N/m > k*; 300 s after the step
    the spring carries the steady friction of the ageing law at 10 um/s, sigma (mu0 + (a - b) ln(V2/V0))."""
    from granfric.scenes.run import run_scene

    extra = "[drive]\nsteps = [[0, 1e-6], [100, 1e-5]]\n"
    res = run_scene(_scene(tmp_path, 1000.0, 400.0, extra))
    p, run = res.scene.params, res.runs[0].result
    assert p["V"] == 1e-6 and res.scene.drive.segments == ((0.0, 1e-6), (100.0, 1e-5))
    steady = p["sigma"] * (p["mu0"] + (p["a"] - p["b"]) * math.log(1e-5 / p["V0"]))
    assert p["k"] * run.column("s")[-1] == pytest.approx(steady, rel=1e-7)
    assert run.column("v")[-1] == pytest.approx(1e-5, rel=1e-6)


def test_model_scene_hold_stops_the_drive(tmp_path):
    """``[drive] hold_from``: the drive stops at 100 s; the law cannot stick, so the slider creeps on and the
    spring force falls monotonically from then on."""
    from granfric.scenes.run import run_scene

    res = run_scene(_scene(tmp_path, 1000.0, 300.0, "[drive]\nhold_from = 100.0\n"))
    run = res.runs[0].result
    after = run.t > 100.0
    assert res.scene.drive.hold_from == 100.0 and after.sum() > 10
    assert np.all(np.diff(run.column("s")[after]) < 0) and np.all(run.column("v")[after] > 0)


def test_model_scene_analytic_values_are_rice_ruina(tmp_path):
    """``[output] analytic`` of a model file's scene, no integration: k* with inertia and without (Ruina's
    sigma (b - a)/Dc) from the closed forms."""
    from granfric.scenes.run import run_scene

    extra = "[output]\nanalytic = ['k_star', 'k_star_quasistatic', 'F_c']\n"
    res = run_scene(_scene(tmp_path, 1000.0, 10.0, extra))
    p = res.params
    assert not res.integrated
    assert res.analytic["k_star"] == pytest.approx(rice_ruina_k_star(p, p["V"]), rel=1e-10)
    assert res.analytic["k_star_quasistatic"] == pytest.approx(p["sigma"] * (p["b"] - p["a"]) / p["Dc"], rel=1e-10)
    # steady friction sigma (mu0 + (a - b) ln(V/V0)), V = V0 here
    assert res.analytic["F_c"] == pytest.approx(p["sigma"] * p["mu0"], rel=1e-12)


def test_model_scene_quasistatic_from_a_perturbed_fixed_point_relaxes_to_the_steady_friction(tmp_path):
    """``[effects] inertia = false`` integrates m = 0 for a model file; ``[initial] state = "fixed_point"`` with
    ``dz`` shifts theta from theta_c = Dc/V = 10 s; k = 1000 N/m > k*_qs = 500 N/m: the run relaxes to the steady
    friction sigma mu0 (V = V0), and the series it keeps are the model's columns."""
    from granfric.scenes.run import run_scene

    extra = ("[initial]\nstate = 'fixed_point'\ndz = [2.0]\n[effects]\ninertia = false\n"
             "[output]\nseries = ['t', 'v', 'theta']\n")
    res = run_scene(_scene(tmp_path, 1000.0, 1000.0, extra))
    run, p = res.runs[0].result, res.params
    assert p["m"] == 0.0 and res.scene.params["m"] == 0.01 and run.stats["inertia"] is False
    assert run.column("theta")[0] == pytest.approx(p["Dc"] / p["V"] + 2.0, rel=1e-12)
    assert res.summary.regime == "steady", res.summary.reason
    # measured: 9.1e-13 relative after 1000 s (1.8e-6 after 300 s: the decay is not over)
    assert p["k"] * run.s[-1] == pytest.approx(p["sigma"] * p["mu0"], rel=1e-8)


def test_model_scene_sweep_names_each_side_of_k_star(tmp_path, capsys):
    """``[sweep]`` over k of a model file's scene (radau5, so not the batch kernel): k = 300 and 1000 N/m either
    side of k* = 500 N/m; the CSV of the series has the model's state column, and the plot draws it."""
    extra = "method = 'radau5'\n[sweep]\nparam = 'k'\nvalues = [300.0, 1000.0]\n[output]\nseries = ['t', 'theta']\n"
    path = _scene(tmp_path, 1000.0, 2000.0, extra)
    csv_path, png = tmp_path / "out.csv", tmp_path / "out.png"
    rc, out, err = _run(capsys, "simulate", path, "--json", "--csv", str(csv_path), "--plot", str(png))
    assert rc == 0, err
    d = json.loads(out)
    assert d["sweep_param"] == "k" and [r["sweep_value"] for r in d["runs"]] == [300.0, 1000.0]
    assert d["runs"][0]["summary"]["regime"] in UNSTABLE_SIDE and d["runs"][1]["summary"]["regime"] == "steady"
    assert csv_path.read_text(encoding="utf-8").splitlines()[0] == "run,t [s],theta [?]"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"      # the time series of theta, one line per k


def test_stress_coupling_off_in_a_model_file_sets_A_to_zero(tmp_path):
    """``[effects] stress_coupling = false`` for the model file lzh-coupled (it has A): the values integrated have
    A = 0, and the steady friction is Eq. (11) without the coupling, F_d + z_m (beta + nu V)/(R + eta V)."""
    from granfric.scenes.run import run_scene

    path = tmp_path / "coupled.toml"
    path.write_text("[params]\nmodel = 'lzh-coupled'\npreset = 'relax'\n[effects]\nstress_coupling = false\n"
                    "[output]\nanalytic = ['F_c']\n", encoding="utf-8")
    res = run_scene(str(path))
    p = res.params
    assert res.scene.params["A"] > 0 and p["A"] == 0.0 and res.scene.initial.state == "rest"
    Fc = p["F_d"] + p["z_m"] * (p["beta"] + p["nu"] * p["V"]) / (p["R"] + p["eta"] * p["V"])
    assert res.analytic["F_c"] == pytest.approx(Fc, rel=1e-12)


def test_the_loop_over_simulate_agrees_with_the_batch_for_a_model_file():
    """rate-state-ageing at V = 10 um/s on either side of k* = 500.005 N/m: the scipy Radau loop over
    ``simulate`` (classified by ``summarize``) names the points as the engine batch (radau5) does."""
    p = load_model("rate-state-ageing").values("lab")
    a = phase_diagram(p, [1e-5], [300.0, 2500.0], method="radau5", progress=False)
    b = phase_diagram(p, [1e-5], [300.0, 2500.0], method="radau", progress=False)
    assert b.method == "radau"
    np.testing.assert_array_equal(a.regime, b.regime)
    assert list(a.regime[0, :, 0]) == ["oscillating", "steady"]

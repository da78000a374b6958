"""Scans of model files: the slip law against the Rice-Ruina critical stiffness, the phase diagram as the scan's
two-axis case, resumption and refusals, the command line end to end."""
from __future__ import annotations

import hashlib
import json
import pickle
import tomllib
from pathlib import Path

import numpy as np
import pytest

import granfric
from granfric.cli import main
from granfric.model.catalog import load_model
from granfric.model.params import ParameterError
from granfric.scan.blocks import run_block
from granfric.scan.engine import run_scan
from granfric.scan.grid import ScanSpec, axis_from_values, parse_axis
from granfric.scan.store import StoreMismatch, open_scan
from granfric.scenes.phase import phase_diagram

MODEL = "rate-state-slip"
MODEL_FILE = Path(granfric.__file__).parent / "model" / "models" / f"{MODEL}.toml"
V_AX, K_AX = "V=1e-7:1e-5:4:log", "k=100:2500:6:log"
#: points closer than this to k* (relative) may need longer runs than the default to decide
BAND = 0.1
#: regimes of sustained or growing motion: the unstable side of k*
UNSTABLE = ("oscillating", "stick-slip", "v reached 0")


def lab_values() -> dict[str, float]:
    """The slip law's lab values read from its file with tomllib: the defaults, then the preset."""
    data = tomllib.loads(MODEL_FILE.read_text())
    values = {name: float(spec["value"]) for name, spec in data["parameters"].items()}
    values.update(data["presets"]["lab"])
    return values


def rice_ruina_k_star(p: dict[str, float], V: np.ndarray) -> np.ndarray:
    """``sigma (b - a)/Dc [1 + m V^2/(sigma a Dc)]`` (Rice and Ruina 1983), N/m."""
    return p["sigma"] * (p["b"] - p["a"]) / p["Dc"] * (1.0 + p["m"] * V**2 / (p["sigma"] * p["a"] * p["Dc"]))


def names(ds) -> np.ndarray:
    """The regime names of a store, by its own legend."""
    legend = {int(k): v for k, v in json.loads(ds.regime.attrs["legend"]).items()}
    return np.vectorize(legend.__getitem__)(ds.regime.values)


def tree_digest(path: Path) -> str:
    """SHA-256 over every file of a store (names and bytes)."""
    h = hashlib.sha256()
    for f in sorted(p for p in path.rglob("*") if p.is_file()):
        h.update(str(f.relative_to(path)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()


@pytest.fixture(scope="module")
def cli_store(tmp_path_factory):
    """``granfric scan run lab --model rate-state-slip`` over (V, k), in process, with --json."""
    path = tmp_path_factory.mktemp("model_scan") / "slip.zarr"
    argv = ["scan", "run", "lab", "--model", MODEL, "--axis", V_AX, "--axis", K_AX, "--chunk", "8",
            "--store", str(path), "--scheduler", "none", "--no-progress", "--json"]
    assert main(argv) == 0
    return path, argv


def test_regimes_are_on_the_side_of_the_rice_ruina_k_star(cli_store):
    path, _argv = cli_store
    ds = open_scan(path).load()
    p = lab_values()
    ks = rice_ruina_k_star(p, ds.V.values)
    np.testing.assert_allclose(ds.k_star.values, np.repeat(ks[:, None], ds.sizes["k"], axis=1), rtol=1e-9, atol=0)
    regime = names(ds)
    model = load_model(MODEL)
    checked = 0
    for i, V in enumerate(ds.V.values):
        for j, k in enumerate(ds.k.values):
            if abs(k / ks[i] - 1.0) <= BAND:
                continue
            checked += 1
            if k > ks[i]:
                assert regime[i, j] == "steady", (V, k, regime[i, j])
            elif regime[i, j] == "undecided":         # a relaxation cycle still growing at the end of its run
                reason = phase_diagram(model.values("lab"), [V], [k], method="auto", progress=False).reason[0, 0, 0]
                assert reason.startswith("the v amplitude still grows"), (V, k, reason)
            else:
                assert regime[i, j] in UNSTABLE, (V, k, regime[i, j])
    assert checked == ds.regime.size                  # no point of this grid is within BAND of k*


def test_run_summaries_obey_the_law(cli_store):
    """The slip law cannot stick (F(0, theta) = -inf); a steady point's spring force stays within the
    perturbation of steady sliding (1e-3 of the spring stretch); an oscillating one swings far beyond it."""
    path, _argv = cli_store
    ds = open_scan(path).load()
    p = lab_values()
    regime = names(ds)
    V = np.repeat(ds.V.values[:, None], ds.sizes["k"], axis=1)
    f_ss = p["sigma"] * (p["mu0"] + (p["a"] - p["b"]) * np.log(V / p["V0"]))      # steady friction, N
    assert np.all(ds.stick_fraction.values[np.isin(regime, ("steady", "oscillating"))] == 0.0)
    steady, osc = regime == "steady", regime == "oscillating"
    assert np.all(ds.amplitude.values[steady] <= 1e-3 * f_ss[steady])
    assert np.all(ds.amplitude.values[osc] > 1e-2 * f_ss[osc])
    assert np.all(ds.v_max.values[osc] > 10 * V[osc])
    assert np.all(ds.t_end.values > 0) and np.all(ds.n_steps.values > 0)


def test_periods_are_those_of_the_attractor(cli_store):
    """No period at a steady point (as the paper's store); at V = 1e-5 m/s a cycle below k* whose window holds
    two or more of them (the default run is a few linear time scales, the deep relaxation cycles are longer) has
    a period longer than the Hopf period 2 pi / omega, omega = (V/Dc) sqrt((b - a)/a) (Rice and Ruina 1983),
    from which it grows as the relaxation deepens with softer springs."""
    path, _argv = cli_store
    ds = open_scan(path).load()
    p = lab_values()
    regime = names(ds)
    assert np.all(np.isnan(ds.period.values[regime == "steady"]))
    i, V = ds.sizes["V"] - 1, float(ds.V.values[-1])
    hopf_period = 2 * np.pi / ((V / p["Dc"]) * np.sqrt((p["b"] - p["a"]) / p["a"]))
    periods = ds.period.values[i][regime[i] == "oscillating"]
    assert np.isfinite(periods).any()
    assert np.all(periods[np.isfinite(periods)] > hopf_period)


def test_the_scan_equals_the_phase_diagram(cli_store):
    path, _argv = cli_store
    ds = open_scan(path).load()
    model = load_model(MODEL)
    pd = phase_diagram(model.values("lab"), ds.V.values, ds.k.values, method="auto", progress=False)
    np.testing.assert_array_equal(pd.combined, names(ds).T)           # (k, V) in the diagram
    np.testing.assert_array_equal(pd.t_end, ds.t_end.values.T)
    np.testing.assert_array_equal(pd.k_star, ds.k_star.values[:, 0])
    assert pd.stats["n_steps"] == int(ds.n_steps.values.sum())


def test_cli_end_to_end_json_resume_and_plot(cli_store, tmp_path, capsys):
    path, argv = cli_store
    meta = open_scan(path).attrs["granfric_scan"]
    args = json.loads(meta["arguments"])
    assert args["model"]["name"] == MODEL and len(args["model"]["digest"]) == 16 and args["method"] == "auto"
    before = tree_digest(path)
    assert main(argv) == 0                                            # the same command: nothing to compute
    again = json.loads(capsys.readouterr().out)
    assert again["computed"] == [] and again["skipped"] == again["n_blocks"] == 4 and again["n_steps"] == 0
    assert again["model"] == MODEL and again["shape"] == [4, 6]
    assert tree_digest(path) == before
    out = tmp_path / "slice.png"
    assert main(["scan", "plot", str(path), "--x", "V", "--y", "k", "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 5000


def test_the_store_has_the_model_units_and_legend(cli_store):
    path, _argv = cli_store
    ds = open_scan(path)
    assert ds.regime.dims == ("V", "k") and ds.V.attrs["units"] == "m/s" and ds.k.attrs["units"] == "N/m"
    legend = json.loads(ds.regime.attrs["legend"])
    assert legend["4"] == "v reached 0" and legend["0"] == "steady" and legend["-2"] == "not computed"
    assert bool(ds.done.all())


def test_a_law_that_cannot_stick_reaching_v_0_has_its_code(tmp_path):
    """Over a at k = 1000 N/m: a = 0.001 is far below k* = sigma (b - a)/Dc = 1400 N/m (unstable), a = 0.02 > b
    is velocity strengthening (no k*, steady); the axis takes the unit of the model's parameter."""
    assert lab_values()["b"] == 0.015 and lab_values()["k"] == 1000.0
    model = load_model(MODEL)
    spec = ScanSpec(params=model.values("lab"), preset="lab", axes=(parse_axis("a=0.001:0.02:2", model),))
    assert spec.axes[0].unit == "1"
    run_scan(spec, tmp_path / "a.zarr", scheduler="none", progress=False)
    ds = open_scan(tmp_path / "a.zarr").load()
    regime = names(ds)
    assert regime[1] == "steady" and np.isnan(ds.k_star.values[1])
    assert regime[0] in UNSTABLE
    np.testing.assert_allclose(ds.k_star.values[0], rice_ruina_k_star({**lab_values(), "a": 0.001}, 1e-6), rtol=1e-9)
    q = model.values("lab", a=0.001)
    pt = phase_diagram(q, [q["V"]], [q["k"]], method="auto", progress=False)
    assert regime[0] == pt.combined[0, 0]
    if regime[0] == "v reached 0":
        assert int(ds.regime.values[0]) == 4 and np.isnan(ds.period.values[0])


def test_other_arguments_or_another_model_are_refused_and_the_store_is_unchanged(cli_store, tmp_path, capsys):
    path, argv = cli_store
    before = tree_digest(path)
    twin = tmp_path / "twin.toml"                      # the same name, the ageing law's evolution
    twin.write_text(MODEL_FILE.read_text().replace('theta = "-(v*theta/Dc)*log(v*theta/Dc)"',
                                                   'theta = "1 - v*theta/Dc"'))
    store_arg = argv.index("--store") + 1
    cases = [(["--rtol", "1e-7"], "other rtol"), (["--method", "dp8"], "other method"),
             (["--set", "a=0.011"], "other parameter values"), (["--t-end", "100"], "other t_end")]
    for extra, fragment in cases:
        rc = main([*argv, *extra])
        err = capsys.readouterr().err
        assert rc == 2 and err.count("\n") == 1 and fragment in err and str(path) in err, err
    for other, fragment in ((["--model", "rate-state-ageing"], "(this scan: model 'rate-state-ageing'"),
                            (["--model", str(twin)], "(this scan: model 'rate-state-slip' (equations digest")):
        new = list(argv)
        new[argv.index("--model") + 1] = other[1]
        rc = main(new)
        err = capsys.readouterr().err
        assert rc == 2 and err.count("\n") == 1 and fragment in err and "made by a scan with model" in err, err
    rc = main(["scan", "run", "lab", "--axis", "V=1e-7:1e-5:4:log", "--axis", "k=100:2500:6:log",
               "--store", argv[store_arg], "--scheduler", "none", "--no-progress"])     # the paper's model, lab
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1, err
    assert tree_digest(path) == before


def test_an_axis_that_is_not_a_parameter_is_refused_naming_the_models_parameters(tmp_path, capsys):
    data = tomllib.loads(MODEL_FILE.read_text())
    expected = ", ".join([*data["parameters"], "m", "k", "V"])
    path = tmp_path / "bad.zarr"
    for axis in ("z_m=1:2:3", "theta=1:2:3"):
        rc = main(["scan", "run", "lab", "--model", MODEL, "--axis", axis, "--store", str(path), "--scheduler",
                   "none", "--no-progress"])
        err = capsys.readouterr().err
        assert rc == 2 and err.startswith("granfric: error: ") and err.count("\n") == 1, err
        assert f"'{axis.split('=')[0]}' is not a parameter of model '{MODEL}'" in err
        assert err.rstrip().endswith(f"its parameters: {expected}")
        assert not path.exists()
    model = load_model(MODEL)
    with pytest.raises(ParameterError, match=f"its parameters: {expected}"):
        ScanSpec(params=model.values("lab"), axes=(axis_from_values("mu_s", [0.5]),))


@pytest.mark.parametrize("extra, fragment", [
    (["--dz=inf"], "dz takes one or two finite perturbations"),
    (["--method", "rk4", "--rtol", "1e-6"], "--rtol applies to the adaptive methods"),
    (["--t-end", "10", "--periods", "5"], "--t-end fixes the run length; --periods sets it"),
    (["--quasistatic", "--axis", "m=0.01:0.02:2"], "axis 'm' with the quasi-static model"),
    (["--set", "a=-1"], "parameter 'a' = -1.0 1 is outside its range"),
    (["--axis", "Dc=-1e-5:1e-5:3"], "axis 'Dc': parameter 'Dc' = -1e-05 m is outside its range"),
])
def test_bad_options_and_values_are_refused(extra, fragment, tmp_path, capsys):
    path = tmp_path / "bad.zarr"
    rc = main(["scan", "run", "lab", "--model", MODEL, "--axis", V_AX, *extra, "--store", str(path),
               "--scheduler", "none", "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and fragment in err, err
    assert not path.exists()


def test_the_papers_model_is_one_model_file_among_the_others(tmp_path):
    """The dry preset's scan is the scan of the model file ``lzh`` at the same values: the same store
    identity and the same block (one route for every model)."""
    lzh = load_model("lzh")
    axes = (parse_axis("V=1e-4:1e-3:2:log"), parse_axis("k=100:1000:2:log"))
    paper = ScanSpec(params=granfric.preset("dry"), preset="dry", axes=axes, chunk=4)
    file = ScanSpec(params=lzh.values("dry"), preset="dry", axes=axes, chunk=4)
    assert paper.canonical() == file.canonical() and paper.model_hash() == file.model_hash()
    a, b = run_block(paper, 0), run_block(file, 0)
    for name in ("regime", "period", "amplitude", "n_steps", "k_star", "l1", "criticality"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_a_pickled_spec_gives_the_same_block(cli_store):
    """What a Dask worker receives: the spec pickled, the model a new object with the same identity."""
    path, _argv = cli_store
    model = load_model(MODEL)
    spec = ScanSpec(params=model.values("lab"), preset="lab",
                    axes=(parse_axis(V_AX, model), parse_axis(K_AX, model)), chunk=8)
    copy = pickle.loads(pickle.dumps(spec))
    assert copy.model is not model and copy.canonical() == spec.canonical() and copy.model_hash() == spec.model_hash()
    ds = open_scan(path).load()
    got = run_block(copy, 3)
    sl = spec.block_slices(3)
    for name in ("regime", "period", "amplitude", "v_max", "stick_fraction", "n_steps", "t_end", "k_star", "l1",
                 "criticality"):
        a = np.asarray(getattr(got, name))
        a = a[0] if a.ndim == len(sl) + 1 else a              # run summaries: the first (only) perturbation
        np.testing.assert_array_equal(a, ds[name].values[sl], err_msg=name)
    with pytest.raises(StoreMismatch):
        run_scan(ScanSpec(params=model.values("lab"), preset="lab",
                          axes=(parse_axis(V_AX, model), parse_axis(K_AX, model)), chunk=4), path,
                 scheduler="none", progress=False)

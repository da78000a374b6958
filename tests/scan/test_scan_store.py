"""The scan's grid, its store as an xarray Dataset, its plots, bad input, and the phase diagram as its 2-axis case."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from granfric.cli import main
from granfric.model.params import ParameterError, preset
from granfric.scan.blocks import CRITICALITY_CODES, REGIME_CODES, run_block
from granfric.scan.engine import run_scan
from granfric.scan.grid import ScanSpec, axis_from_values, parse_axis
from granfric.scan.store import open_scan
from granfric.scenes.phase import phase_diagram
from granfric.simulation.codes import REGIME_NAMES

V_AX, K_AX = "V=1e-5:1e-3:3:log", "k=50:2000:3:log"


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    path = tmp_path_factory.mktemp("store") / "scan.zarr"
    spec = ScanSpec(params=preset("dry"), preset="dry", axes=(parse_axis(V_AX), parse_axis(K_AX)), chunk=2)
    run_scan(spec, path, scheduler="none", progress=False)
    return path


def test_axes_are_parsed_exactly():
    a = parse_axis("V=1e-6:1e-2:5:log", preset("dry").model)
    assert a.name == "V" and a.spacing == "log" and a.unit == "m/s"
    np.testing.assert_array_equal(a.values, np.logspace(-6, -2, 5))
    b = parse_axis("m=0:0.1:3")
    assert b.spacing == "lin" and b.values == (0.0, 0.05, 0.1)
    assert parse_axis("k=100:100:1:log").values == (100.0,)


@pytest.mark.parametrize("shape, chunk, block", [((4, 4), 4, (1, 4)), ((4, 4), 8, (2, 4)), ((3, 5), 3, (1, 3)),
                                                  ((5, 3, 2), 64, (5, 3, 2)), ((5, 3, 2), 6, (1, 3, 2))])
def test_blocks_tile_the_grid_once(shape, chunk, block):
    names = ("V", "k", "m")
    axes = tuple(axis_from_values(n, np.linspace(1e-3, 2e-3, s) * (1e3 if n == "k" else 1)) for n, s in
                 zip(names, shape))
    spec = ScanSpec(params=preset("dry"), axes=axes, chunk=chunk)
    assert spec.block_shape == block and math.prod(block) <= chunk
    seen = np.zeros(shape, dtype=int)
    for i in range(spec.n_blocks):
        seen[spec.block_slices(i)] += 1
    assert np.all(seen == 1)


@pytest.mark.parametrize("axis, fragment", [
    ("X=1:2:3", "'X' is not a parameter of model 'lzh'"),
    ("V=1e-6:1e-2", "malformed axis 'V=1e-6:1e-2'"),
    ("V1e-6:1e-2:4", "malformed axis"),
    ("V=1e-2:1e-6:4:log", "empty range, need MIN < MAX"),
    ("V=1e-3:1e-3:4", "empty range"),
    ("V=1e-6:1e-2:0:log", "N must be >= 1, got 0"),
    ("V=1e-6:1e-2:four", "N 'four' is not an integer"),
    ("V=0:1e-2:4:log", "a log axis needs MIN > 0"),
    ("k=-5:10:4:log", "a log axis needs MIN > 0"),
    ("V=1e-6:1e-2:4:cubic", "spacing 'cubic'"),
    ("V=a:1e-2:4", "MIN 'a' is not a number"),
    ("m=-1:1:3", "axis 'm'"),
])
def test_bad_axes_are_one_line_errors_and_write_nothing(axis, fragment, tmp_path, capsys):
    path = tmp_path / "bad.zarr"
    rc = main(["scan", "run", "dry", "--axis", axis, "--store", str(path), "--scheduler", "none", "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("granfric: error: ") and err.count("\n") == 1, err
    assert fragment in err and axis.split("=")[0].split(":")[0] in err
    assert not path.exists()


def test_other_bad_input_is_refused_before_the_store(tmp_path, capsys):
    path = tmp_path / "bad.zarr"
    for extra, fragment in ((["--axis", V_AX, "--axis", V_AX], "axis 'V' given twice"),
                            (["--axis", V_AX, "--chunk", "0"], "chunk (points per block) must be an integer >= 1"),
                            (["--axis", V_AX, "--workers", "0"], "workers must be an integer >= 1"),
                            (["--axis", V_AX, "--model", "lzh2000"], "no built-in model or file 'lzh2000'"),
                            (["--axis", "m=1e-3:1e-2:2:log", "--quasistatic"], "axis 'm' with the quasi-static"),
                            ([], "needs at least one --axis")):
        rc = main(["scan", "run", "dry", *extra, "--store", str(path), "--scheduler", "none", "--no-progress"])
        err = capsys.readouterr().err
        assert rc == 2 and err.count("\n") == 1 and fragment in err, err
        assert not path.exists()


def test_the_store_opens_as_a_dataset_with_named_axes_units_and_legends(store):
    ds = open_scan(store)
    assert ds.regime.dims == ("V", "k") and dict(ds.sizes)["V"] == 3 and dict(ds.sizes)["k"] == 3
    np.testing.assert_array_equal(ds.V.values, np.logspace(-5, -3, 3))
    assert ds.V.attrs["units"] == "m/s" and ds.k.attrs["units"] == "N/m" and ds.V.attrs["spacing"] == "log"
    units = {"period": "s", "amplitude": "N", "v_max": "m/s", "stick_fraction": "1", "k_star": "N/m", "l1": "1"}
    for name, unit in units.items():
        assert ds[name].dims == ("V", "k") and ds[name].attrs["units"] == unit and ds[name].dtype == np.float64
    legend = {int(k): v for k, v in json.loads(ds.regime.attrs["legend"]).items()}
    assert legend == {**{code: name for name, code in REGIME_CODES.items()}, -2: "not computed"}
    assert {code: legend[code] for code in REGIME_NAMES} == REGIME_NAMES
    assert ds.regime.dtype == np.int8 and ds.criticality.dtype == np.int8
    assert json.loads(ds.criticality.attrs["legend"]) == {str(v): k for k, v in
                                                          {**CRITICALITY_CODES, "not computed": -2}.items()}
    meta = ds.attrs["granfric_scan"]
    args = json.loads(meta["arguments"])
    assert args["preset"] == "dry" and [a["name"] for a in args["axes"]] == ["V", "k"]
    assert args["model"]["name"] == "lzh" and set(args["params"]) == set(preset("dry").model.parameter_names)
    assert len(meta["model_hash"]) == 64
    import granfric
    assert meta["version"] == granfric.__version__
    assert ds.done.dims == ("V_block", "k_block") and bool(ds.done.all())


def test_analytic_columns_are_those_of_the_analysis(store):
    """The scan's l1 and criticality are the Hopf curve's at each V; that curve (the sympy field's normal form)
    agrees with the paper's generated point (:func:`~granfric.analysis.compiled.hopf_summary`) to 1e-10."""
    from granfric.analysis.compiled import hopf_summary
    from granfric.analysis.hopf import hopf_curve
    from granfric.analysis.numeric import k_star
    ds = open_scan(store).load()
    p = preset("dry")
    for j, V in enumerate(ds.V.values):
        curve = hopf_curve(p, [float(V)], certify="none")
        np.testing.assert_allclose(ds.k_star.values[j], float(k_star(p, V=float(V))), rtol=1e-12)   # Eq. 9
        assert np.all(ds.l1.values[j] == curve.l1[0])
        assert np.all(ds.criticality.values[j] == CRITICALITY_CODES[str(curve.criticality[0])])
        s = hopf_summary(p.replace(V=float(V)), enclose=False)
        assert curve.l1[0] == pytest.approx(s["l1"], rel=1e-10) and str(curve.criticality[0]) == s["criticality"]


def test_phase_diagram_equals_the_two_axis_scan(store):
    ds = open_scan(store).load()
    V, k = ds.V.values, ds.k.values
    pd = phase_diagram(preset("dry"), V=V, k=k, method="auto", progress=False)   # the scan's default
    names = np.vectorize(REGIME_NAMES.__getitem__)(ds.regime.values.T)        # (k, V) as the diagram
    np.testing.assert_array_equal(pd.regime[0], names, strict=False)
    np.testing.assert_array_equal(pd.amplitude[0], ds.amplitude.values.T)
    np.testing.assert_array_equal(pd.t_end, ds.t_end.values.T)
    assert pd.stats["n_steps"] == int(ds.n_steps.values.sum())
    assert {int(c) for c in np.unique(ds.regime.values)} <= set(REGIME_CODES.values())


def test_a_block_is_a_pure_function_of_spec_and_index():
    spec = ScanSpec(params=preset("dry"), axes=(parse_axis(V_AX), parse_axis(K_AX)), chunk=2)
    a, b = run_block(spec, 3), run_block(spec, 3)
    for name in ("regime", "period", "amplitude", "v_max", "stick_fraction", "n_steps", "k_star", "l1"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), strict=True)


def test_scan_plot_writes_a_png(store, tmp_path, capsys):
    out = tmp_path / "slice.png"
    assert main(["scan", "plot", str(store), "--x", "V", "--y", "k", "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 5000
    assert capsys.readouterr().out.strip() == str(out)


def test_scan_plot_of_a_three_axis_store_needs_at(tmp_path, capsys):
    path = tmp_path / "three.zarr"
    spec = ScanSpec(params=preset("dry"), axes=(parse_axis("m=5e-3:2e-2:2:log"), parse_axis("V=1e-4:1e-3:2:log"),
                                                parse_axis("k=100:1000:2:log")), chunk=4)
    run_scan(spec, path, scheduler="none", progress=False)
    rc = main(["scan", "plot", str(path), "--x", "V", "--y", "k", "--out", str(tmp_path / "a.png")])
    assert rc == 2 and "fix it with --at m=VALUE" in capsys.readouterr().err
    out = tmp_path / "b.png"
    assert main(["scan", "plot", str(path), "--x", "V", "--y", "k", "--at", "m=0.019", "--out", str(out)]) == 0
    assert out.read_bytes()[:4] == b"\x89PNG"
    ds = open_scan(path).load()
    assert ds.regime.dims == ("m", "V", "k") and bool(ds.done.all())
    with pytest.raises(ParameterError, match="'x' is not an axis"):
        from granfric.scan.plot import select_slice
        select_slice(ds, "x", "k", {"m": 0.01})


def test_scan_run_json_reports_what_was_done(store, tmp_path, capsys):
    path = tmp_path / "json.zarr"
    argv = ["scan", "run", "dry", "--axis", V_AX, "--axis", "k=50:2000:2:log", "--chunk", "4", "--store", str(path),
            "--scheduler", "none", "--no-progress", "--json"]
    assert main(argv) == 0
    first = json.loads(capsys.readouterr().out)
    assert first["n_blocks"] == 2 and first["computed"] == [0, 1] and first["skipped"] == 0
    assert first["shape"] == [3, 2] and first["scheduler"] == "none" and first["n_steps"] > 0
    assert main(argv) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["computed"] == [] and again["skipped"] == 2 and again["n_steps"] == 0
    ref = open_scan(store).load().isel(k=[0, 2])         # the same V and the k ends of the 3 x 3 store
    got = open_scan(path).load()
    np.testing.assert_array_equal(got.k.values, ref.k.values)
    for name in ("regime", "period", "amplitude", "v_max", "stick_fraction", "k_star", "l1", "criticality"):
        np.testing.assert_array_equal(got[name].values, ref[name].values, err_msg=name, strict=True)

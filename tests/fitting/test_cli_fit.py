"""``granfric fit`` on a bundled run: the JSON contract, a misfit near the data's own scatter, bad input."""
import json

import numpy as np
import pytest

from granfric.cli import main
from granfric.fitting.labdata import load_velocity_step

#: the fit's residual RMS must lie below this many times the data's scatter about a running mean
#: (measured on sepiolite with the ageing law: 4.7; the law cannot follow the slow strengthening after the step)
SCATTER_FACTOR = 6.0
#: samples of the running mean
RUNNING = 25


def _scatter(mu: np.ndarray, n: int = RUNNING) -> float:
    """RMS of ``mu`` about its centred running mean of ``n`` samples (the data's own noise)."""
    smooth = np.convolve(mu, np.ones(n) / n, mode="valid")
    return float(np.sqrt(np.mean((mu[n // 2: -(n // 2)] - smooth) ** 2)))


@pytest.fixture(scope="module")
def sepiolite_json():
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        status = main(["fit", "sepiolite", "--model", "rate-state-ageing", "--json"])
    assert status == 0
    return json.loads(buf.getvalue())


def test_the_json_contract(sepiolite_json):
    out = sepiolite_json
    assert out["data"] == "sepiolite" and "GES02739.1" in out["source"] and out["n"] == 16466
    (f,) = out["fits"]
    assert f["model"] == "rate-state-ageing" and f["converged"] in (True, False)
    assert set(f["parameters"]) == {"a", "b", "Dc", "mu0", "k"}
    units = {n: p["unit"] for n, p in f["parameters"].items()}
    assert units == {"a": "1", "b": "1", "Dc": "um", "mu0": "1", "k": "1/um"}
    assert all({"value", "error", "unit", "fixed"} <= set(p) for p in f["parameters"].values())
    assert np.shape(f["correlation"]["matrix"]) == (5, 5) and f["correlation"]["order"] == f["free"]
    assert {"rms", "aic", "bic", "n", "undetermined", "at_bound", "seconds", "mass", "steps"} <= set(f)
    assert f["steps"]["V"]["unit"] == "um/s" and np.allclose(f["steps"]["V"]["value"], (0.2, 2.0), rtol=0.01)
    assert out["comparison"][0]["model"] == "rate-state-ageing"


def test_the_misfit_is_near_the_data_scatter(sepiolite_json):
    f = sepiolite_json["fits"][0]
    scatter = _scatter(load_velocity_step("sepiolite").friction)
    assert f["rms"]["value"] < SCATTER_FACTOR * scatter
    assert f["mass"]["effect_of_halving"] < 1e-3 * scatter


def test_the_text_report_and_the_plot(tmp_path, capsys):
    path = tmp_path / "fit.png"
    assert main(["fit", "basalt", "--fix", "k=0.00315", "--plot", str(path)]) == 0
    text = capsys.readouterr().out
    assert "load point: 3.016 um/s" in text and "Dc" in text and "fixed" in text and "correlation" in text
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("argv, message", [
    (["fit", "basalt", "--fix", "k=-1"], "parameter 'k' = -1.0 1/um is outside its range"),
    (["fit", "basalt", "--fix", "zz=1"], "--fix zz: no model given has this parameter"),
    (["fit", "basalt", "--fix", "k"], "expected NAME=VALUE"),
    (["fit", "no-such-file.txt"], "cannot read it"),
    (["fit", "basalt", "--plot", "/no/such/folder/fit.png"], "does not exist"),
])
def test_bad_input_is_one_line_and_exit_2(capsys, argv, message):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1

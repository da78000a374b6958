"""The MCMC posterior (emcee): Gaussian where the linear theory holds, spread along the b/Dc ridge where it fails."""
import json
import sys

import numpy as np
import pytest
from fitting._synthetic import short_run, write_run

from granfric.cli import main
from granfric.fitting.lsq import fit
from granfric.fitting.posterior import posterior
from granfric.model.params import ParameterError

pytest.importorskip("emcee")

#: a short chain (seconds on the 1500-sample step): 12 walkers x 150 steps, the first 50 discarded
CHAIN = {"walkers": 12, "steps": 150, "burn": 50, "seed": 1}


@pytest.fixture(scope="module")
def well_determined(recovered):
    return recovered, posterior(recovered, **CHAIN)


@pytest.fixture(scope="module")
def too_short():
    data, seg = short_run()
    r = fit(data, "rate-state-ageing", segments=seg)
    return r, posterior(r, **CHAIN)


@pytest.mark.parametrize("name", ["a", "b", "Dc", "mu0", "k"])
def test_the_posterior_of_a_well_determined_step_is_the_linear_gaussian(well_determined, name):
    r, p = well_determined
    err = r.errors[name]
    # measured (seed 1): half-widths 0.86-1.16 linear errors, medians within 0.31 of them of the optimum
    for h in p.half_widths(name):
        assert abs(h / err - 1.0) < 0.25, (name, h, err)
    assert abs(p.median[name] - r.values[name]) < err
    assert p.q025[name] < p.q16[name] < p.median[name] < p.q84[name] < p.q975[name]


def test_the_chain_its_diagnostics_and_units(well_determined):
    r, p = well_determined
    assert p.names == r.free and p.units["Dc"] == "um" and p.units["k"] == "1/um"
    assert p.chain.shape[1:] == (12, 5) and p.chain.shape[0] == len(range(0, 100, p.thin))
    assert 0.2 < p.acceptance < 0.8 and p.n_failed == 0                  # measured 0.55
    assert all(np.isfinite(t) and t > 1 for t in p.tau.values())
    assert not p.long_enough and "shorter than 50 autocorrelation times" in p.warning   # 100 steps, tau ~ 10
    # the sample correlation of a and b is the linear one (measured 0.993 against 0.992)
    i, j = p.names.index("a"), p.names.index("b")
    assert abs(p.correlation[i, j] - r.correlation[i, j]) < 0.05
    d = p.as_dict()
    assert d["parameters"]["Dc"]["unit"] == "um" and d["samples"] == p.samples.shape[0]
    json.dumps(d)


@pytest.mark.slow
def test_on_a_too_short_record_the_posterior_spreads_along_the_b_dc_ridge(too_short):
    r, p = too_short
    i, j = p.names.index("b"), p.names.index("Dc")
    # measured (seed 1): corr(b, Dc) 0.954; Dc's 68 % interval [4.4e5, 1.03e6] um, a factor 2.3 wide after 150
    # steps from a ball of +-1 % (its linear error is infinite-like, 4.8e11 um), still widening: the flat prior
    # along the ridge is improper, so the chain drifts (its median 1.1 times the optimum, its 84 % quantile
    # 1.85 times); b/Dc stays within +-19 % of the optimum's
    assert p.correlation[i, j] > 0.9
    assert p.q84["Dc"] / p.q16["Dc"] > 1.5
    ratio = p.samples[:, i] / p.samples[:, j]
    lo, hi = np.quantile(ratio, [0.16, 0.84])
    assert lo < r.values["b"] / r.values["Dc"] < hi and hi / lo < 1.7              # measured 1.47
    assert not p.long_enough


def test_bad_chain_sizes_are_refused(recovered):
    with pytest.raises(ParameterError, match="walkers = 6: need an even number >= 10"):
        posterior(recovered, walkers=6)
    with pytest.raises(ParameterError, match="steps = 10: need an integer > burn"):
        posterior(recovered, steps=10, burn=10)


def test_the_cli_adds_the_posterior_and_the_corner_plot(tmp_path, capsys):
    data, _ = short_run()
    path = tmp_path / "short.txt"
    write_run(path, data)
    plot = tmp_path / "fit.png"
    argv = ["fit", str(path), "--fix", "b=0.013", "--fix", "Dc=50", "--mcmc", "--walkers", "6", "--steps", "10",
            "--burn", "2", "--seed", "3"]
    assert main([*argv, "--json", "--plot", str(plot)]) == 0
    (f,) = json.loads(capsys.readouterr().out)["fits"]
    post = f["posterior"]
    assert post["walkers"] == 6 and post["steps"] == 10 and post["parameters"]["k"]["unit"] == "1/um"
    assert post["order"] == ["a", "mu0", "k"] and "Dc" not in post["parameters"]
    assert {"median", "q16", "q84", "q2.5", "q97.5", "tau"} <= set(post["parameters"]["a"])
    assert (tmp_path / "fit.corner.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("argv, message", [
    (["--steps", "5", "--burn", "5"], "--burn 5: need fewer than --steps - 1 = 4"),
    (["--walkers", "1"], "--walkers 1: need an integer >= 2"),
])
def test_bad_mcmc_options_are_one_line_and_exit_2(capsys, argv, message):
    assert main(["fit", "basalt", "--mcmc", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_without_emcee_mcmc_is_refused_in_one_line(capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "emcee", None)
    assert main(["fit", "basalt", "--mcmc"]) == 2
    err = capsys.readouterr().err
    assert "pip install emcee" in err and err.count("\n") == 1

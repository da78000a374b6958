"""Profile likelihoods: a well-determined parameter's interval is its linear error, an unidentifiable one is flat."""
import json

import pytest
from fitting._synthetic import short_run, write_run

from granfric.cli import main
from granfric.fitting.lsq import fit
from granfric.fitting.profile import AGREEMENT, profile
from granfric.model.params import ParameterError


@pytest.fixture(scope="module")
def well_determined(recovered):
    return profile(recovered, ["Dc", "a"], n=7)


@pytest.mark.parametrize("name", ["Dc", "a"])
def test_the_profile_interval_of_a_well_determined_parameter_is_its_linear_error(well_determined, name):
    p = well_determined[name]
    assert p.determined and p.trustworthy
    below, above = p.half_widths
    for h in (below, above):
        assert abs(h / p.error - 1.0) < AGREEMENT, (name, h, p.error)
    lo95, hi95 = p.intervals["95%"]
    assert lo95 < p.value - 1.5 * p.error and hi95 > p.value + 1.5 * p.error       # 1.96 sigma
    assert p.delta_chi2[p.grid.size // 2] == 0.0 and p.delta_chi2.min() > -1e-3
    assert p.converged.all() and "linear error trustworthy" in p.describe()


def test_the_profile_of_dc_on_a_too_short_record_is_flat_and_named_not_determined():
    data, seg = short_run()
    r = fit(data, "rate-state-ageing", segments=seg)
    p = profile(r, ["Dc"], n=7)["Dc"]
    lo, hi = p.intervals["68%"]
    assert lo is None or hi is None                  # flat to the end of the grid on at least one side
    assert not p.determined and "not determined by the data" in p.describe()
    assert p.delta_chi2.max() < 1.0                  # flat over the whole grid (a factor 100 each way)


def test_the_cli_names_dc_not_determined(tmp_path, capsys):
    data, _ = short_run()
    path = tmp_path / "short.txt"
    write_run(path, data)
    assert main(["fit", str(path), "--profile", "Dc", "--profile-points", "5", "--json"]) == 0
    (f,) = json.loads(capsys.readouterr().out)["fits"]
    assert "Dc" in f["not_determined_by_profile"]
    prof = f["profiles"]["Dc"]
    assert prof["determined"] is False and prof["linear_error_trustworthy"] is False
    assert prof["intervals"]["68%"]["unit"] == "um" and len(prof["grid"]) == 5


def test_profiling_a_fixed_or_unknown_parameter_is_refused(recovered):
    with pytest.raises(ParameterError, match="profile 'zz': not a fitted parameter"):
        profile(recovered, ["zz"])
    with pytest.raises(ParameterError, match="n = 4: need an odd number"):
        profile(recovered, ["a"], n=4)

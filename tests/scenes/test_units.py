"""The units behind a scene run: drive and time scales, variants, batch runs as results, the noise floor."""
from __future__ import annotations

import math

import pytest

from granfric.model.params import preset
from granfric.scenes.scene import SceneRun, run_scene, scene_from_text
from granfric.scenes.variant import scene_variants
from granfric.simulation.drive import Drive
from granfric.simulation.regime import noise_floor
from granfric.simulation.summary import summarize, window_of
from granfric.simulation.timescales import inertia_ratio, time_scales


# --------------------------------------------------------------------------- drive and time scales
def test_drive_constant():
    assert Drive().constant
    assert Drive(segments=((0.0, 1e-4),)).constant
    assert not Drive(segments=((0.0, 1e-4), (1.0, 2e-4))).constant
    assert not Drive(hold_from=5.0).constant


def test_time_scales_of_a_drive():
    p = preset("dry")                                   # eta = 0.1 s, R = 8 um
    assert "drive steps" not in time_scales(p, Drive())
    assert time_scales(p, Drive()) == time_scales(p)
    assert time_scales(p, Drive(hold_from=60.0))["drive steps"] == 60.0       # from the start to the hold
    steps = Drive(segments=((0.0, 1e-4), (1.0, 5e-4), (1.5, 1e-4)), hold_from=3.0)
    ts = time_scales(p, steps)
    assert ts["drive steps"] == 0.5
    assert ts["R/V"] == pytest.approx(p.R / 5e-4, rel=1e-15)                  # the fastest drive velocity
    ratio, inertial, other = inertia_ratio(p, steps)
    assert inertial == "sqrt(m/k)" and ratio == pytest.approx(ts[other] / math.sqrt(p.m / p.k), rel=1e-15)
    assert inertia_ratio(p.replace(m=0.0))[0] == math.inf


# --------------------------------------------------------------------------- variants
SWEEP = """
[params]
preset = "dry"
k = 800.0
[sweep]
values = [1e-4, 2e-4]
[initial]
state = "fixed_point"
dz = [-0.002e-6, -0.4e-6]
[run]
t_end = 2.0
[output]
summary = true
"""


def test_variants_are_every_sweep_value_and_perturbation():
    vs = scene_variants(scene_from_text(SWEEP))
    assert [v.label for v in vs] == ["V=0.0001, dz=-2e-09", "V=0.0001, dz=-4e-07",
                                     "V=0.0002, dz=-2e-09", "V=0.0002, dz=-4e-07"]
    assert [(v.params.V, v.dz, v.sweep_value) for v in vs] == [
        (1e-4, -0.002e-6, 1e-4), (1e-4, -0.4e-6, 1e-4), (2e-4, -0.002e-6, 2e-4), (2e-4, -0.4e-6, 2e-4)]
    (one,) = scene_variants(scene_from_text(SWEEP.split("[sweep]")[0] + "[run]\nt_end = 1.0\n"))
    assert one.label == "scene" and one.dz is None and one.sweep_value is None


def test_batch_runs_carry_stats_and_no_trajectory():
    res = run_scene(scene_from_text(SWEEP))
    assert len(res.runs) == 4 and res.method == "rk4"
    for run in res.runs:
        assert isinstance(run, SceneRun) and run.result is None
        assert run.stats["batch"] is True and run.stats["method"] == "rk4" and run.stats["n_steps"] > 0
        assert run.summary.regime in ("steady", "stick-slip", "oscillating")
    js = res.to_json()
    assert js["stats"] == {**res.runs[0].stats, "wall_time": res.runs[0].wall_time}
    assert set(js["runs"][0]["stats"]) == {"method", "n_steps", "dt", "status", "batch", "wall_time"}
    assert res.result is None


def test_a_single_run_keeps_its_simresult_and_its_stats():
    res = run_scene(scene_from_text(SWEEP.replace("values = [1e-4, 2e-4]", "values = [1e-4]")
                                    .replace("dz = [-0.002e-6, -0.4e-6]", "dz = -0.002e-6")))
    (run,) = res.runs
    assert run.result is not None and run.stats is run.result.stats
    assert res.to_json()["stats"]["n_steps"] == run.result.stats["n_steps"]


# --------------------------------------------------------------------------- the noise floor of the regime rule
def test_noise_floor():
    assert noise_floor("rk4", None) == 1e-12
    assert noise_floor("dop853", 1e-6) == pytest.approx(1e-3, rel=1e-15)
    assert noise_floor("radau", 1e-15) == 1e-8                    # never below the dense round-off
    assert noise_floor(None, None) == 1e-12                       # no tolerance recorded: the RK4 floor


def test_the_regime_rule_uses_the_rtol_the_run_recorded():
    from granfric.simulation.integrate import simulate
    from granfric.simulation.state import fixed_point_state
    p = preset("dry", k=3000.0, V=1e-4)                 # well above k*: the perturbation decays
    r = simulate(p, 2.0, y0=fixed_point_state(p, -0.002e-6), method="dop853", rtol=1e-10)
    assert r.stats["rtol"] == 1e-10
    assert window_of(r, 1.0).floor == pytest.approx(1e-7, rel=1e-15)   # 1e3 rtol with the recorded rtol
    assert summarize(r).regime == "steady"


def test_inertia_note_of_a_batch_sweep_compares_with_a_quasistatic_run():
    # wet, k = 110 N/m: sqrt(m/k) = 9.5 ms against nu/k = 91 s; the batch run keeps no trajectory,
    # the quasi-static comparison is sampled on 2001 points
    res = run_scene(scene_from_text("""
[params]
preset = "wet"
[sweep]
values = [1e-6, 2e-6]
[run]
t_end = 40.0
[output]
summary = true
"""))
    assert all(run.result is None for run in res.runs)
    (note,) = res.notes
    assert "inertia is negligible" in note and "failed" not in note
    assert "same regime" in note and "wall time" in note

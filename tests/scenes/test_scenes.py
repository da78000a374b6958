"""Scenes: loading, validation errors, effect selection."""
from __future__ import annotations

import math
import re

import numpy as np
import pytest

import granfric.simulation.integrate as integ
from granfric.model.params import ParameterError, preset
from granfric.scenes.scene import (
    SCENE_DIR,
    SceneError,
    builtin_scenes,
    load_scene,
    run_scene,
    scene_from_text,
    scene_text,
)

LABELS = ["f1", "f2", "f3", "f4", "f5", "f6", "f7", "f8", "f9", "f10", "f11", "f12", "frelax"]


# --------------------------------------------------------------------------- built-ins
def test_every_figure_label_has_a_valid_builtin_scene():
    names = [n for n, _, _ in builtin_scenes()]
    assert names == LABELS
    for name in LABELS:
        sc = load_scene(name)
        assert sc.name == name and sc.figure == f"fig:{name}"
        assert sc.description and "\n" not in sc.description
        assert load_scene(f"fig:{name}") == sc
        assert load_scene(SCENE_DIR / f"{name}.toml").params == sc.params


@pytest.mark.parametrize("name, expect", [
    # the numbers printed in each caption (SI), typed from the paper, not from the presets
    ("f1", dict(nu=90, eta=0.1, m=11.3e-3, R=8e-6, z_m=8e-6, beta=3 * 90 * 8e-6 / 0.1, k=135)),
    ("f2", dict(nu=90, eta=0.1, m=10e-3, R=8e-6, z_m=8e-6, beta=3 * 90 * 8e-6 / 0.1, V=110e-6, k=135)),
    ("f4", dict(m=10e-3, V=500e-6, k=5000)),
    ("f5", dict(m=10e-3, V=50e-3, k=135)),
    ("f7", dict(m=10e-3, k=800)),
    ("f8", dict(nu=1e4, eta=100, m=10e-3, R=100e-6, z_m=10e-6, beta=15 * 1e4 * 100e-6 / 100, V=0.2e-6, k=110)),
    ("f9", dict(nu=1e4, eta=100, beta=1e4 * 100e-6 / 100, k=100, V=1e-6)),
    ("f10", dict(beta=15 * 1e4 * 100e-6 / 100, V=2e-6, k=110)),
    ("frelax", dict(nu=1e4, eta=30, m=14.5e-3, R=59e-6, z_m=6e-6, beta=0.01 * 1e4 * 59e-6 / 30,
                    V=28.35e-6, k=189.5, A=0.137e-6)),
    ("f11", dict(nu=1e4, eta=100, m=10e-3, R=100e-6, z_m=10e-6, beta=15 * 1e4 * 100e-6 / 100)),
    ("f12", dict(nu=90, eta=0.1, m=11.3e-3, R=8e-6, z_m=8e-6, beta=3 * 90 * 8e-6 / 0.1)),
])
def test_scene_parameters_are_the_caption_values(name, expect):
    p = load_scene(name).params
    for key, val in expect.items():
        assert getattr(p, key) == pytest.approx(val, rel=1e-12), key


def test_scene_text_is_the_file():
    assert scene_text("f2") == (SCENE_DIR / "f2.toml").read_text()


def test_drive_protocols_of_builtins():
    f6 = load_scene("f6")
    assert f6.drive.segments == ((0.0, 50e-6), (1.0, 500e-6), (2.0, 50e-6))
    assert f6.params.V == 50e-6                     # params.V is the first step
    fr = load_scene("frelax")
    assert fr.drive.hold_from == 60.0 and fr.effects.stress_coupling
    assert load_scene("f5").initial.dz == (-0.1e-6, -1.0e-6)


# --------------------------------------------------------------------------- bad scenes
GOOD = """
[scene]
name = "t"
[params]
preset = "dry"
[run]
t_end = 1.0
"""


def test_syntax_error_names_line_and_column():
    text = "[scene]\nname = \"x\"\n[params\npreset = \"dry\"\n"
    with pytest.raises(SceneError, match=r"TOML syntax error.*line 3, column \d+"):
        scene_from_text(text)


def test_syntax_error_from_a_file_names_the_file(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("[run]\nt_end = = 3\n")
    with pytest.raises(SceneError, match=r"bad\.toml: TOML syntax error.*line 2"):
        load_scene(f)


def test_unknown_key_is_named_with_the_valid_keys():
    with pytest.raises(SceneError) as exc:
        scene_from_text(GOOD + "t_ned = 3\n")
    msg = str(exc.value)
    assert "'t_ned'" in msg and "[run]" in msg
    for key in ("t_end", "method", "dt", "rtol", "atol", "max_steps", "n_out"):
        assert key in msg
    with pytest.raises(SceneError, match=r"unknown table \[output_\].*\[output\]"):
        scene_from_text(GOOD + "[output_]\nseries = []\n")
    with pytest.raises(SceneError, match=r"unknown key 'kk' in \[params\].*nu, eta, m, R"):
        scene_from_text(GOOD.replace('preset = "dry"', 'preset = "dry"\nkk = 3'))


@pytest.mark.parametrize("t_end", ["0.0", "-2.0"])
def test_non_positive_duration(t_end):
    with pytest.raises(SceneError, match=r"\[run\] t_end must be a positive duration"):
        scene_from_text(GOOD.replace("t_end = 1.0", f"t_end = {t_end}"))


def test_missing_and_nonphysical_values():
    with pytest.raises(SceneError, match=r"missing 't_end'"):
        scene_from_text(GOOD.replace("t_end = 1.0", ""))
    with pytest.raises(ParameterError, match=r"'k'.*not physical"):
        scene_from_text(GOOD.replace('preset = "dry"', 'preset = "dry"\nk = -5.0'))
    with pytest.raises(SceneError, match=r"missing parameter 'nu'"):
        scene_from_text(GOOD.replace('preset = "dry"', "k = 5.0"))
    with pytest.raises(SceneError, match=r"preset = 'dri' is not valid; valid values: dry, dry_fit, wet, relax"):
        scene_from_text(GOOD.replace('"dry"', '"dri"'))
    with pytest.raises(SceneError, match=r"t_end must be a number"):
        scene_from_text(GOOD.replace("t_end = 1.0", 't_end = "long"'))
    with pytest.raises(SceneError, match=r"dz = .* outside \[0, z_m"):
        scene_from_text(GOOD + '[initial]\nstate = "fixed_point"\ndz = -1.0\n')
    with pytest.raises(SceneError, match=r"inertia = true but m = 0"):
        scene_from_text(GOOD.replace('preset = "dry"', 'preset = "dry"\nm = 0.0') + "[effects]\ninertia = true\n")
    with pytest.raises(SceneError, match=r"hold_from = 2.0 s is not before \[run\] t_end"):
        scene_from_text(GOOD + "[drive]\nhold_from = 2.0\n")
    with pytest.raises(SceneError, match=r"strictly increasing"):
        scene_from_text(GOOD + "[drive]\nsteps = [[0.0, 1e-4], [0.5, 2e-4], [0.5, 1e-4]]\n")
    with pytest.raises(SceneError, match=r"method = 'euler' is not valid; valid values: auto, rk4"):
        scene_from_text(GOOD.replace("t_end = 1.0", 't_end = 1.0\nmethod = "euler"'))


# --------------------------------------------------------------------------- effect selection
class Spy:
    """Records the calls of :func:`granfric.simulation.integrate.simulate` (and forwards them)."""

    def __init__(self, real):
        self.real, self.calls = real, []

    def __call__(self, params, t_end, **kw):
        self.calls.append((params, t_end, kw))
        return self.real(params, t_end, **kw)


@pytest.fixture
def spy(monkeypatch):
    s = Spy(integ.simulate)
    monkeypatch.setattr(integ, "simulate", s)
    return s


def test_quasistatic_scene_integrates_the_2d_system(spy):
    sc = scene_from_text(GOOD.replace("t_end = 1.0", "t_end = 4.0") + "[effects]\ninertia = false\n"
                         "[output]\nseries = ['t', 's', 'v', 'z']\n")
    assert sc.sim_params.m == 0.0 and sc.params.m == 10e-3
    res = run_scene(sc)
    (params, _t, kw), = spy.calls
    assert kw["inertia"] is False and params.m == 0.0
    r = res.result
    assert r.stats["inertia"] is False
    # independent check: while sliding, v is the force balance k s = F(z, v) of Eq. (2) with m = 0
    p = params
    slide = ~r.stuck & (r.v > 0)
    v_fb = (p.k * r.s - p.F_d + p.beta * (r.z - p.z_m) / p.R) * p.R / (p.nu * (p.z_m - r.z))
    assert slide.sum() > 10
    np.testing.assert_allclose(r.v[slide], v_fb[slide], rtol=1e-9, atol=1e-12 * p.V)


UNSTABLE = """
[params]
preset = "dry"
k = 600.0                 # below k*(V) = 763 N/m: the perturbation grows into stick-slip
[initial]
state = "fixed_point"
dz = -0.5e-6
[run]
t_end = T_END
[output]
series = ["t", "v"]
"""


def test_stick_false_has_no_event_handling(spy):
    with_stick = run_scene(scene_from_text(UNSTABLE.replace("T_END", "1.0")))
    t_stick = next(t for t, kind in with_stick.result.transitions if kind == "stick")
    assert with_stick.result.v.min() >= 0.0
    # without the stick phase the same run goes on past the moment it would have stuck
    text = UNSTABLE.replace("T_END", repr(t_stick + 0.01)) + "[effects]\nstick = false\n"
    res = run_scene(scene_from_text(text))
    (_p, _t, kw) = spy.calls[-1]
    assert kw["stick"] is False
    r = res.result
    assert r.transitions == [] and r.stats["n_events"] == 0 and not r.stuck.any()
    assert r.v.min() < 0.0        # Eq. (2) continued to v < 0: nothing stopped the slider


def test_analytic_only_scene_does_not_integrate(monkeypatch):
    def boom(*a, **k):
        raise AssertionError("an analytic-only scene must not integrate")
    monkeypatch.setattr(integ, "simulate", boom)
    monkeypatch.setattr(integ, "simulate_batch", boom)
    sc = scene_from_text("""
[params]
preset = "wet"
V = 2e-6
[output]
analytic = ["fixed_point", "k_star", "k_star_quasistatic", "F_c", "hopf_omega"]
""")
    assert sc.analytic_only and sc.run.t_end is None
    res = run_scene(sc)
    assert not res.integrated and res.runs == [] and res.summary is None
    p = preset("wet", V=2e-6)
    # closed forms typed from the paper: Eq. (8) z_c, Eq. (10) k*_qs, Eq. (11) F_c
    zc = p.z_m * p.eta * p.V / (p.R + p.eta * p.V)
    assert res.analytic["fixed_point"]["z"] == pytest.approx(zc, rel=1e-12)
    assert res.analytic["fixed_point"]["v"] == pytest.approx(p.V, rel=1e-12)
    kqs = (p.beta / p.R - p.nu / p.eta) * p.z_m / (p.R + p.eta * p.V)
    assert res.analytic["k_star_quasistatic"] == pytest.approx(kqs, rel=1e-12)
    Fc = p.F_d + p.z_m * (p.beta + p.nu * p.V) / (p.R + p.eta * p.V)
    assert res.analytic["F_c"] == pytest.approx(Fc, rel=1e-12)
    # Eq. (9) and the Hopf frequency there, from the paper's derivation (granfric.model.derivation, lambdified)
    from granfric.analysis import numeric
    assert res.analytic["k_star"] == pytest.approx(float(numeric.k_star(p)), rel=1e-12)
    assert res.analytic["hopf_omega"] == pytest.approx(float(numeric.hopf_omega(p)), rel=1e-12)
    json_ = res.to_json()
    assert json_["summary"] is None and json_["stats"] is None


def test_stress_coupling_off_drops_A(spy):
    sc = load_scene("frelax")
    text = sc.text.replace("stress_coupling = true", "stress_coupling = false").replace(
        "t_end = 200.0", "t_end = 70.0")
    sc2 = scene_from_text(text)
    assert sc2.sim_params.A == 0.0 and sc2.params.A == 0.137e-6
    run_scene(sc2, overrides={"run.inertia_note": "off"})
    (params, _t, kw), = spy.calls
    assert params.A == 0.0
    assert kw["drive"].hold_from == 60.0


def test_overrides_params_and_scene_values(spy):
    res = run_scene("f2", overrides={"k": 200.0, "run.t_end": 2.0})
    (params, t_end, _kw), = spy.calls
    assert params.k == 200.0 and t_end == 2.0 and res.params.k == 200.0
    with pytest.raises(ParameterError, match=r"unknown parameter 'kk'"):
        run_scene("f2", overrides={"kk": 1.0})
    with pytest.raises(SceneError, match=r"\[run\] t_end must be a positive duration"):
        run_scene("f2", overrides={"run.t_end": -1.0})


def test_dz_list_runs_each_perturbation(spy):
    res = run_scene("f5", overrides={"run.t_end": 0.05})
    assert len(res.runs) == 2 and len(spy.calls) == 2
    zc = load_scene("f5").params.z_m * 0.1 * 50e-3 / (8e-6 + 0.1 * 50e-3)   # Eq. (8)
    for (_p, _t, kw), dz in zip(spy.calls, (-0.1e-6, -1.0e-6)):
        assert kw["y0"][2] == pytest.approx(zc + dz, rel=1e-12)


def test_inertia_note_when_inertia_is_negligible():
    res = run_scene("f10", overrides={"run.t_end": 300.0})
    (note,) = res.notes
    assert "inertia is negligible" in note and "quasi-static" in note
    ratio = float(re.search(r"is ([0-9.e+]+) times shorter", note).group(1))
    p = res.params
    # eta = 100 s, nu/k = 91 s, R/V = 50 s: the shortest other scale is R/V
    assert ratio == pytest.approx((p.R / p.V) / math.sqrt(p.m / p.k), rel=1e-2)
    assert "wall time" in note and "steps" in note
    # dry stick-slip: sqrt(m/k) = 8.6 ms against eta = 0.1 s, no note
    assert run_scene("f2", overrides={"run.t_end": 2.0}).notes == []
    est = run_scene("f10", overrides={"run.t_end": 300.0, "run.inertia_note": "estimate"})
    assert "fewer steps" in est.notes[0]

"""Every built-in scene parses to the scene its TOML file describes.

The expectations are typed from the ``*.toml`` files (and their defaults in
the schema of ``granfric/scenes/README.md``): the preset and its overrides,
the drive, the initial state, the effects, the run, the outputs, the sweep
and the phase grid.  A constant drive is compared through its effective
velocity table ``(t_i, V_i)``.
"""
from __future__ import annotations

import pytest
from _fresh import loaded_after

from granfric.model.params import preset
from granfric.scenes.builtin import builtin_scenes
from granfric.scenes.scene import (
    Effects,
    InitialSpec,
    OutputSpec,
    PhaseSpec,
    RunSpec,
    SweepSpec,
    load_scene,
)

DRY_ON = Effects(inertia=True, stick=True, stress_coupling=False)
TS = "timeseries"

#: per scene: (preset, overrides), drive table, hold_from, initial, effects, run, output, sweep, phase
EXPECTED = {
    "f1": (("dry_fit", dict(V=110e-6, k=135.0)), ((0.0, 110e-6),), None, InitialSpec(), DRY_ON,
           RunSpec(t_end=12.0, method="rk4"),
           OutputSpec(series=("t", "s", "v", "z"), plot="force_velocity"), None, None),
    "f2": (("dry", dict(V=110e-6, k=135.0)), ((0.0, 110e-6),), None, InitialSpec(), DRY_ON,
           RunSpec(t_end=10.0),
           OutputSpec(series=("t", "s", "x", "v", "z"), plot=TS,
                      analytic=("fixed_point", "k_star", "k_star_quasistatic", "F_c")), None, None),
    "f3": (("dry", dict(k=135.0)), ((0.0, 110e-6),), None, InitialSpec(), DRY_ON,
           RunSpec(t_end=12.0, method="rk4"), OutputSpec(series=("t", "v"), plot="slip_velocity"),
           SweepSpec("V", (100e-6, 200e-6, 400e-6, 600e-6, 800e-6, 1000e-6)), None),
    "f4": (("dry", dict(V=500e-6, k=5000.0)), ((0.0, 500e-6),), None, InitialSpec(), DRY_ON,
           RunSpec(t_end=1.0), OutputSpec(series=("t", "s", "z"), plot=TS, analytic=("fixed_point", "k_star")),
           None, None),
    "f5": (("dry", dict(V=50e-3, k=135.0)), ((0.0, 50e-3),), None,
           InitialSpec(state="fixed_point", dz=(-0.1e-6, -1.0e-6)), DRY_ON, RunSpec(t_end=0.5),
           OutputSpec(series=("t", "s", "v", "z"), plot=TS, analytic=("fixed_point", "k_star", "hopf_omega")),
           None, None),
    "f6": (("dry", dict(k=5000.0, V=50e-6)), ((0.0, 50e-6), (1.0, 500e-6), (2.0, 50e-6)), None,
           InitialSpec(state="fixed_point", dz=(0.0,)), DRY_ON, RunSpec(t_end=3.0),
           OutputSpec(series=("t", "s", "spring_force", "z"), plot=TS), None, None),
    "f7": (("dry", dict(k=800.0)), ((0.0, 110e-6),), None,
           InitialSpec(state="fixed_point", dz=(-0.002e-6, -0.4e-6)), DRY_ON, RunSpec(t_end=400.0),
           OutputSpec(plot="amplitude"),
           SweepSpec("V", (90e-6, 95e-6, 98e-6, 100e-6, 100.6e-6, 101.1e-6, 101.25e-6, 101.4e-6, 101.7e-6,
                           103e-6, 106e-6, 110e-6, 115e-6)), None),
    "f8": (("wet", dict(V=0.2e-6, k=110.0)), ((0.0, 0.2e-6),), None, InitialSpec(), DRY_ON,
           RunSpec(t_end=8000.0),
           OutputSpec(series=("t", "s", "v", "z"), plot=TS, plot_window=(6000.0, 8000.0),
                      analytic=("fixed_point", "k_star", "k_star_quasistatic")), None, None),
    "f9": (("wet", dict(beta=0.01, k=100.0, V=1e-6)), ((0.0, 1e-6),), None, InitialSpec(), DRY_ON,
           RunSpec(t_end=1500.0),
           OutputSpec(series=("t", "s", "x", "v", "z"), plot=TS,
                      analytic=("fixed_point", "F_c", "k_star_quasistatic")), None, None),
    "f10": (("wet", dict(V=2e-6, k=110.0)), ((0.0, 2e-6),), None, InitialSpec(), DRY_ON,
            RunSpec(t_end=1500.0), OutputSpec(series=("t", "s", "x", "v"), plot=TS,
                                              analytic=("fixed_point", "k_star")), None, None),
    "f11": (("wet", {}), ((0.0, 0.2e-6),), None, InitialSpec(),
            Effects(inertia=False, stick=True, stress_coupling=False), RunSpec(),
            OutputSpec(plot="phase_diagram"), None,
            PhaseSpec(v_min=1e-8, v_max=1e-4, k_min=1.0, k_max=1000.0, n_v=10, n_k=10, dz=(-0.002e-6,))),
    "f12": (("dry_fit", {}), ((0.0, 110e-6),), None, InitialSpec(), DRY_ON, RunSpec(),
            OutputSpec(plot="phase_diagram"), None,
            PhaseSpec(v_min=1e-5, v_max=0.1, k_min=10.0, k_max=1e4, n_v=12, n_k=12, dz=(-0.002e-6,))),
    "frelax": (("relax", dict(F_d=20.0, V=28.35e-6)), ((0.0, 28.35e-6),), 60.0,
               InitialSpec(state="fixed_point"), Effects(inertia=True, stick=True, stress_coupling=True),
               RunSpec(t_end=200.0), OutputSpec(series=("t", "spring_force", "z"), plot=TS), None, None),
}


def test_the_expectations_cover_every_builtin():
    assert sorted(EXPECTED) == sorted(name for name, _, _ in builtin_scenes())


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_builtin_scene_is_its_toml_file(name):
    (pname, overrides), table, hold, initial, effects, run, output, sweep, phase = EXPECTED[name]
    sc = load_scene(name)
    assert sc.params == preset(pname, **overrides)
    ts, vs = sc.drive.table(sc.params.V)
    assert tuple(zip(ts.tolist(), vs.tolist())) == table
    assert sc.drive.hold_from == hold
    assert sc.drive.constant == (len(table) == 1 and hold is None)
    assert sc.initial == initial
    assert sc.effects == effects
    assert sc.run == run
    assert sc.output == output
    assert sc.sweep == sweep
    assert sc.phase == phase
    expect_sim = sc.params.replace(m=0.0) if not effects.inertia else sc.params
    assert sc.sim_params == expect_sim
    assert not sc.analytic_only


def test_constant_drive_follows_params_V():
    # a constant drive is Drive(): its velocity is the run's params.V (a sweep or --set V moves it)
    f3 = load_scene("f3")
    assert f3.drive.segments == () and f3.drive.constant
    assert f3.drive.table(200e-6)[1].tolist() == [200e-6]
    fr = load_scene("frelax")
    assert fr.drive.segments == () and not fr.drive.constant


def test_builtin_module_loads_no_numerics():
    code = "from granfric.scenes.builtin import builtin_scenes, scene_text\nbuiltin_scenes(); scene_text('f2')\n"
    loaded, _ = loaded_after(code)
    assert loaded == [], f"granfric.scenes.builtin imported {loaded}"

"""One parser per TOML table: valid tables give the dataclass fields, every documented error its message."""
from __future__ import annotations

import functools

import pytest

from granfric.model.params import ParameterError, preset
from granfric.scenes.builtin import SceneError
from granfric.scenes.parse import (
    build_scene,
    check_explicit_velocity,
    check_times,
    parse_drive,
    parse_effects,
    parse_initial,
    parse_output,
    parse_params,
    parse_phase,
    parse_run,
    parse_scene,
    parse_sweep,
)
from granfric.scenes.schema import Effects, InitialSpec, OutputSpec, PhaseSpec, RunSpec, SweepSpec
from granfric.scenes.values import Table, check_tables
from granfric.simulation.drive import Drive

SRC = "my.toml"
DRY = preset("dry")


def table(name, body=None):
    return Table(SRC, name, body or {})


def fails(fn, *args, match, exc=SceneError):
    """``fn(*args)`` raises ``exc`` whose message starts with the source and matches ``match``."""
    with pytest.raises(exc, match=match) as info:
        fn(*args)
    assert str(info.value).startswith(f"{SRC}: ")


# --------------------------------------------------------------------------- tables and keys
def test_check_tables():
    check_tables({"run": {"t_end": 1.0}, "params": {"preset": "dry"}}, SRC)
    fails(check_tables, {"runs": {}}, SRC, match=r"unknown table \[runs\]; valid tables: \[scene\], \[params\]")
    fails(check_tables, {"run": 3}, SRC, match=r"\[run\] must be a table, got a int")
    fails(check_tables, {"drive": {"v": 1.0}}, SRC,
          match=r"unknown key 'v' in \[drive\]; valid keys: V, steps, hold_from")


# --------------------------------------------------------------------------- [scene]
def test_parse_scene():
    info = parse_scene(table("scene", {"description": "d", "figure": "fig:f2", "notes": "n"}), "file")
    assert (info.name, info.description, info.figure, info.notes) == ("file", "d", "fig:f2", "n")
    assert parse_scene(table("scene"), "x").figure is None
    assert parse_scene(table("scene", {"name": "given"}), "x").name == "given"
    for key in ("name", "description", "figure", "notes"):
        fails(parse_scene, table("scene", {key: 3}), "x", match=rf"\[scene\] {key} must be a string, got 3")


# --------------------------------------------------------------------------- [params]
def test_parse_params_preset_overrides_and_drive_velocity():
    assert parse_params(table("params", {"preset": "dry", "k": 300.0})) == preset("dry", k=300.0)
    assert parse_params(table("params", {"preset": "wet"}), 2e-6) == preset("wet", V=2e-6)
    assert parse_params(table("params", {"preset": "wet", "V": 2e-6}), 2e-6).V == 2e-6
    full = DRY.as_dict()
    full.pop("F_d"), full.pop("A")
    p = parse_params(table("params", full))
    assert p.F_d == 0.0 and p.A == 0.0 and p.k == DRY.k


def test_parse_params_errors():
    fails(parse_params, table("params", {"preset": "dry", "k": "stiff"}),
          match=r"\[params\] k must be a number, got 'stiff'")
    fails(parse_params, table("params", {"preset": "dry", "k": True}), match=r"\[params\] k must be a number, got True")
    fails(parse_params, table("params", {"preset": "dry", "k": float("inf")}), match=r"\[params\] k must be finite")
    fails(parse_params, table("params", {"preset": "dri"}),
          match=r"\[params\] preset = 'dri' is not valid; valid values: dry, dry_fit, wet, relax")
    fails(parse_params, table("params", {"preset": "dry", "V": 1e-4}), 2e-4,
          match=r"\[params\] V = 0.0001 conflicts with the drive velocity 0.0002 of \[drive\]; give V in one place")
    fails(parse_params, table("params", {"k": 5.0}),
          match=r"\[params\] missing parameter 'nu' \(no preset given\); give preset = one of dry, dry_fit")
    fails(parse_params, table("params", {"preset": "dry", "k": -5.0}), match=r"'k'.*not physical", exc=ParameterError)


# --------------------------------------------------------------------------- [drive]
def test_parse_drive():
    d = parse_drive(table("drive"))
    assert d.drive == Drive() and d.velocity is None and d.drive.constant
    d = parse_drive(table("drive", {"V": 3e-5, "hold_from": 60}))
    assert d.drive == Drive(hold_from=60.0) and d.velocity == 3e-5 and not d.drive.constant
    d = parse_drive(table("drive", {"steps": [[0, 1e-4], [1.0, 2e-4]]}))
    assert d.drive.segments == ((0.0, 1e-4), (1.0, 2e-4)) and d.velocity == 1e-4 and not d.drive.constant
    d = parse_drive(table("drive", {"steps": [[0.0, 1e-4]]}))    # one step: constant at params.V = V0
    assert d.drive == Drive() and d.velocity == 1e-4


@pytest.mark.parametrize("body, match", [
    ({"V": 1e-4, "steps": [[0, 1e-4]]}, r"\[drive\] give either V \(constant\) or steps, not both"),
    ({"steps": []}, r"\[drive\] steps must be a non-empty list of \[t, V\] pairs, got \[\]"),
    ({"steps": [[0, 1e-4, 3]]}, r"\[drive\] steps must be a non-empty list of \[t, V\] pairs"),
    ({"steps": [[0.5, 1e-4]]}, r"\[drive\] steps must start at t = 0, got t = 0.5"),
    ({"steps": [[0, 1e-4], [0.5, 2e-4], [0.5, 1e-4]]},
     r"\[drive\] steps times must be strictly increasing, got \[0.0, 0.5, 0.5\]"),
    ({"steps": [[0, 1e-4], [-1, 2e-4]]}, r"\[drive\] steps time must be >= 0, got -1.0"),
    ({"steps": [[0, -1e-4]]}, r"\[drive\] steps velocity must be > 0, got -0.0001"),
    ({"V": 0.0}, r"\[drive\] V must be > 0, got 0.0"),
    ({"hold_from": 0.0}, r"\[drive\] hold_from must be > 0, got 0.0"),
])
def test_parse_drive_errors(body, match):
    fails(parse_drive, table("drive", body), match=match)


# --------------------------------------------------------------------------- [initial]
def test_parse_initial():
    assert parse_initial(table("initial"), DRY) == InitialSpec(state="rest", dz=(0.0,))
    assert parse_initial(table("initial", {"state": "fixed_point"}), DRY) == InitialSpec("fixed_point", (0.0,))
    assert parse_initial(table("initial", {"state": "fixed_point", "dz": -1e-7}), DRY).dz == (-1e-7,)
    assert parse_initial(table("initial", {"state": "fixed_point", "dz": [-1e-7, -2e-7]}), DRY).dz == (-1e-7, -2e-7)
    ini = parse_initial(table("initial", {"state": "explicit", "s": 1e-4, "z": 1e-6}), DRY)
    assert ini == InitialSpec(state="explicit", dz=(0.0,), s=1e-4, v=0.0, q=(1e-6,))
    assert parse_initial(table("initial", {"state": "explicit", "s": 0, "z": 0, "v": 1e-5}), DRY).v == 1e-5


@pytest.mark.parametrize("body, match", [
    ({"state": "moving"},
     r"\[initial\] state = 'moving' is not valid; valid values: rest, steady, fixed_point, explicit"),
    ({"dz": -1e-7}, r"\[initial\] dz applies to state = \"fixed_point\" only \(state is 'rest'\)"),
    ({"state": "fixed_point", "s": 0.0},
     r"\[initial\] s applies to state = \"explicit\" only \(state is 'fixed_point'\)"),
    ({"state": "explicit", "z": 0.0}, r"\[initial\] state = \"explicit\" needs 's'"),
    ({"state": "explicit", "s": 0.0}, r"\[initial\] state = \"explicit\" needs 'z'"),
    ({"state": "explicit", "s": 0.0, "z": 1.0}, r"\[initial\] z = 1.0 m exceeds z_m = 8e-06 m; need 0 <= z <= z_m"),
    ({"state": "explicit", "s": 0.0, "z": -1e-7},
     r"\[initial\] z = -1e-07 m is below 0 m; need 0 <= z <= z_m"),
    ({"state": "explicit", "s": 0.0, "z": 0.0, "v": -1.0}, r"\[initial\] v must be >= 0"),
    ({"state": "fixed_point", "dz": -1.0},
     r"\[initial\] dz = -1.0 m puts z0 = z_c \+ dz = .* m outside \[0, z_m = 8e-06\] m"),
    ({"state": "fixed_point", "dz": []}, r"\[initial\] dz must not be empty"),
])
def test_parse_initial_errors(body, match):
    fails(parse_initial, table("initial", body), DRY, match=match)


# --------------------------------------------------------------------------- [effects]
def test_parse_effects_defaults_from_the_parameters():
    assert parse_effects(table("effects"), DRY) == Effects(inertia=True, stick=True, stress_coupling=False)
    assert parse_effects(table("effects"), preset("relax")).stress_coupling is True
    assert parse_effects(table("effects"), DRY.replace(m=0.0)).inertia is False
    assert parse_effects(table("effects", {"inertia": False, "stick": False}), DRY) == Effects(False, False, False)


def test_parse_effects_errors():
    fails(parse_effects, table("effects", {"stick": "yes"}), DRY,
          match=r"\[effects\] stick must be true or false, got 'yes'")
    fails(parse_effects, table("effects", {"inertia": True}), DRY.replace(m=0.0),
          match=r"\[effects\] inertia = true but m = 0 \(quasi-static parameters\); set \[params\] m > 0")
    fails(parse_effects, table("effects", {"stress_coupling": True}), DRY,
          match=r"\[effects\] stress_coupling = true but A = 0; set \[params\] A > 0 or stress_coupling = false")


def test_explicit_velocity_needs_inertia():
    ini = InitialSpec(state="explicit", s=0.0, v=1e-5, q=(0.0,))
    check_explicit_velocity(table("initial"), ini, Effects(True, True, False))
    fails(check_explicit_velocity, table("initial"), ini, Effects(False, True, False),
          match=r"\[initial\] v is fixed by force balance in a quasi-static scene \(inertia = false\); leave it out")


# --------------------------------------------------------------------------- [output]
def test_parse_output():
    assert parse_output(table("output"), DRY) == OutputSpec()
    out = parse_output(table("output", {"series": ["t", "v"], "plot": "timeseries", "plot_window": [1, 2.5],
                                        "analytic": ["F_c"], "summary": False}), DRY)
    assert out == OutputSpec(series=("t", "v"), summary=False, plot="timeseries", plot_window=(1.0, 2.5),
                             analytic=("F_c",))
    assert parse_output(table("output", {"plot": False}), DRY).plot is None
    assert parse_output(table("output", {"plot": ""}), DRY).plot is None
    # only analytic quantities listed: no summary by default
    assert parse_output(table("output", {"analytic": ["k_star"]}), DRY).summary is False
    assert parse_output(table("output", {"analytic": ["k_star"], "series": ["t"]}), DRY).summary is True


@pytest.mark.parametrize("body, match", [
    ({"series": "t"}, r"\[output\] series must be a list of strings, got 't'"),
    ({"series": ["t", "w"]}, r"\[output\] series = 'w' is not valid; valid values: t, s, x, spring_force, v, z, stuck"),
    ({"analytic": ["k"]}, r"\[output\] analytic = 'k' is not valid; valid values: fixed_point, k_star"),
    ({"plot": "bars"}, r"\[output\] plot = 'bars' is not valid; valid values: timeseries, force_velocity"),
    ({"summary": 1}, r"\[output\] summary must be true or false, got 1"),
    ({"plot_window": [1.0]}, r"\[output\] plot_window must be \[t_start, t_stop\] in s, got \[1.0\]"),
    ({"plot_window": [2.0, 1.0]}, r"\[output\] plot_window needs t_start < t_stop, got \[2.0, 1.0\]"),
    ({"plot_window": [-1.0, 1.0]}, r"\[output\] plot_window start must be >= 0"),
])
def test_parse_output_errors(body, match):
    fails(parse_output, table("output", body), DRY, match=match)


# --------------------------------------------------------------------------- [sweep]
def test_parse_sweep():
    assert parse_sweep(table("sweep", {"values": [1e-4, 2e-4]}), DRY, Drive()) == SweepSpec("V", (1e-4, 2e-4))
    sw = parse_sweep(table("sweep", {"param": "k", "range": [10, 1000, 3]}), DRY, Drive())
    assert sw.param == "k" and sw.values == pytest.approx((10.0, 100.0, 1000.0), rel=1e-14)
    sw = parse_sweep(table("sweep", {"param": "k", "range": [10, 30, 3], "spacing": "linear"}), DRY, Drive())
    assert sw.values == (10.0, 20.0, 30.0)
    assert parse_sweep(table("sweep", {"param": "k", "range": [10, 30, 1]}), DRY, Drive()).values == (10.0,)
    # a V sweep with a hold (no steps) is allowed
    assert parse_sweep(table("sweep", {"values": [1e-4]}), DRY, Drive(hold_from=1.0)).values == (1e-4,)


def test_parse_sweep_errors():
    steps = Drive(segments=((0.0, 1e-4), (1.0, 2e-4)))
    for body, match in [
        ({"param": "q", "values": [1]}, r"\[sweep\] param = 'q' is not valid; valid values: nu, eta, m"),
        ({"param": "k"}, r"\[sweep\] give exactly one of values = \[...\] or range = \[first, last, n\]"),
        ({"values": [1e-4], "range": [1e-4, 1e-3, 2]}, r"\[sweep\] give exactly one of values"),
        ({"values": [1e-4], "spacing": "log"}, r"\[sweep\] spacing applies to range only"),
        ({"range": [1e-4, 1e-3]}, r"\[sweep\] range must be \[first, last, n\], got \[0.0001, 0.001\]"),
        ({"range": [1e-4, 1e-3, 2.5]}, r"\[sweep\] range n must be an integer, got 2.5"),
        ({"range": [1e-4, 1e-3, 0]}, r"\[sweep\] range n must be > 0, got 0"),
        ({"range": [-1e-4, 1e-3, 3]}, r"\[sweep\] a log range needs first > 0 and last > 0"),
        ({"range": [1e-4, 1e-3, 3], "spacing": "cubic"},
         r"\[sweep\] spacing = 'cubic' is not valid; valid values: log, linear"),
        ({"values": []}, r"\[sweep\] values must not be empty"),
    ]:
        fails(parse_sweep, table("sweep", body), DRY, Drive(), match=match)
    fails(parse_sweep, table("sweep", {"param": "k", "values": [-1.0]}), DRY, Drive(),
          match=r"\[sweep\] .*'k'.*not physical", exc=ParameterError)
    fails(parse_sweep, table("sweep", {"values": [1e-4]}), DRY, steps,
          match=r"\[sweep\] param = \"V\" needs a constant drive \(the scene has \[drive\] steps\)")


# --------------------------------------------------------------------------- [phase]
BOUNDS = {"v_min": 1e-5, "v_max": 1e-3, "k_min": 10, "k_max": 1000}


def test_parse_phase():
    assert parse_phase(table("phase", BOUNDS)) == PhaseSpec(1e-5, 1e-3, 10.0, 1000.0)
    ph = parse_phase(table("phase", {**BOUNDS, "n_v": 3, "n_k": 4.0, "dz": [-1e-9, -1e-7], "periods": 20}))
    assert ph == PhaseSpec(1e-5, 1e-3, 10.0, 1000.0, n_v=3, n_k=4, dz=(-1e-9, -1e-7), periods=20.0)
    assert isinstance(ph.n_k, int)
    assert parse_phase(table("phase", {**BOUNDS, "dz": -1e-9})).dz == (-1e-9,)


@pytest.mark.parametrize("body, match", [
    ({k: v for k, v in BOUNDS.items() if k != "k_max"}, r"\[phase\] missing 'k_max'"),
    ({**BOUNDS, "v_min": 0.0}, r"\[phase\] v_min must be > 0, got 0.0"),
    ({**BOUNDS, "v_max": 1e-6}, r"\[phase\] need v_min < v_max and k_min < k_max"),
    ({**BOUNDS, "k_min": 1e4}, r"\[phase\] need v_min < v_max and k_min < k_max"),
    ({**BOUNDS, "n_v": 1}, r"\[phase\] n_v must be >= 2, got 1"),
    ({**BOUNDS, "n_k": 2.5}, r"\[phase\] n_k must be an integer, got 2.5"),
    ({**BOUNDS, "dz": [-1e-9, -1e-8, -1e-7]}, r"\[phase\] dz takes one or two perturbations"),
    ({**BOUNDS, "periods": -1}, r"\[phase\] periods must be > 0, got -1.0"),
])
def test_parse_phase_errors(body, match):
    fails(parse_phase, table("phase", body), match=match)


# --------------------------------------------------------------------------- [run]
def test_parse_run():
    assert parse_run(table("run"), needs_t_end=False) == RunSpec()
    run = parse_run(table("run", {"t_end": 5, "method": "radau", "dt": 1e-3, "rtol": 1e-10, "atol": 1e-14,
                                  "max_steps": 1e6, "n_out": 101, "inertia_note": "estimate"}), needs_t_end=True)
    assert run == RunSpec(t_end=5.0, method="radau", dt=1e-3, rtol=1e-10, atol=1e-14, max_steps=1_000_000,
                          n_out=101, inertia_note="estimate")
    assert isinstance(run.max_steps, int) and isinstance(run.n_out, int)


@pytest.mark.parametrize("body, match", [
    ({}, r"\[run\] missing 't_end' \(the duration of the run, s, > 0\)"),
    ({"t_end": 0.0}, r"\[run\] t_end must be a positive duration in s, got 0.0"),
    ({"t_end": "long"}, r"\[run\] t_end must be a number, got 'long'"),
    ({"t_end": 1, "method": "euler"}, r"\[run\] method = 'euler' is not valid; valid values: auto, rk4"),
    ({"t_end": 1, "rtol": 1.0}, r"\[run\] rtol must be < 1, got 1.0"),
    ({"t_end": 1, "rtol": 0.0}, r"\[run\] rtol must be > 0, got 0.0"),
    ({"t_end": 1, "dt": -1e-3}, r"\[run\] dt must be > 0"),
    ({"t_end": 1, "n_out": 1}, r"\[run\] n_out must be >= 2, got 1"),
    ({"t_end": 1, "max_steps": 1.5}, r"\[run\] max_steps must be an integer, got 1.5"),
    ({"t_end": 1, "inertia_note": "always"}, r"\[run\] inertia_note = 'always' is not valid; valid values: measure"),
])
def test_parse_run_errors(body, match):
    fails(parse_run, table("run", body), True, match=match)


def test_times_before_t_end():
    run = RunSpec(t_end=2.0, dt=1e-3)
    check_times(table("run"), Drive(segments=((0.0, 1e-4), (1.0, 2e-4)), hold_from=1.5),
                OutputSpec(plot_window=(1.0, 3.0)), run)
    check_times(table("run"), Drive(hold_from=5.0), OutputSpec(), RunSpec())        # no t_end: nothing to check
    for drive, output, run_, match in [
        (Drive(hold_from=2.0), OutputSpec(), run,
         r"\[drive\] hold_from = 2.0 s is not before \[run\] t_end = 2.0 s"),
        (Drive(segments=((0.0, 1e-4), (3.0, 2e-4))), OutputSpec(), run,
         r"\[drive\] step at t = 3.0 s is not before \[run\] t_end = 2.0 s"),
        (Drive(), OutputSpec(plot_window=(2.0, 3.0)), run,
         r"\[output\] plot_window starts at 2.0 s, not before \[run\] t_end = 2.0 s"),
        (Drive(), OutputSpec(), RunSpec(t_end=2.0, dt=2.0), r"\[run\] dt = 2.0 s must be smaller than t_end = 2.0 s"),
    ]:
        fails(check_times, table("run"), drive, output, run_, match=match)


# --------------------------------------------------------------------------- composed
def test_build_scene_composes_the_tables():
    raw = {"scene": {"name": "s"}, "params": {"preset": "dry"}, "drive": {"V": 2e-4},
           "initial": {"state": "fixed_point", "dz": -1e-7}, "effects": {"stick": False},
           "output": {"series": ["t", "v"]}, "run": {"t_end": 3.0}}
    sc = build_scene(raw, source=SRC, default_name="unused")
    assert sc.name == "s" and sc.source == SRC and sc.params == preset("dry", V=2e-4)
    assert sc.drive == Drive() and sc.initial.dz == (-1e-7,) and sc.effects.stick is False
    assert sc.run.t_end == 3.0 and sc.sweep is None and sc.phase is None
    # the analytic-only and phase scenes need no t_end
    assert build_scene({"params": {"preset": "dry"}, "output": {"analytic": ["F_c"]}}, source=SRC,
                       default_name="a").analytic_only
    assert build_scene({"params": {"preset": "dry"}, "phase": BOUNDS}, source=SRC, default_name="p").run.t_end is None
    build = functools.partial(build_scene, source=SRC, default_name="x")
    fails(build, {"params": {"preset": "dry"}, "phase": BOUNDS, "sweep": {"values": [1e-4]}},
          match=r"\[phase\] and \[sweep\] cannot be combined")
    # an empty [sweep] or [phase] table is still a sweep or a phase diagram, and incomplete
    fails(build, {"params": {"preset": "dry"}, "sweep": {}, "run": {"t_end": 1.0}},
          match=r"\[sweep\] give exactly one of values")
    fails(build, {"params": {"preset": "dry"}, "phase": {}}, match=r"\[phase\] missing 'v_min'")

"""From parsed TOML tables to a :class:`~granfric.scenes.schema.Scene`: one parser per table.

Each ``parse_*`` function reads one table (a :class:`~granfric.scenes.values.Table`)
and returns its part of the scene; the checks that involve two tables
(a quasi-static scene with an explicit ``v``, the times of the drive and the
plot window against ``[run] t_end``) are separate functions.
:func:`build_scene` composes them, for the paper's parameters (``[params]
preset``) and a model file's (``[params] model``) alike: the tables that
depend on the model (``[params]``, ``[initial]``, ``[output] series``,
``[sweep] param``) read its parameters and state variables.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from granfric.model.catalog import load_model
from granfric.model.params import PARAM_INFO, PRESETS, ParameterError, Params, preset
from granfric.model.spec import Model
from granfric.model.values import ModelParams
from granfric.scenes.schema import (
    ANALYTIC,
    DEFAULT_RTOL,
    INERTIA_NOTES,
    PAPER_PLOTS,
    PLOTS,
    STATES,
    TABLES,
    Effects,
    InitialSpec,
    OutputSpec,
    PhaseSpec,
    RunSpec,
    Scene,
    SweepSpec,
    paper_parameters,
    series_names,
)
from granfric.scenes.values import Table, check_tables
from granfric.simulation.drive import Drive
from granfric.simulation.methods import METHODS

__all__ = [
    "DriveTable",
    "SceneInfo",
    "build_scene",
    "check_explicit_velocity",
    "check_times",
    "parse_drive",
    "parse_effects",
    "parse_initial",
    "parse_output",
    "parse_params",
    "parse_phase",
    "parse_run",
    "parse_scene",
    "parse_sweep",
    "table_keys",
]

#: parameters a scene without a preset may leave out, with their values
UNPRESET_DEFAULTS = {"F_d": 0.0, "A": 0.0}
#: the phase-diagram axes ``[phase]`` must give
PHASE_BOUNDS = ("v_min", "v_max", "k_min", "k_max")
#: fewest grid points per phase-diagram axis
MIN_PHASE_N = 2
#: most perturbations a phase diagram takes
MAX_PHASE_DZ = 2
#: fewest output points of a run
MIN_N_OUT = 2
#: spacings of a ``[sweep] range``
SPACINGS = ("log", "linear")


@dataclass(frozen=True)
class SceneInfo:
    """The ``[scene]`` table: name, one-line description, figure label, notes."""

    name: str
    description: str
    figure: str | None
    notes: str


@dataclass(frozen=True)
class DriveTable:
    """The ``[drive]`` table: the protocol, and the velocity it imposes on ``[params] V`` (None: none)."""

    drive: Drive
    velocity: float | None


def parse_scene(t: Table, default_name: str) -> SceneInfo:
    """``[scene]``: ``name`` (default ``default_name``), ``description``, ``figure``, ``notes``."""
    figure = t.get("figure")
    return SceneInfo(
        name=t.string("name", t.get("name", default_name)),
        description=t.string("description", t.get("description", "")),
        figure=None if figure is None else t.string("figure", figure),
        notes=t.string("notes", t.get("notes", "")),
    )


def parse_drive(t: Table) -> DriveTable:
    """``[drive]``: a constant ``V`` or ``steps = [[0, V0], [t1, V1], ...]``, and ``hold_from``.

    A single step is a constant drive: the scene's drive is then ``Drive()``
    (constant at ``params.V``, which becomes ``V0``), like a drive given by ``V``.
    """
    if "V" in t and "steps" in t:
        raise t.error("[drive] give either V (constant) or steps, not both")
    segments: tuple[tuple[float, float], ...] = ()
    velocity = t.optional_number("V", positive=True)
    if "steps" in t:
        segments = _steps(t)
        velocity = segments[0][1]
    hold_from = t.optional_number("hold_from", positive=True)
    return DriveTable(drive=Drive(segments=segments if len(segments) > 1 else (), hold_from=hold_from),
                      velocity=velocity)


def _steps(t: Table) -> tuple[tuple[float, float], ...]:
    """The ``[drive] steps`` as ``(t, V)`` pairs: from t = 0, times strictly increasing, V > 0."""
    steps = t.get("steps")
    if (not isinstance(steps, list) or not steps
            or not all(isinstance(s, list) and len(s) == 2 for s in steps)):
        raise t.error(f"[drive] steps must be a non-empty list of [t, V] pairs, got {steps!r}")
    segs = tuple((t.number("steps time", ti, nonneg=True), t.number("steps velocity", vi, positive=True))
                 for ti, vi in steps)
    if segs[0][0] != 0.0:
        raise t.error(f"[drive] steps must start at t = 0, got t = {segs[0][0]!r}")
    ts = [s[0] for s in segs]
    if any(b <= a for a, b in zip(ts, ts[1:])):
        raise t.error(f"[drive] steps times must be strictly increasing, got {ts!r}")
    return segs


def parse_params(t: Table, drive_velocity: float | None = None, model: Model | None = None) -> ModelParams:
    """``[params]``: a ``preset`` plus SI overrides; ``V`` from the drive when it gives one.

    Without ``model`` (no ``[params] model``): the paper's :class:`~granfric.model.params.Params`, a preset
    of :data:`~granfric.model.params.PRESETS` or every parameter.  With ``model``: its values
    (:meth:`~granfric.model.spec.Model.values`), from its defaults, a preset of its own and the overrides.

    Raises
    ------
    SceneError
        A value that is not a number, an unknown preset, a ``V`` that
        contradicts the drive, a missing parameter (no preset).
    ParameterError
        A value outside its physical range (prefixed with the source).
    """
    body = dict(t.body)
    body.pop("model", None)
    name = body.pop("preset", None)
    values = {k: t.number(k, v) for k, v in body.items()}
    if drive_velocity is not None:
        if "V" in values and values["V"] != drive_velocity:
            raise t.error(f"[params] V = {values['V']!r} conflicts with the drive velocity "
                          f"{drive_velocity!r} of [drive]; give V in one place")
        values["V"] = drive_velocity
    try:
        if model is not None:
            return model.values(None if name is None else t.string("preset", name, tuple(model.presets)), **values)
        return _paper_params(t, name, values)
    except ParameterError as exc:
        raise ParameterError(f"{t.source}: {exc}") from None


def _paper_params(t: Table, name: str | None, values: dict[str, float]) -> Params:
    """The paper's parameters: ``preset`` (or :data:`UNPRESET_DEFAULTS`) updated with ``values``."""
    base = preset(t.string("preset", name, tuple(PRESETS))).as_dict() if name is not None else dict(UNPRESET_DEFAULTS)
    base.update(values)
    missing = [k for k in PARAM_INFO if k not in base]
    if missing:
        raise t.error(f"[params] missing parameter {missing[0]!r} (no preset given); "
                      f"give preset = one of {', '.join(PRESETS)} or all of {', '.join(PARAM_INFO)}")
    return Params(**base)


def parse_initial(t: Table, params: ModelParams) -> InitialSpec:
    """``[initial]``: ``state``, ``dz`` (fixed point) or ``s``, ``v`` and the model's state variables (explicit).

    The default state is ``"rest"`` for a model that can stick, ``"steady"`` for one that cannot (it cannot
    start at rest: its friction at ``v = 0`` is not finite).
    """
    model = params.model
    state = t.string("state", t.get("state", "rest" if model.can_stick else "steady"), STATES)
    if state == "rest" and not model.can_stick:
        raise t.error(f"[initial] state = \"rest\": model {model.name!r} cannot stick (its friction at v = 0 is "
                      "not finite); use \"steady\" or \"fixed_point\"")
    if state != "fixed_point" and "dz" in t:
        raise t.error(f"[initial] dz applies to state = \"fixed_point\" only (state is {state!r})")
    if state != "explicit":
        extra = [k for k in ("s", "v", *model.state) if k in t]
        if extra:
            raise t.error(f"[initial] {extra[0]} applies to state = \"explicit\" only (state is {state!r})")
    if state == "explicit":
        return _explicit_state(t, params)
    if state == "fixed_point":
        return InitialSpec(state=state, dz=_fixed_point_dz(t, params))
    return InitialSpec(state=state)


def _ranges(params: ModelParams) -> dict[str, tuple[str, str, float, float, str]]:
    """``{name: (lo text, hi text, lo, hi, unit)}`` of each state variable with a stated range, at ``params``."""
    import sympy as sp

    from granfric.simulation.result import state_units

    model = params.model
    units = dict(zip(model.state, state_units(model)[2:]))
    values = params.subs()
    out = {}
    for name, (lo, hi) in model.ranges.items():
        lo_e, hi_e = sp.sympify(lo), sp.sympify(hi)
        out[name] = (str(lo_e), str(hi_e), float(lo_e.subs(values)), float(hi_e.subs(values)), units[name])
    return out


def _bound(text: str, value: float) -> str:
    """A bound as written, with its value when it is not a number (``"0"``, ``"z_m = 8e-06"``)."""
    try:
        float(text)
    except ValueError:
        return f"{text} = {value:g}"
    return text


def _explicit_state(t: Table, params: ModelParams) -> InitialSpec:
    """``state = "explicit"``: ``s`` and every state variable required, each inside its range; ``v >= 0``
    (default 0)."""
    names = params.model.state
    for key in ("s", *names):
        if key not in t:
            raise t.error(f"[initial] state = \"explicit\" needs {key!r}")
    s0 = t.number("s", t.get("s"))
    q0 = tuple(t.number(name, t.get(name)) for name in names)
    for name, (lo_t, hi_t, lo, hi, unit) in _ranges(params).items():
        x = q0[names.index(name)]
        if x > hi:
            raise t.error(f"[initial] {name} = {x!r} {unit} exceeds {_bound(hi_t, hi)} {unit}; "
                          f"need {lo_t} <= {name} <= {hi_t}")
        if x < lo:
            raise t.error(f"[initial] {name} = {x!r} {unit} is below {_bound(lo_t, lo)} {unit}; "
                          f"need {lo_t} <= {name} <= {hi_t}")
    v0 = t.number("v", t.get("v", 0.0), nonneg=True)
    return InitialSpec(state="explicit", s=s0, v=v0, q=q0)


def _fixed_point_dz(t: Table, params: ModelParams) -> tuple[float, ...]:
    """``state = "fixed_point"``: the perturbations ``dz`` of the first state variable, each keeping it in its
    range."""
    from granfric.simulation.state import fixed_point_state

    dz = t.number_list("dz", t.get("dz", 0.0))
    name = params.model.state[0]
    rng = _ranges(params).get(name)
    if rng is None:
        return dz
    lo_t, hi_t, lo, hi, unit = rng
    qc = float(fixed_point_state(params)[2])
    for d in dz:
        if not lo <= qc + d <= hi:
            raise t.error(f"[initial] dz = {d!r} {unit} puts {name}0 = {name}_c + dz = {qc + d:.6g} {unit} outside "
                          f"[{_bound(lo_t, lo)}, {_bound(hi_t, hi)}] {unit}")
    return dz


def parse_effects(t: Table, params: ModelParams) -> Effects:
    """``[effects]``: ``inertia`` (default ``m > 0``), ``stick`` (true), ``stress_coupling`` (``A > 0``; only for
    a model with a parameter ``A``)."""
    values = params.as_dict()
    if "A" not in values and "stress_coupling" in t:
        raise t.error(f"[effects] stress_coupling switches the parameter A, which model {params.model.name!r} "
                      "does not have; leave it out")
    inertia = t.boolean("inertia", t.get("inertia", values["m"] > 0))
    stick = t.boolean("stick", t.get("stick", True))
    stress = t.boolean("stress_coupling", t.get("stress_coupling", values.get("A", 0.0) > 0))
    if inertia and values["m"] == 0:
        raise t.error("[effects] inertia = true but m = 0 (quasi-static parameters); "
                      "set [params] m > 0 or inertia = false")
    if stress and values["A"] == 0:
        raise t.error("[effects] stress_coupling = true but A = 0; set [params] A > 0 "
                      "or stress_coupling = false")
    return Effects(inertia=inertia, stick=stick, stress_coupling=stress)


def check_explicit_velocity(t: Table, initial: InitialSpec, effects: Effects) -> None:
    """``[initial] v`` and ``[effects] inertia = false`` exclude each other (force balance fixes v)."""
    if initial.state == "explicit" and not effects.inertia and initial.v:
        raise t.error("[initial] v is fixed by force balance in a quasi-static scene "
                      "(inertia = false); leave it out")


def parse_output(t: Table, params: ModelParams) -> OutputSpec:
    """``[output]``: ``series`` (:func:`~granfric.scenes.schema.series_names` of ``params``), ``summary``
    (default true unless only ``analytic`` is listed), ``plot``, ``plot_window``, ``analytic``.

    The plot kinds of :data:`~granfric.scenes.schema.PAPER_PLOTS` draw the paper's closed forms: refused for
    the parameters of another model.
    """
    series = t.string_list("series", t.get("series", []), series_names(params))
    analytic = t.string_list("analytic", t.get("analytic", []), ANALYTIC)
    plot = t.get("plot")
    if plot is False or plot == "":
        plot = None
    if plot is not None:
        plot = t.string("plot", plot, PLOTS)
        if plot in PAPER_PLOTS and not paper_parameters(params):
            raise t.error(f"[output] plot = {plot!r} draws the paper's model (Eqs. 2, 9), not model "
                          f"{params.model.name!r}; use \"timeseries\" or \"phase_diagram\"")
    only_analytic = "analytic" in t and "series" not in t and "plot" not in t
    summary = t.boolean("summary", t.get("summary", not only_analytic))
    window = _plot_window(t) if "plot_window" in t else None
    return OutputSpec(series=series, summary=summary, plot=plot, plot_window=window, analytic=analytic)


def _plot_window(t: Table) -> tuple[float, float]:
    """``[output] plot_window = [t_start, t_stop]`` (s), ``0 <= t_start < t_stop``."""
    w = t.get("plot_window")
    if not isinstance(w, list) or len(w) != 2:
        raise t.error(f"[output] plot_window must be [t_start, t_stop] in s, got {w!r}")
    window = (t.number("plot_window start", w[0], nonneg=True),
              t.number("plot_window stop", w[1], positive=True))
    if window[1] <= window[0]:
        raise t.error(f"[output] plot_window needs t_start < t_stop, got {w!r}")
    return window


def parse_sweep(t: Table, params: ModelParams, drive: Drive) -> SweepSpec:
    """``[sweep]``: ``param`` (a parameter of the model, default ``"V"``) and ``values`` or ``range``
    (+ ``spacing``).

    Every value is checked as a value of the parameter; a sweep of ``V``
    needs a drive without steps.
    """
    param = t.string("param", t.get("param", "V"), tuple(params.as_dict()))
    if ("values" in t) == ("range" in t):
        raise t.error("[sweep] give exactly one of values = [...] or range = [first, last, n]")
    if "values" in t:
        if "spacing" in t:
            raise t.error("[sweep] spacing applies to range only")
        values = t.number_list("values", t.get("values"))
    else:
        values = _sweep_range(t)
    for v in values:
        try:
            params.replace(**{param: v})
        except ParameterError as exc:
            raise ParameterError(f"{t.source}: [sweep] {exc}") from None
    if param == "V" and len(drive.segments) > 1:
        raise t.error("[sweep] param = \"V\" needs a constant drive (the scene has [drive] steps)")
    return SweepSpec(param=param, values=values)


def _sweep_range(t: Table) -> tuple[float, ...]:
    """``[sweep] range = [first, last, n]`` with ``spacing = "log"`` (default) or ``"linear"``."""
    rng = t.get("range")
    if not isinstance(rng, list) or len(rng) != 3:
        raise t.error(f"[sweep] range must be [first, last, n], got {rng!r}")
    a = t.number("range first", rng[0])
    b = t.number("range last", rng[1])
    n = t.integer("range n", rng[2], positive=True)
    spacing = t.string("spacing", t.get("spacing", "log"), SPACINGS)
    if spacing == "log" and (a <= 0 or b <= 0):
        raise t.error("[sweep] a log range needs first > 0 and last > 0")
    if n == 1:
        return (a,)
    if spacing == "linear":
        return tuple(a + (b - a) * i / (n - 1) for i in range(n))
    return tuple(a * (b / a) ** (i / (n - 1)) for i in range(n))


def parse_phase(t: Table) -> PhaseSpec:
    """``[phase]``: the grid ``v_min v_max k_min k_max`` (> 0), ``n_v n_k`` (>= 2), ``dz``, ``periods``."""
    for key in PHASE_BOUNDS:
        if key not in t:
            raise t.error(f"[phase] missing {key!r}")
    kw: dict[str, Any] = {key: t.number(key, t.get(key), positive=True) for key in PHASE_BOUNDS}
    if kw["v_max"] <= kw["v_min"] or kw["k_max"] <= kw["k_min"]:
        raise t.error("[phase] need v_min < v_max and k_min < k_max")
    for key in ("n_v", "n_k"):
        if key in t:
            kw[key] = t.integer(key, t.get(key), positive=True)
            if kw[key] < MIN_PHASE_N:
                raise t.error(f"[phase] {key} must be >= {MIN_PHASE_N}, got {kw[key]}")
    if "dz" in t:
        kw["dz"] = t.number_list("dz", t.get("dz"))
        if len(kw["dz"]) > MAX_PHASE_DZ:
            raise t.error("[phase] dz takes one or two perturbations")
    if "periods" in t:
        kw["periods"] = t.number("periods", t.get("periods"), positive=True)
    return PhaseSpec(**kw)


def parse_run(t: Table, needs_t_end: bool, params: ModelParams | None = None) -> RunSpec:
    """``[run]``: ``t_end`` (required when ``needs_t_end``), ``method`` and the integrator settings.

    ``inertia_note`` compares the paper's time scales (``eta``, ``nu/k``, ``R/V``): its default is
    ``"measure"`` for the paper's parameters (and without ``params``), ``"off"`` for another model, which
    refuses the other values.
    """
    if "t_end" in t:
        t_end = t.number("t_end", t.get("t_end"))
        if not t_end > 0:
            raise t.error(f"[run] t_end must be a positive duration in s, got {t_end!r}")
    elif needs_t_end:
        raise t.error("[run] missing 't_end' (the duration of the run, s, > 0)")
    else:
        t_end = None
    paper = params is None or paper_parameters(params)
    method = t.string("method", t.get("method", "auto"))
    if method not in METHODS:
        raise t.error(f"[run] method = {method!r} is not valid; valid values: {', '.join(METHODS)}")
    run = RunSpec(
        t_end=t_end,
        method=method,
        dt=t.optional_number("dt", positive=True),
        rtol=t.number("rtol", t.get("rtol", DEFAULT_RTOL), positive=True),
        atol=t.optional_number("atol", positive=True),
        max_steps=t.optional_integer("max_steps", positive=True),
        n_out=t.optional_integer("n_out", positive=True),
        inertia_note=t.string("inertia_note", t.get("inertia_note", "measure" if paper else "off"), INERTIA_NOTES),
    )
    if params is not None and not paper and run.inertia_note != "off":
        raise t.error(f"[run] inertia_note = {run.inertia_note!r} compares the paper's time scales (eta, nu/k, R/V), "
                      f"not those of model {params.model.name!r}; leave it out")
    if run.rtol >= 1:
        raise t.error(f"[run] rtol must be < 1, got {run.rtol!r}")
    if run.n_out is not None and run.n_out < MIN_N_OUT:
        raise t.error(f"[run] n_out must be >= {MIN_N_OUT}, got {run.n_out}")
    return run


def check_times(t: Table, drive: Drive, output: OutputSpec, run: RunSpec) -> None:
    """The hold, the drive steps, the plot window's start and ``dt`` all come before ``[run] t_end``."""
    t_end = run.t_end
    if t_end is None:
        return
    if drive.hold_from is not None and drive.hold_from >= t_end:
        raise t.error(f"[drive] hold_from = {drive.hold_from!r} s is not before [run] t_end = {t_end!r} s")
    late = [ti for ti, _ in drive.segments if ti >= t_end]
    if late:
        raise t.error(f"[drive] step at t = {late[0]!r} s is not before [run] t_end = {t_end!r} s")
    if output.plot_window is not None and output.plot_window[0] >= t_end:
        raise t.error(f"[output] plot_window starts at {output.plot_window[0]!r} s, "
                      f"not before [run] t_end = {t_end!r} s")
    if run.dt is not None and run.dt >= t_end:
        raise t.error(f"[run] dt = {run.dt!r} s must be smaller than t_end = {t_end!r} s")


def table_keys(model: Model | None) -> dict[str, tuple[str, ...]]:
    """The valid keys of every table: :data:`~granfric.scenes.schema.TABLES`, with a model file's own
    parameters in ``[params]`` and its own state variables in ``[initial]`` when ``model`` is given."""
    if model is None:
        return TABLES
    return {**TABLES, "params": ("preset", "model", *model.parameter_names),
            "initial": ("state", "dz", "s", "v", *model.state)}


def _model_of(raw: Mapping[str, Any], source: str) -> Model | None:
    """The model file named by ``[params] model`` (None without one)."""
    body = raw.get("params")
    if not isinstance(body, dict) or "model" not in body:
        return None
    t = Table(source, "params", body)
    return load_model(t.string("model", t.get("model")))


def build_scene(raw: Mapping[str, Any], *, source: str, default_name: str, text: str = "") -> Scene:
    """A validated :class:`Scene` from the parsed TOML tables ``raw`` (see :func:`granfric.scenes.scene.load_scene`):
    of the paper's parameters, or of the model file that ``[params] model`` names."""
    model = _model_of(raw, source)
    check_tables(raw, source, table_keys(model))
    tables = {name: Table(source, name, raw.get(name, {})) for name in
              ("scene", "params", "drive", "initial", "effects", "output", "sweep", "phase", "run")}
    info = parse_scene(tables["scene"], default_name)
    drive = parse_drive(tables["drive"])
    params = parse_params(tables["params"], drive.velocity, model)
    initial = parse_initial(tables["initial"], params)
    effects = parse_effects(tables["effects"], params)
    check_explicit_velocity(tables["initial"], initial, effects)
    output = parse_output(tables["output"], params)
    sweep = parse_sweep(tables["sweep"], params, drive.drive) if "sweep" in raw else None
    phase = parse_phase(tables["phase"]) if "phase" in raw else None
    if phase is not None and sweep is not None:
        raise tables["phase"].error("[phase] and [sweep] cannot be combined")
    needs_t_end = phase is None and bool(output.series or output.summary or output.plot is not None)
    run = parse_run(tables["run"], needs_t_end, params)
    check_times(tables["run"], drive.drive, output, run)
    return Scene(name=info.name, description=info.description, figure=info.figure, notes=info.notes,
                 source=source, params=params, drive=drive.drive, initial=initial, effects=effects,
                 run=run, output=output, sweep=sweep, phase=phase, text=text, raw=raw)

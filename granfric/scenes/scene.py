"""Declarative scenes: one TOML file describes one numerical experiment.

A *scene* states the parameters, the drive protocol, the initial state, the
effects that are switched on, the duration and the outputs wanted.  Running a
scene (:func:`run_scene`) simulates only what it asks for:

* ``[effects] inertia = false`` integrates the quasi-static 2-D system
  (state ``(s, z)``, velocity from force balance ``k s = F(z, v)``, Eq. 2);
* ``[effects] stick = false`` integrates the sliding equations (Eqs. 1-3)
  with no stick handling at all (no event location);
* ``[effects] stress_coupling = false`` drops the ``A F_ext`` term of Eq. (7)
  (the parameters used have ``A = 0``);
* a scene whose ``[output]`` asks only for ``analytic`` quantities (fixed
  point Eq. 8, ``k_star`` Eq. 9, ``k_star_quasistatic`` Eq. 10, ``F_c``
  Eq. 11, ``hopf_omega``) does no integration;
* a scene that keeps inertia although its time scale ``max(sqrt(m/k), m/nu)``
  is far (``> INERTIA_NOTE_RATIO``) below every other time scale of the run
  (``eta``, ``nu/k``, ``R/V``, the drive's step and hold times) gets a note in
  :attr:`SceneResult.notes` saying that ``m = 0`` gives the same answer
  faster, with the measured speed-up and the difference of the summaries
  (``[run] inertia_note = "measure"``, the default) or the time-scale ratio
  only (``"estimate"``).

The built-in scenes (``granfric/scenes/*.toml``) reproduce the figures of the
paper and are named after their LaTeX labels (``f1`` ... ``f12``,
``frelax``); ``granfric scenes`` lists them, ``granfric scenes --show f2``
prints one so that it can be copied and edited.

Schema
------
All values are SI (kg, m, s, N).  Unknown tables or keys are errors that name
the key and list the valid ones.

``[scene]``
    ``name`` (str; default: the file name), ``description`` (str, one line),
    ``figure`` (str, the paper's LaTeX label, e.g. ``"fig:f2"``), ``notes``
    (str, free text: where the numbers come from, choices made).
``[params]``
    ``preset`` (``"dry"``, ``"dry_fit"``, ``"wet"``, ``"relax"``) plus any
    parameter overrides (``nu eta m R z_m beta k V F_d A``).  Without a preset
    every parameter except ``F_d`` and ``A`` (default 0) must be given.
``[drive]`` (optional; default: constant ``V`` of ``[params]``)
    ``V`` (constant drive velocity; the same as ``[params] V``) **or**
    ``steps = [[t0, V0], [t1, V1], ...]`` (piecewise-constant drive velocity,
    ``t0 = 0``, times increasing, ``V > 0``; ``[params] V`` becomes ``V0``),
    and optionally ``hold_from = t``: from time ``t`` on the plate is held at
    rest with the applied stress kept constant (the experiment of
    ``fig:frelax``).
``[initial]`` (optional; default ``state = "rest"``)
    ``state = "rest"``: at rest and compacted, ``s = v = z = 0``;
    ``state = "fixed_point"``: the steady-sliding fixed point (Eq. 8) with
    ``z0 = z_c + dz``; ``dz`` is a number or a list of numbers (one run per
    value; the paper's ``z_0 = z_c - epsilon`` is ``dz = -epsilon``);
    ``state = "explicit"``: ``s`` and ``z`` (and ``v >= 0``, default 0).
``[effects]`` (optional; defaults from the parameters)
    ``inertia`` (default ``m > 0``), ``stick`` (default true),
    ``stress_coupling`` (default ``A > 0``).  Switching an effect on that the
    parameters cannot carry (``inertia = true`` with ``m = 0``) is an error.
``[run]``
    ``t_end`` (required unless the scene is analytic-only or a phase
    diagram; > 0), ``method`` (``"auto"`` default, or a method of
    :func:`granfric.simulate`), ``dt`` (fixed step, > 0), ``rtol`` (0 < rtol <
    1, default 1e-8), ``atol`` (> 0), ``max_steps`` (int > 0), ``n_out``
    (output points, int >= 2), ``inertia_note`` (``"measure"``,
    ``"estimate"`` or ``"off"``).
``[output]``
    ``series`` (subset of ``t s x spring_force v z stuck``: the time series
    kept and written by ``--csv``), ``summary`` (bool; default true unless the
    table lists ``analytic`` only), ``plot`` (a plot kind: ``"timeseries"``,
    ``"force_velocity"``, ``"slip_velocity"``, ``"amplitude"``,
    ``"phase_diagram"``), ``plot_window`` (``[t_start, t_stop]``, s: the
    time range drawn by time-series plots), ``analytic`` (subset of ``fixed_point k_star
    k_star_quasistatic F_c hopf_omega``).
``[sweep]`` (optional: one run per value of one parameter)
    ``param`` (a parameter name, default ``"V"``) and either ``values`` (list)
    or ``range = [first, last, n]`` with ``spacing = "log"`` (default) or
    ``"linear"``.  Combined with a list of ``dz``, every pair is run.
``[phase]`` (optional: a simulated phase diagram, :func:`granfric.phase_diagram`)
    ``v_min v_max k_min k_max`` (> 0), ``n_v n_k`` (grid size, int >= 2),
    ``dz`` (one or two perturbations of ``z`` at the fixed point, the
    perturbation-dependence test of ``fig:f7``), ``periods`` (integration
    length in units of the slowest time scale of each point).

Example::

    [scene]
    name = "my_run"
    description = "dry stick-slip at a stiffer spring"
    [params]
    preset = "dry"
    k = 300.0
    [run]
    t_end = 10.0
    [output]
    series = ["s", "v", "z"]
    plot = "timeseries"
"""
from __future__ import annotations

import math
import time
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from granfric._io import to_jsonable
from granfric.analysis import numeric as _numeric
from granfric.model.params import PARAM_INFO, PRESETS, ParameterError, Params, preset
from granfric.scenes.builtin import SCENE_DIR, SceneError, builtin_scenes, resolve_scene, scene_text
from granfric.simulation.methods import METHODS
from granfric.simulation.timescales import inertia_ratio, time_scales

__all__ = [
    "SCENE_DIR",
    "Scene",
    "SceneError",
    "SceneResult",
    "SceneRun",
    "builtin_scenes",
    "load_scene",
    "run_scene",
    "scene_text",
]

#: inertia is reported as negligible when its time scale is this many times
#: shorter than every other time scale of the run
INERTIA_NOTE_RATIO = 100.0

SERIES = ("t", "s", "x", "spring_force", "v", "z", "stuck")
ANALYTIC = ("fixed_point", "k_star", "k_star_quasistatic", "F_c", "hopf_omega")
PLOTS = ("timeseries", "force_velocity", "slip_velocity", "amplitude", "phase_diagram")
STATES = ("rest", "fixed_point", "explicit")
INERTIA_NOTES = ("measure", "estimate", "off")

_TABLES: dict[str, tuple[str, ...]] = {
    "scene": ("name", "description", "figure", "notes"),
    "params": ("preset",) + tuple(PARAM_INFO),
    "drive": ("V", "steps", "hold_from"),
    "initial": ("state", "dz", "s", "v", "z"),
    "effects": ("inertia", "stick", "stress_coupling"),
    "run": ("t_end", "method", "dt", "rtol", "atol", "max_steps", "n_out", "inertia_note"),
    "output": ("series", "summary", "plot", "plot_window", "analytic"),
    "sweep": ("param", "values", "range", "spacing"),
    "phase": ("v_min", "v_max", "k_min", "k_max", "n_v", "n_k", "dz", "periods"),
}


# ---------------------------------------------------------------------------
# the scene description
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class DriveSpec:
    """Drive protocol: piecewise-constant velocity, optional hold.

    ``segments`` are ``(t_i, V_i)`` pairs: velocity ``V_i`` from ``t_i`` on.
    """

    segments: tuple[tuple[float, float], ...]
    hold_from: float | None = None

    @property
    def constant(self) -> bool:
        return len(self.segments) == 1 and self.hold_from is None


@dataclass(frozen=True)
class InitialSpec:
    """Initial state: ``rest``, ``fixed_point`` (+ ``dz`` list) or ``explicit``."""

    state: str = "rest"
    dz: tuple[float, ...] = (0.0,)
    s: float | None = None
    v: float | None = None
    z: float | None = None


@dataclass(frozen=True)
class Effects:
    """Which physical effects the run includes."""

    inertia: bool
    stick: bool
    stress_coupling: bool


@dataclass(frozen=True)
class RunSpec:
    t_end: float | None = None
    method: str = "auto"
    dt: float | None = None
    rtol: float = 1e-8
    atol: float | None = None
    max_steps: int | None = None
    n_out: int | None = None
    inertia_note: str = "measure"


@dataclass(frozen=True)
class OutputSpec:
    series: tuple[str, ...] = ()
    summary: bool = True
    plot: str | None = None
    plot_window: tuple[float, float] | None = None
    analytic: tuple[str, ...] = ()


@dataclass(frozen=True)
class SweepSpec:
    param: str
    values: tuple[float, ...]


@dataclass(frozen=True)
class PhaseSpec:
    v_min: float
    v_max: float
    k_min: float
    k_max: float
    n_v: int = 12
    n_k: int = 12
    dz: tuple[float, ...] = (-0.002e-6,)
    periods: float | None = None


@dataclass(frozen=True)
class Scene:
    """A validated scene (see the module docstring for the TOML schema).

    Attributes
    ----------
    params : Params
        Parameters as written (preset + overrides, ``V`` from the drive).
    sim_params : Params
        The parameters actually integrated: ``m = 0`` when inertia is off and
        ``A = 0`` when the stress coupling of Eq. (7) is off.
    """

    name: str
    description: str
    figure: str | None
    notes: str
    source: str
    params: Params
    drive: DriveSpec
    initial: InitialSpec
    effects: Effects
    run: RunSpec
    output: OutputSpec
    sweep: SweepSpec | None = None
    phase: PhaseSpec | None = None
    text: str = field(default="", repr=False, compare=False)
    raw: Mapping[str, Any] = field(default_factory=dict, repr=False, compare=False, hash=False)

    @property
    def sim_params(self) -> Params:
        changes = {}
        if not self.effects.inertia and self.params.m != 0.0:
            changes["m"] = 0.0
        if not self.effects.stress_coupling and self.params.A != 0.0:
            changes["A"] = 0.0
        return self.params.replace(**changes) if changes else self.params

    @property
    def analytic_only(self) -> bool:
        """True when the scene asks for nothing that needs an integration."""
        o = self.output
        return (self.phase is None and not o.series and not o.summary and o.plot is None)


# ---------------------------------------------------------------------------
# loading and validation
# ---------------------------------------------------------------------------
def load_scene(path_or_name: str | Path) -> Scene:
    """Load and validate a scene.

    Parameters
    ----------
    path_or_name : str or Path
        A built-in scene name (``"f2"``, also ``"fig:f2"``) or the path of a
        TOML file.

    Raises
    ------
    SceneError
        TOML syntax error (with line and column), unknown table or key (named,
        with the valid keys), missing or wrongly typed value, non-positive
        duration.
    ParameterError
        A parameter value outside its physical range.
    """
    path, source = resolve_scene(path_or_name)
    text = path.read_text(encoding="utf-8")
    return scene_from_text(text, source=source, default_name=path.stem)


def scene_from_text(text: str, *, source: str = "<string>", default_name: str = "scene") -> Scene:
    """Parse and validate a scene from TOML text (see :func:`load_scene`)."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{source}: TOML syntax error: {exc}") from None
    return _build(raw, source=source, default_name=default_name, text=text)


def _err(source: str, msg: str) -> SceneError:
    return SceneError(f"{source}: {msg}")


def _check_keys(raw: Mapping[str, Any], source: str) -> None:
    for table, body in raw.items():
        if table not in _TABLES:
            raise _err(source, f"unknown table [{table}]; valid tables: "
                       + ", ".join(f"[{t}]" for t in _TABLES))
        if not isinstance(body, dict):
            raise _err(source, f"[{table}] must be a table, got a {type(body).__name__}")
        for key in body:
            if key not in _TABLES[table]:
                raise _err(source, f"unknown key {key!r} in [{table}]; valid keys: "
                           + ", ".join(_TABLES[table]))


def _num(source, table, key, val, *, positive=False, nonneg=False, integer=False) -> float:
    where = f"[{table}] {key}"
    if isinstance(val, bool) or not isinstance(val, (int, float)):
        raise _err(source, f"{where} must be a number, got {val!r}")
    if integer:
        if not isinstance(val, int) and not float(val).is_integer():
            raise _err(source, f"{where} must be an integer, got {val!r}")
        val = int(val)
    else:
        val = float(val)
    if not math.isfinite(val):
        raise _err(source, f"{where} must be finite, got {val!r}")
    if positive and not val > 0:
        raise _err(source, f"{where} must be > 0, got {val!r}")
    if nonneg and not val >= 0:
        raise _err(source, f"{where} must be >= 0, got {val!r}")
    return val


def _bool(source, table, key, val) -> bool:
    if not isinstance(val, bool):
        raise _err(source, f"[{table}] {key} must be true or false, got {val!r}")
    return val


def _str(source, table, key, val, choices=None) -> str:
    if not isinstance(val, str):
        raise _err(source, f"[{table}] {key} must be a string, got {val!r}")
    if choices is not None and val not in choices:
        raise _err(source, f"[{table}] {key} = {val!r} is not valid; valid values: {', '.join(choices)}")
    return val


def _num_list(source, table, key, val, **kw) -> tuple[float, ...]:
    items = val if isinstance(val, list) else [val]
    if not items:
        raise _err(source, f"[{table}] {key} must not be empty")
    return tuple(_num(source, table, key, x, **kw) for x in items)


def _str_list(source, table, key, val, choices) -> tuple[str, ...]:
    if not isinstance(val, list):
        raise _err(source, f"[{table}] {key} must be a list of strings, got {val!r}")
    return tuple(_str(source, table, key, x, choices) for x in val)


def _build(raw: dict, *, source: str, default_name: str, text: str) -> Scene:
    _check_keys(raw, source)
    sc = raw.get("scene", {})
    name = _str(source, "scene", "name", sc.get("name", default_name))
    description = _str(source, "scene", "description", sc.get("description", ""))
    figure = sc.get("figure")
    if figure is not None:
        figure = _str(source, "scene", "figure", figure)
    notes = _str(source, "scene", "notes", sc.get("notes", ""))

    # -- parameters -----------------------------------------------------------
    praw = dict(raw.get("params", {}))
    pname = praw.pop("preset", None)
    values = {k: _num(source, "params", k, v) for k, v in praw.items()}
    if pname is not None:
        pname = _str(source, "params", "preset", pname, tuple(PRESETS))
        base = preset(pname).as_dict()
    else:
        base = {"F_d": 0.0, "A": 0.0}
    base.update(values)

    # -- drive -----------------------------------------------------------------
    draw = raw.get("drive", {})
    hold_from = None
    if "V" in draw and "steps" in draw:
        raise _err(source, "[drive] give either V (constant) or steps, not both")
    if "steps" in draw:
        steps = draw["steps"]
        if (not isinstance(steps, list) or not steps
                or not all(isinstance(s, list) and len(s) == 2 for s in steps)):
            raise _err(source, "[drive] steps must be a non-empty list of [t, V] pairs, "
                       f"got {steps!r}")
        segs = tuple((_num(source, "drive", "steps time", t, nonneg=True),
                      _num(source, "drive", "steps velocity", v, positive=True)) for t, v in steps)
        if segs[0][0] != 0.0:
            raise _err(source, f"[drive] steps must start at t = 0, got t = {segs[0][0]!r}")
        ts = [s[0] for s in segs]
        if any(b <= a for a, b in zip(ts, ts[1:])):
            raise _err(source, f"[drive] steps times must be strictly increasing, got {ts!r}")
        v0 = segs[0][1]
    else:
        v0 = None
        if "V" in draw:
            v0 = _num(source, "drive", "V", draw["V"], positive=True)
        segs = None
    if v0 is not None:
        if "V" in values and values["V"] != v0:
            raise _err(source, f"[params] V = {values['V']!r} conflicts with the drive velocity "
                       f"{v0!r} of [drive]; give V in one place")
        base["V"] = v0
    missing = [k for k in PARAM_INFO if k not in base]
    if missing:
        raise _err(source, f"[params] missing parameter {missing[0]!r} (no preset given); "
                   f"give preset = one of {', '.join(PRESETS)} or all of {', '.join(PARAM_INFO)}")
    try:
        params = Params(**base)
    except ParameterError as exc:
        raise ParameterError(f"{source}: {exc}") from None
    if segs is None:
        segs = ((0.0, params.V),)
    if "hold_from" in draw:
        hold_from = _num(source, "drive", "hold_from", draw["hold_from"], positive=True)
    drive = DriveSpec(segments=segs, hold_from=hold_from)

    # -- initial state -----------------------------------------------------------
    iraw = raw.get("initial", {})
    state = _str(source, "initial", "state", iraw.get("state", "rest"), STATES)
    if state != "fixed_point" and "dz" in iraw:
        raise _err(source, f"[initial] dz applies to state = \"fixed_point\" only (state is {state!r})")
    if state != "explicit":
        extra = [k for k in ("s", "v", "z") if k in iraw]
        if extra:
            raise _err(source, f"[initial] {extra[0]} applies to state = \"explicit\" only "
                       f"(state is {state!r})")
    dz = _num_list(source, "initial", "dz", iraw.get("dz", 0.0)) if state == "fixed_point" else (0.0,)
    s0 = v0_ = z0 = None
    if state == "explicit":
        for key in ("s", "z"):
            if key not in iraw:
                raise _err(source, f"[initial] state = \"explicit\" needs {key!r}")
        s0 = _num(source, "initial", "s", iraw["s"])
        z0 = _num(source, "initial", "z", iraw["z"], nonneg=True)
        if z0 > params.z_m:
            raise _err(source, f"[initial] z = {z0!r} m exceeds z_m = {params.z_m!r} m; need 0 <= z <= z_m")
        v0_ = _num(source, "initial", "v", iraw.get("v", 0.0), nonneg=True)
    if state == "fixed_point":
        from granfric.simulation.integrate import fixed_point_state
        zc = float(fixed_point_state(params)[2])
        for d in dz:
            if not 0.0 <= zc + d <= params.z_m:
                raise _err(source, f"[initial] dz = {d!r} m puts z0 = z_c + dz = {zc + d:.6g} m outside "
                           f"[0, z_m = {params.z_m:g}] m")
    initial = InitialSpec(state=state, dz=dz, s=s0, v=v0_, z=z0)

    # -- effects -------------------------------------------------------------------
    eraw = raw.get("effects", {})
    inertia = _bool(source, "effects", "inertia", eraw.get("inertia", params.m > 0))
    stick = _bool(source, "effects", "stick", eraw.get("stick", True))
    stress = _bool(source, "effects", "stress_coupling", eraw.get("stress_coupling", params.A > 0))
    if inertia and params.m == 0:
        raise _err(source, "[effects] inertia = true but m = 0 (quasi-static parameters); "
                   "set [params] m > 0 or inertia = false")
    if stress and params.A == 0:
        raise _err(source, "[effects] stress_coupling = true but A = 0; set [params] A > 0 "
                   "or stress_coupling = false")
    if state == "explicit" and not inertia and v0_:
        raise _err(source, "[initial] v is fixed by force balance in a quasi-static scene "
                   "(inertia = false); leave it out")
    effects = Effects(inertia=inertia, stick=stick, stress_coupling=stress)

    # -- output --------------------------------------------------------------------------
    oraw = raw.get("output", {})
    series = _str_list(source, "output", "series", oraw.get("series", []), SERIES)
    analytic = _str_list(source, "output", "analytic", oraw.get("analytic", []), ANALYTIC)
    plot = oraw.get("plot")
    if plot is False or plot == "":
        plot = None
    if plot is not None:
        plot = _str(source, "output", "plot", plot, PLOTS)
    only_analytic = "analytic" in oraw and "series" not in oraw and "plot" not in oraw
    summary = _bool(source, "output", "summary", oraw.get("summary", not only_analytic))
    window = None
    if "plot_window" in oraw:
        w = oraw["plot_window"]
        if not isinstance(w, list) or len(w) != 2:
            raise _err(source, f"[output] plot_window must be [t_start, t_stop] in s, got {w!r}")
        window = (_num(source, "output", "plot_window start", w[0], nonneg=True),
                  _num(source, "output", "plot_window stop", w[1], positive=True))
        if window[1] <= window[0]:
            raise _err(source, f"[output] plot_window needs t_start < t_stop, got {w!r}")
    output = OutputSpec(series=series, summary=summary, plot=plot, plot_window=window,
                        analytic=analytic)

    # -- sweep / phase ----------------------------------------------------------------------
    sweep = None
    if "sweep" in raw:
        sw = raw["sweep"]
        param = _str(source, "sweep", "param", sw.get("param", "V"), tuple(PARAM_INFO))
        if ("values" in sw) == ("range" in sw):
            raise _err(source, "[sweep] give exactly one of values = [...] or range = [first, last, n]")
        if "values" in sw:
            if "spacing" in sw:
                raise _err(source, "[sweep] spacing applies to range only")
            vals = _num_list(source, "sweep", "values", sw["values"])
        else:
            rng = sw["range"]
            if not isinstance(rng, list) or len(rng) != 3:
                raise _err(source, f"[sweep] range must be [first, last, n], got {rng!r}")
            a = _num(source, "sweep", "range first", rng[0])
            b = _num(source, "sweep", "range last", rng[1])
            n = _num(source, "sweep", "range n", rng[2], positive=True, integer=True)
            spacing = _str(source, "sweep", "spacing", sw.get("spacing", "log"), ("log", "linear"))
            if spacing == "log":
                if a <= 0 or b <= 0:
                    raise _err(source, "[sweep] a log range needs first > 0 and last > 0")
                vals = tuple(a * (b / a) ** (i / (n - 1)) for i in range(n)) if n > 1 else (a,)
            else:
                vals = tuple(a + (b - a) * i / (n - 1) for i in range(n)) if n > 1 else (a,)
        for v in vals:  # validate every value as a parameter
            try:
                params.replace(**{param: v})
            except ParameterError as exc:
                raise ParameterError(f"{source}: [sweep] {exc}") from None
        if param == "V" and not drive.constant and len(drive.segments) > 1:
            raise _err(source, "[sweep] param = \"V\" needs a constant drive (the scene has [drive] steps)")
        sweep = SweepSpec(param=param, values=vals)

    phase = None
    if "phase" in raw:
        ph = raw["phase"]
        for key in ("v_min", "v_max", "k_min", "k_max"):
            if key not in ph:
                raise _err(source, f"[phase] missing {key!r}")
        kw = {key: _num(source, "phase", key, ph[key], positive=True)
              for key in ("v_min", "v_max", "k_min", "k_max")}
        if kw["v_max"] <= kw["v_min"] or kw["k_max"] <= kw["k_min"]:
            raise _err(source, "[phase] need v_min < v_max and k_min < k_max")
        for key in ("n_v", "n_k"):
            if key in ph:
                kw[key] = _num(source, "phase", key, ph[key], integer=True, positive=True)
                if kw[key] < 2:
                    raise _err(source, f"[phase] {key} must be >= 2, got {kw[key]}")
        if "dz" in ph:
            kw["dz"] = _num_list(source, "phase", "dz", ph["dz"])
            if len(kw["dz"]) > 2:
                raise _err(source, "[phase] dz takes one or two perturbations")
        if "periods" in ph:
            kw["periods"] = _num(source, "phase", "periods", ph["periods"], positive=True)
        phase = PhaseSpec(**kw)
        if sweep is not None:
            raise _err(source, "[phase] and [sweep] cannot be combined")

    # -- run ----------------------------------------------------------------------------------
    rraw = raw.get("run", {})
    needs_t_end = phase is None and not (not series and not summary and plot is None)
    if "t_end" in rraw:
        t_end = _num(source, "run", "t_end", rraw["t_end"])
        if not t_end > 0:
            raise _err(source, f"[run] t_end must be a positive duration in s, got {t_end!r}")
    elif needs_t_end:
        raise _err(source, "[run] missing 't_end' (the duration of the run, s, > 0)")
    else:
        t_end = None
    method = _str(source, "run", "method", rraw.get("method", "auto"))
    if method not in METHODS:
        raise _err(source, f"[run] method = {method!r} is not valid; valid values: {', '.join(METHODS)}")
    run = RunSpec(
        t_end=t_end,
        method=method,
        dt=_num(source, "run", "dt", rraw["dt"], positive=True) if "dt" in rraw else None,
        rtol=_num(source, "run", "rtol", rraw.get("rtol", 1e-8), positive=True),
        atol=_num(source, "run", "atol", rraw["atol"], positive=True) if "atol" in rraw else None,
        max_steps=(_num(source, "run", "max_steps", rraw["max_steps"], positive=True, integer=True)
                   if "max_steps" in rraw else None),
        n_out=(_num(source, "run", "n_out", rraw["n_out"], positive=True, integer=True)
               if "n_out" in rraw else None),
        inertia_note=_str(source, "run", "inertia_note", rraw.get("inertia_note", "measure"),
                          INERTIA_NOTES),
    )
    if run.rtol >= 1:
        raise _err(source, f"[run] rtol must be < 1, got {run.rtol!r}")
    if run.n_out is not None and run.n_out < 2:
        raise _err(source, f"[run] n_out must be >= 2, got {run.n_out}")
    if t_end is not None:
        if hold_from is not None and hold_from >= t_end:
            raise _err(source, f"[drive] hold_from = {hold_from!r} s is not before [run] t_end = {t_end!r} s")
        late = [t for t, _ in drive.segments if t >= t_end]
        if late:
            raise _err(source, f"[drive] step at t = {late[0]!r} s is not before [run] t_end = {t_end!r} s")
        if output.plot_window is not None and output.plot_window[0] >= t_end:
            raise _err(source, f"[output] plot_window starts at {output.plot_window[0]!r} s, "
                       f"not before [run] t_end = {t_end!r} s")
        if run.dt is not None and run.dt >= t_end:
            raise _err(source, f"[run] dt = {run.dt!r} s must be smaller than t_end = {t_end!r} s")

    return Scene(name=name, description=description, figure=figure, notes=notes, source=source,
                 params=params, drive=drive, initial=initial, effects=effects, run=run,
                 output=output, sweep=sweep, phase=phase, text=text, raw=raw)


def with_overrides(scene: Scene, overrides: Mapping[str, Any] | None) -> Scene:
    """A copy of ``scene`` with overrides applied and re-validated.

    Keys are parameter names (``"k"``, ``"V"``, ...; SI) or ``"table.key"``
    for any other scene value (``"run.t_end"``, ``"initial.dz"``).  Overriding
    ``V`` also sets a constant drive's velocity.
    """
    if not overrides:
        return scene
    raw = {t: dict(body) for t, body in scene.raw.items()}
    for key, val in overrides.items():
        if "." in key:
            table, _, sub = key.partition(".")
            raw.setdefault(table, {})[sub] = val
            continue
        if key not in PARAM_INFO:
            raise ParameterError(f"unknown parameter {key!r}; valid parameters: {', '.join(PARAM_INFO)}"
                                 " (or table.key for a scene value, e.g. run.t_end)")
        if key == "V" and "steps" in raw.get("drive", {}):
            raise SceneError(f"{scene.source}: V cannot be overridden in a scene with [drive] steps")
        if key == "V" and "V" in raw.get("drive", {}):
            raw["drive"].pop("V")
        raw.setdefault("params", {})[key] = val
    return _build(raw, source=scene.source, default_name=scene.name, text=scene.text)


# ---------------------------------------------------------------------------
# running
# ---------------------------------------------------------------------------
@dataclass
class SceneRun:
    """One integration of a scene: the label of its variant and its result."""

    label: str
    params: Params
    dz: float | None
    sweep_value: float | None
    result: Any  # granfric.simulation.integrate.SimResult
    summary: dict | None
    wall_time: float


@dataclass
class SceneResult:
    """The outcome of :func:`run_scene`.

    Attributes
    ----------
    scene : Scene
    params : Params
        Parameters integrated (``Scene.sim_params``).
    runs : list of SceneRun
        One per (sweep value, dz) pair; empty for analytic-only and phase scenes.
    analytic : dict
        Requested analytic quantities (SI; ``None`` where undefined).
    phase : PhaseDiagram or None
    notes : list of str
        Remarks, e.g. that inertia could be dropped.
    integrated : bool
        False when no integration was done (analytic-only scene).
    """

    scene: Scene
    params: Params
    method: str
    runs: list[SceneRun] = field(default_factory=list)
    analytic: dict = field(default_factory=dict)
    phase: Any = None
    notes: list[str] = field(default_factory=list)
    wall_time: float = 0.0

    @property
    def integrated(self) -> bool:
        return bool(self.runs) or self.phase is not None

    @property
    def summary(self) -> dict | None:
        """The summary of the first run (the scene's main run)."""
        return self.runs[0].summary if self.runs else None

    @property
    def result(self):
        """The :class:`SimResult` of the first run."""
        return self.runs[0].result if self.runs else None

    def to_json(self) -> dict:
        """The JSON contract of ``granfric simulate --json`` (SI, ``None`` for undefined)."""
        first = self.runs[0] if self.runs else None
        out = {
            "scene": self.scene.name,
            "params": self.params.as_dict(),
            "method": self.method,
            "stats": _stats(first) if first else None,
            "summary": first.summary if first else None,
        }
        if len(self.runs) > 1:
            out["runs"] = [
                {"label": r.label, "dz": r.dz, "sweep_value": r.sweep_value,
                 "params": r.params.as_dict(), "stats": _stats(r), "summary": r.summary}
                for r in self.runs
            ]
        if self.scene.sweep is not None:
            out["sweep_param"] = self.scene.sweep.param
        if self.analytic:
            out["analytic"] = self.analytic
        if self.phase is not None:
            out["phase"] = self.phase.to_json()
        out["notes"] = list(self.notes)
        out["wall_time"] = self.wall_time
        return to_jsonable(out)


def _stats(run: SceneRun) -> dict:
    st = dict(getattr(run.result, "stats", {}) or {})
    st["wall_time"] = run.wall_time
    return st


def analytic_values(params: Params, names: Sequence[str]) -> dict:
    """The analytic quantities ``names`` (subset of :data:`ANALYTIC`) at ``params``."""
    num = _numeric
    out: dict[str, Any] = {}
    for name in names:
        if name == "fixed_point":
            fp = num.fixed_point(params)
            out[name] = {k: float(fp[k]) for k in ("s", "v", "z")}
        elif name == "k_star":
            out[name] = None if params.m == 0 else _finite(num.k_star(params))
        elif name == "k_star_quasistatic":
            out[name] = _finite(num.k_star_quasistatic(params))
        elif name == "F_c":
            out[name] = _finite(num.steady_friction(params))
        elif name == "hopf_omega":
            out[name] = None if params.m == 0 else _finite(num.hopf_omega(params))
    return out


def _finite(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def initial_state(scene: Scene, params: Params, dz: float | None):
    """The initial state ``(s, v, z)`` of a run (``v`` ignored when quasi-static)."""
    ini = scene.initial
    if ini.state == "rest":
        return (0.0, 0.0, 0.0)
    if ini.state == "explicit":
        return (ini.s, ini.v or 0.0, ini.z)
    from granfric.simulation.integrate import fixed_point_state
    y = fixed_point_state(params, dz=dz or 0.0)
    return tuple(float(c) for c in y)


def make_drive(scene: Scene, params: Params):
    """The :class:`granfric.simulation.integrate.Drive` of a scene, or None for a constant drive."""
    d = scene.drive
    if d.constant:
        return None
    from granfric.simulation.integrate import Drive
    segs = d.segments
    if len(segs) == 1:
        segs = ((0.0, params.V),)
    return Drive(segments=segs, hold_from=d.hold_from)


def _sim_kwargs(scene: Scene, method: str | None) -> dict:
    r = scene.run
    kw = {"method": method or r.method, "rtol": r.rtol}
    for key in ("dt", "atol", "max_steps", "n_out"):
        val = getattr(r, key)
        if val is not None:
            kw[key] = val
    return kw


def _simulate(scene: Scene, params: Params, dz: float | None, method: str | None, *, inertia=None,
              n_out: int | None = None):
    from granfric.simulation import integrate as _integrate
    inertia = scene.effects.inertia if inertia is None else inertia
    p = params if inertia else (params.replace(m=0.0) if params.m else params)
    y0 = initial_state(scene, p, dz)
    kw = _sim_kwargs(scene, method)
    if n_out is not None:
        kw["n_out"] = n_out
    t0 = time.perf_counter()
    res = _integrate.simulate(
        p, scene.run.t_end, y0=y0, drive=make_drive(scene, p), inertia=inertia,
        stick=scene.effects.stick, **kw,
    )
    return res, time.perf_counter() - t0


def _summarize(res) -> dict:
    from granfric.simulation.summary import summarize
    return summarize(res)


def run_scene(scene: Scene | str | Path, overrides: Mapping[str, Any] | None = None,
              method: str | None = None, *, progress: bool | None = None) -> SceneResult:
    """Run a scene, simulating only what it asks for.

    Parameters
    ----------
    scene : Scene, str or Path
        A loaded scene, a built-in name or a path.
    overrides : mapping, optional
        Parameter overrides (SI) and ``"table.key"`` scene overrides, see
        :func:`with_overrides`.
    method : str, optional
        Integration method, overriding ``[run] method``.
    progress : bool, optional
        Progress bar for phase diagrams (default: only on a terminal).

    Returns
    -------
    SceneResult
    """
    t_start = time.perf_counter()
    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    scene = with_overrides(scene, overrides)
    params = scene.sim_params
    res = SceneResult(scene=scene, params=params, method=method or scene.run.method)
    if scene.output.analytic:
        res.analytic = analytic_values(params, scene.output.analytic)

    if scene.phase is not None:
        from granfric.scenes.phase import phase_diagram
        ph = scene.phase
        curve_params = scene.params if scene.effects.stress_coupling else scene.params.replace(A=0.0)
        res.phase = phase_diagram(
            curve_params, v_range=(ph.v_min, ph.v_max, ph.n_v), k_range=(ph.k_min, ph.k_max, ph.n_k),
            dz=ph.dz, periods=ph.periods, t_end=scene.run.t_end, inertia=scene.effects.inertia,
            method=method or scene.run.method, stick=scene.effects.stick, progress=progress,
        )
        res.method = res.phase.method
        res.wall_time = time.perf_counter() - t_start
        return res
    if scene.analytic_only:
        res.wall_time = time.perf_counter() - t_start
        return res

    variants: list[tuple[str, Params, float | None, float | None]] = []
    sweep_vals = scene.sweep.values if scene.sweep else (None,)
    dzs = scene.initial.dz if scene.initial.state == "fixed_point" else (None,)
    for sv in sweep_vals:
        p = params.replace(**{scene.sweep.param: sv}) if sv is not None else params
        for d in dzs:
            parts = []
            if sv is not None:
                parts.append(f"{scene.sweep.param}={sv:.4g}")
            if d is not None and len(dzs) > 1:
                parts.append(f"dz={d:.4g}")
            variants.append((", ".join(parts) or scene.name, p, d, sv))

    if _batchable(scene, method) and len(variants) > 1:
        res.runs.extend(_run_batch(scene, variants))
        res.method = "rk4 (simulate_batch)"
        variants = []
    for label, p, d, sv in variants:
        sim, wall = _simulate(scene, p, d, method)
        summ = _summarize(sim) if scene.output.summary or scene.output.plot else None
        res.runs.append(SceneRun(label=label, params=p, dz=d, sweep_value=sv, result=sim,
                                 summary=summ, wall_time=wall))
    if res.runs:
        used = getattr(res.runs[0].result, "method", None) or (res.runs[0].result.stats or {}).get("method")
        if used:
            res.method = str(used)
    note = inertia_note(scene, res, method)
    if note:
        res.notes.append(note)
    res.wall_time = time.perf_counter() - t_start
    return res


def _batchable(scene: Scene, method: str | None) -> bool:
    """A sweep that needs summaries only can use the parallel batch kernel."""
    m = method or scene.run.method
    o = scene.output
    return (scene.sweep is not None and not o.series and o.plot in (None, "amplitude")
            and scene.drive.constant and m in ("auto", "rk4") and scene.initial.state != "explicit")


def _run_batch(scene: Scene, variants) -> list[SceneRun]:
    """Summaries of every (sweep value, dz) variant in one :func:`simulate_batch` call."""
    import numpy as np

    from granfric.simulation.integrate import simulate_batch
    from granfric.simulation.summary import SUMMARY_KEYS
    param = scene.sweep.param
    vals = np.array([p_.as_dict()[param] for _, p_, _, _ in variants])
    base = scene.sim_params
    kw = {param: vals}
    if scene.initial.state == "fixed_point":
        kw.update(start="fixed_point", dz=np.array([d or 0.0 for _, _, d, _ in variants]))
    else:
        kw.update(start="rest")
    if scene.run.dt is not None:
        kw["dt"] = scene.run.dt
    t0 = time.perf_counter()
    out = simulate_batch(base, scene.run.t_end, inertia=scene.effects.inertia,
                         stick=scene.effects.stick, **kw)
    wall = (time.perf_counter() - t0) / len(variants)
    runs = []
    for i, (label, p_, d, sv) in enumerate(variants):
        summ = {key: out[key][i].item() if hasattr(out[key][i], "item") else out[key][i]
                for key in SUMMARY_KEYS}
        summ = to_jsonable(summ)
        st = {"method": "rk4", "n_steps": int(out["n_steps"][i]), "dt": float(out["dt"][i]),
              "status": str(out["status"][i]), "batch": True}
        runs.append(SceneRun(label=label, params=p_, dz=d, sweep_value=sv,
                             result=_BatchRun(stats=st), summary=summ, wall_time=wall))
    return runs


@dataclass
class _BatchRun:
    """Stand-in for a SimResult of a batch-integrated variant (summary only, no trajectory)."""

    stats: dict
    t: Any = None


# ---------------------------------------------------------------------------
# is inertia worth its cost?
# ---------------------------------------------------------------------------
def inertia_note(scene: Scene, res: SceneResult, method: str | None) -> str | None:
    """A note when the scene's inertia is negligible (see the module docstring).

    ``[run] inertia_note = "measure"`` reruns the first variant quasi-statically
    (m = 0, the 2-D system; output sampled on as many equally spaced points as
    the main run has samples, so that both summaries resolve the extrema
    alike) and reports both wall times, step counts and the relative
    differences of the summaries; ``"estimate"`` reports the time-scale ratio
    only.
    """
    if not scene.effects.inertia or scene.run.inertia_note == "off" or not res.runs:
        return None
    p = res.runs[0].params
    ratio, ki, ko = inertia_ratio(p, scene.drive)
    if ratio < INERTIA_NOTE_RATIO:
        return None
    ts = time_scales(p, scene.drive)
    head = (f"inertia is negligible here: its time scale {ki} = {ts[ki]:.3g} s is {ratio:.3g} times "
            f"shorter than every other time scale (shortest: {ko} = {ts[ko]:.3g} s), so the "
            "quasi-static model (m = 0: [effects] inertia = false, or --set m=0) gives the same answer")
    if scene.run.inertia_note == "estimate":
        return head + (f" faster: an explicit solver must resolve {ki}, so expect of order {ratio:.2g} "
                       "times fewer steps without inertia")
    run = res.runs[0]
    try:
        # sampled as densely as the main run, so that the summaries compare like with like
        n_cmp = scene.run.n_out or max(len(run.result.t), 2001)
        qs, wall = _simulate(scene, p, run.dz, method, inertia=False, n_out=n_cmp)
    except Exception as exc:  # the comparison must never spoil the main run
        return head + f" (the quasi-static comparison run failed: {exc})"
    st_i, st_q = run.result.stats or {}, qs.stats or {}
    diffs = []
    same = True
    if run.summary is not None:
        sq = _summarize(qs)
        same = run.summary.get("regime") == sq.get("regime")
        for key in ("period", "spring_force_min", "spring_force_max", "z_max"):
            a, b = run.summary.get(key), sq.get(key)
            if a is not None and b is not None and a != 0:
                diffs.append(f"{key} {abs(b - a) / abs(a):.2g}")
    if not same:
        head = head.replace("gives the same answer", "would be expected to give the same answer")
        verdict = (f"but here the regime differs ({run.summary.get('regime')} with inertia, "
                   f"{sq.get('regime')} without), so keep inertia")
    else:
        verdict = "same regime" + (f", relative differences {', '.join(diffs)}" if diffs else "")
    speed = run.wall_time / wall if wall > 0 else math.inf
    cost = (f"measured on run {run.label!r}: {run.wall_time:.3g} s -> {wall:.3g} s wall time "
            f"(x{speed:.3g})")
    if st_i.get("n_steps") and st_q.get("n_steps"):
        cost += (f", {st_i['n_steps']} -> {st_q['n_steps']} steps "
                 f"({st_i.get('method')} -> {st_q.get('method')})")
    if speed < 1.2:
        cost += "; no measurable speed-up on this (short) run"
    return f"{head}; {verdict}; {cost}"

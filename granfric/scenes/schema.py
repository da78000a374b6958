"""The scene description: one frozen dataclass per TOML table, and the schema's vocabularies.

A :class:`Scene` is what :func:`granfric.scenes.parse.build_scene` makes of a
validated TOML file (schema in ``granfric/scenes/README.md`` and in the
docstring of :mod:`granfric.scenes.scene`), for the paper's parameters
(``[params] preset``) and for any model file (``[params] model``) alike.
Every field is SI.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from granfric.model.params import PARAM_INFO, Params
from granfric.model.values import ModelParams
from granfric.simulation.drive import Drive

__all__ = [
    "ANALYTIC",
    "DEFAULT_PHASE_DZ",
    "DEFAULT_PHASE_N",
    "DEFAULT_RTOL",
    "INERTIA_NOTES",
    "PLOTS",
    "SERIES",
    "STATES",
    "TABLES",
    "Effects",
    "InitialSpec",
    "OutputSpec",
    "PhaseSpec",
    "RunSpec",
    "Scene",
    "SweepSpec",
    "paper_parameters",
    "series_names",
    "without_effects",
]

#: time series a scene of the paper's parameters can keep (``[output] series``); a model file's scene keeps its
#: own state variables in place of ``z`` (:func:`series_names`)
SERIES = ("t", "s", "x", "spring_force", "v", "z", "stuck")
#: analytic quantities a scene can ask for (``[output] analytic``)
ANALYTIC = ("fixed_point", "k_star", "k_star_quasistatic", "F_c", "hopf_omega")
#: plot kinds (``[output] plot``)
PLOTS = ("timeseries", "force_velocity", "slip_velocity", "amplitude", "phase_diagram")
#: initial states (``[initial] state``)
STATES = ("rest", "steady", "fixed_point", "explicit")
#: plot kinds that draw the paper's closed forms (Eq. 2's friction, Eq. 9's k*), refused for other parameters
PAPER_PLOTS = ("force_velocity", "slip_velocity", "amplitude")
#: what the inertia note does (``[run] inertia_note``)
INERTIA_NOTES = ("measure", "estimate", "off")
#: relative tolerance of the adaptive solvers unless ``[run] rtol`` says otherwise
DEFAULT_RTOL = 1e-8
#: grid points per axis of a phase diagram unless ``[phase] n_v``/``n_k`` say otherwise
DEFAULT_PHASE_N = 12
#: perturbation of z at the fixed point of a phase diagram (m): the paper's smallest, 0.002 um
DEFAULT_PHASE_DZ = (-0.002e-6,)

#: valid keys of every table (of a scene of the paper's parameters: a model file's scene takes its own parameters
#: in ``[params]`` and its own state variables in ``[initial]``, :func:`granfric.scenes.parse.table_keys`)
TABLES: dict[str, tuple[str, ...]] = {
    "scene": ("name", "description", "figure", "notes"),
    "params": ("preset", "model") + tuple(PARAM_INFO),
    "drive": ("V", "steps", "hold_from"),
    "initial": ("state", "dz", "s", "v", "z"),
    "effects": ("inertia", "stick", "stress_coupling"),
    "run": ("t_end", "method", "dt", "rtol", "atol", "max_steps", "n_out", "inertia_note"),
    "output": ("series", "summary", "plot", "plot_window", "analytic"),
    "sweep": ("param", "values", "range", "spacing"),
    "phase": ("v_min", "v_max", "k_min", "k_max", "n_v", "n_k", "dz", "periods"),
}


def paper_parameters(params: ModelParams) -> bool:
    """True for the paper's parameters (a :class:`~granfric.model.params.Params`: ``[params] preset`` without a
    model file), which the paper-only features need (:data:`PAPER_PLOTS`, the inertia note)."""
    return isinstance(params, Params)


def series_names(params: ModelParams) -> tuple[str, ...]:
    """The time series a scene of ``params`` can keep: ``t s x spring_force v``, the model's state variables,
    ``stuck`` (:data:`SERIES` for the paper's model)."""
    return ("t", "s", "x", "spring_force", "v", *params.model.state, "stuck")


@dataclass(frozen=True)
class InitialSpec:
    """Initial state (``[initial]``).

    Attributes
    ----------
    state : {"rest", "steady", "fixed_point", "explicit"}
        ``"rest"``: at rest, the spring relaxed, each state variable at the lower bound of its range (the
        paper's ``(0, 0, 0)``); ``"steady"``: steady sliding with the spring stretch perturbed by
        :func:`granfric.simulate`'s default relative perturbation; ``"fixed_point"``: steady sliding with the
        first state variable shifted by each ``dz``; ``"explicit"``: ``s``, ``v``, ``q``.
    dz : tuple of float
        Perturbations of the first state variable at the fixed point (its unit; the paper's z, m), one run
        each; ``(0.0,)`` for the other states.
    s, v : float or None
        The explicit spring stretch and velocity (m, m/s); None unless ``state = "explicit"``.
    q : tuple of float or None
        The explicit state variables, in the model's order (the paper's ``(z,)``, m); None unless
        ``state = "explicit"``.
    """

    state: str = "rest"
    dz: tuple[float, ...] = (0.0,)
    s: float | None = None
    v: float | None = None
    q: tuple[float, ...] | None = None


@dataclass(frozen=True)
class Effects:
    """Which physical effects the run includes (``[effects]``): inertia (``m > 0``), sticking, and the stress
    coupling ``A`` (Eq. 7's ``A F_ext``; False for a model without a parameter ``A``)."""

    inertia: bool
    stick: bool
    stress_coupling: bool


@dataclass(frozen=True)
class RunSpec:
    """Duration and integrator settings (``[run]``); None where the integrator's default applies."""

    t_end: float | None = None
    method: str = "auto"
    dt: float | None = None
    rtol: float = DEFAULT_RTOL
    atol: float | None = None
    max_steps: int | None = None
    n_out: int | None = None
    inertia_note: str = "measure"


@dataclass(frozen=True)
class OutputSpec:
    """What the run keeps and draws (``[output]``)."""

    series: tuple[str, ...] = ()
    summary: bool = True
    plot: str | None = None
    plot_window: tuple[float, float] | None = None
    analytic: tuple[str, ...] = ()


@dataclass(frozen=True)
class SweepSpec:
    """One run per value of one parameter (``[sweep]``): the values, SI."""

    param: str
    values: tuple[float, ...]


@dataclass(frozen=True)
class PhaseSpec:
    """A simulated phase diagram (``[phase]``, :func:`granfric.phase_diagram`).

    ``periods`` None: the default run length of :func:`granfric.phase_diagram`.
    """

    v_min: float
    v_max: float
    k_min: float
    k_max: float
    n_v: int = DEFAULT_PHASE_N
    n_k: int = DEFAULT_PHASE_N
    dz: tuple[float, ...] = DEFAULT_PHASE_DZ
    periods: float | None = None


@dataclass(frozen=True)
class Scene:
    """A validated scene (see the docstring of :mod:`granfric.scenes.scene` for the TOML schema).

    Attributes
    ----------
    params : ModelParams
        Parameters as written (preset + overrides, ``V`` from the drive): the paper's
        :class:`~granfric.model.params.Params` for ``[params] preset`` (the model ``lzh``, or ``lzh-coupled``
        when ``A != 0``), the values of the model file of ``[params] model`` otherwise.
    drive : Drive
        The drive protocol: ``Drive()`` (no segments) for a drive constant at
        ``params.V`` (a sweep or an override of ``V`` moves it), else the
        ``[drive] steps`` (two or more), with the optional hold.
    sim_params : ModelParams
        The parameters actually integrated: ``m = 0`` when inertia is off and
        ``A = 0`` when the stress coupling is off (for a model with a parameter ``A``).
    text, raw : str, mapping
        The TOML text and its parsed tables (to re-validate overrides).
    """

    name: str
    description: str
    figure: str | None
    notes: str
    source: str
    params: ModelParams
    drive: Drive
    initial: InitialSpec
    effects: Effects
    run: RunSpec
    output: OutputSpec
    sweep: SweepSpec | None = None
    phase: PhaseSpec | None = None
    text: str = field(default="", repr=False, compare=False)
    raw: Mapping[str, Any] = field(default_factory=dict, repr=False, compare=False, hash=False)

    @property
    def sim_params(self) -> ModelParams:
        """The parameters integrated (see the class docstring)."""
        return without_effects(self.params, inertia=self.effects.inertia,
                               stress_coupling=self.effects.stress_coupling)

    @property
    def analytic_only(self) -> bool:
        """True when the scene asks for nothing that needs an integration."""
        o = self.output
        return self.phase is None and not o.series and not o.summary and o.plot is None


def without_effects(params: ModelParams, *, inertia: bool = True, stress_coupling: bool = True) -> ModelParams:
    """``params`` with ``m = 0`` when not ``inertia`` and ``A = 0`` when not ``stress_coupling`` (where the
    model has a parameter ``A``)."""
    values = params.as_dict()
    changes = {}
    if not inertia and values["m"] != 0.0:
        changes["m"] = 0.0
    if not stress_coupling and values.get("A", 0.0) != 0.0:
        changes["A"] = 0.0
    return params.replace(**changes) if changes else params

"""The scene description: one frozen dataclass per TOML table, and the schema's vocabularies.

A :class:`Scene` is what :func:`granfric.scenes.parse.build_scene` makes of a
validated TOML file (schema in ``granfric/scenes/README.md`` and in the
docstring of :mod:`granfric.scenes.scene`).  Every field is SI.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from granfric.model.params import PARAM_INFO, Params
from granfric.model.spec import Model, ModelParams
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
    "ModelScene",
    "OutputSpec",
    "PhaseSpec",
    "RunSpec",
    "Scene",
    "SweepSpec",
]

#: time series a scene can keep (``[output] series``)
SERIES = ("t", "s", "x", "spring_force", "v", "z", "stuck")
#: analytic quantities a scene can ask for (``[output] analytic``)
ANALYTIC = ("fixed_point", "k_star", "k_star_quasistatic", "F_c", "hopf_omega")
#: plot kinds (``[output] plot``)
PLOTS = ("timeseries", "force_velocity", "slip_velocity", "amplitude", "phase_diagram")
#: initial states (``[initial] state``)
STATES = ("rest", "fixed_point", "explicit")
#: what the inertia note does (``[run] inertia_note``)
INERTIA_NOTES = ("measure", "estimate", "off")
#: relative tolerance of the adaptive solvers unless ``[run] rtol`` says otherwise
DEFAULT_RTOL = 1e-8
#: grid points per axis of a phase diagram unless ``[phase] n_v``/``n_k`` say otherwise
DEFAULT_PHASE_N = 12
#: perturbation of z at the fixed point of a phase diagram (m): the paper's smallest, 0.002 um
DEFAULT_PHASE_DZ = (-0.002e-6,)

#: valid keys of every table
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


@dataclass(frozen=True)
class InitialSpec:
    """Initial state (``[initial]``).

    Attributes
    ----------
    state : {"rest", "fixed_point", "explicit"}
    dz : tuple of float
        Perturbations of z at the fixed point (m), one run each; ``(0.0,)``
        for the other states.
    s, v, z : float or None
        The explicit state (m, m/s, m); None unless ``state = "explicit"``.
    """

    state: str = "rest"
    dz: tuple[float, ...] = (0.0,)
    s: float | None = None
    v: float | None = None
    z: float | None = None


@dataclass(frozen=True)
class Effects:
    """Which physical effects the run includes (``[effects]``): inertia, sticking, Eq. (7)'s ``A F_ext``."""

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
    params : Params
        Parameters as written (preset + overrides, ``V`` from the drive).
    drive : Drive
        The drive protocol: ``Drive()`` (no segments) for a drive constant at
        ``params.V`` (a sweep or an override of ``V`` moves it), else the
        ``[drive] steps`` (two or more), with the optional hold.
    sim_params : Params
        The parameters actually integrated: ``m = 0`` when inertia is off and
        ``A = 0`` when the stress coupling of Eq. (7) is off.
    text, raw : str, mapping
        The TOML text and its parsed tables (to re-validate overrides).
    """

    name: str
    description: str
    figure: str | None
    notes: str
    source: str
    params: Params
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
    def sim_params(self) -> Params:
        """The parameters integrated (see the class docstring)."""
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
        return self.phase is None and not o.series and not o.summary and o.plot is None


@dataclass(frozen=True)
class ModelScene:
    """A scene of a model file (``[params] model = "NAME or path"``): one run of
    :func:`granfric.simulate` from the model's steady sliding, perturbed.

    It takes ``[scene]``, ``[params]`` (``model``, a ``preset`` of that model
    and overrides of its parameters, SI), ``[run]`` ``t_end`` (required),
    ``method`` (``"auto"``: rodas4 when the spectrum at steady sliding is
    stiff, else dp8; or one of them) and ``rtol``, and ``[drive]`` ``steps``
    (velocity steps; the first velocity is the model's ``V``) and
    ``hold_from`` (the drive stops).

    Attributes
    ----------
    model : Model
    preset : str or None
    params : ModelParams
        The values integrated.
    run : RunSpec
        ``t_end``, ``method``, ``rtol``; the other fields are unused.
    drive : Drive
        The drive protocol (``Drive()``: constant at the model's ``V``).
    """

    name: str
    description: str
    figure: str | None
    notes: str
    source: str
    model: Model
    preset: str | None
    params: ModelParams
    run: RunSpec
    drive: Drive = field(default_factory=Drive)
    text: str = field(default="", repr=False, compare=False)
    raw: Mapping[str, Any] = field(default_factory=dict, repr=False, compare=False, hash=False)
    output: OutputSpec = OutputSpec(summary=True)
    phase: None = None
    sweep: None = None

    @property
    def sim_params(self) -> ModelParams:
        """The values integrated (``params``)."""
        return self.params

    @property
    def analytic_only(self) -> bool:
        return False

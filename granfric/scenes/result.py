"""What running a scene gives: one :class:`SceneRun` per integrated variant, gathered in a :class:`SceneResult`."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from granfric._io import to_jsonable
from granfric.model.values import ModelParams
from granfric.scenes.schema import Scene

if TYPE_CHECKING:
    from granfric.scenes.phase import PhaseDiagram
    from granfric.simulation.integrate import SimResult
    from granfric.simulation.summary import Summary

__all__ = ["SceneResult", "SceneRun"]


@dataclass
class SceneRun:
    """One integration of a scene: its variant, its result and its statistics.

    Attributes
    ----------
    label : str
        The variant: swept value and/or perturbation (``"V=0.0001, dz=-2e-09"``),
        or the scene's name.
    params : ModelParams
        Parameters integrated.
    dz : float or None
        Perturbation of the first state variable at the fixed point (the paper's z, m); None for the
        other initial states.
    sweep_value : float or None
        Value of the swept parameter; None without a sweep.
    result : SimResult or None
        The trajectory; None for a variant integrated by the batch kernel,
        which keeps summaries only.
    summary : Summary or None
        :func:`granfric.summarize` of the run (None when not asked for; from the batch
        kernel's columns for a variant it integrated).
    wall_time : float
        Wall time of the integration (s; a batch's time divided by its variants).
    stats : dict
        Integrator statistics (``SimResult.stats``, or the batch kernel's
        ``method``, ``n_steps``, ``dt``, ``status``, ``batch``).
    """

    label: str
    params: ModelParams
    dz: float | None
    sweep_value: float | None
    result: SimResult | None
    summary: Summary | None
    wall_time: float
    stats: dict = field(default_factory=dict)

    def stats_json(self) -> dict:
        """The statistics with the wall time, as in the JSON contract."""
        return {**self.stats, "wall_time": self.wall_time}


@dataclass
class SceneResult:
    """The outcome of :func:`granfric.scenes.scene.run_scene`.

    Attributes
    ----------
    scene : Scene
    params : ModelParams
        Parameters integrated (``Scene.sim_params``).
    method : str
        The integration method used (of the first run, or of the phase diagram).
    runs : list of SceneRun
        One per (sweep value, dz) pair; empty for analytic-only and phase scenes.
    analytic : dict
        Requested analytic quantities (SI; ``None`` where undefined).
    phase : PhaseDiagram or None
    notes : list of str
        Remarks, e.g. that inertia could be dropped.
    wall_time : float
        Wall time of the whole scene (s).
    integrated : bool
        False when no integration was done (analytic-only scene).
    """

    scene: Scene
    params: ModelParams
    method: str
    runs: list[SceneRun] = field(default_factory=list)
    analytic: dict = field(default_factory=dict)
    phase: PhaseDiagram | None = None
    notes: list[str] = field(default_factory=list)
    wall_time: float = 0.0

    @property
    def integrated(self) -> bool:
        return bool(self.runs) or self.phase is not None

    @property
    def summary(self) -> Summary | None:
        """The summary of the first run (the scene's main run)."""
        return self.runs[0].summary if self.runs else None

    @property
    def result(self) -> SimResult | None:
        """The :class:`SimResult` of the first run."""
        return self.runs[0].result if self.runs else None

    def to_json(self) -> dict:
        """The JSON contract of ``granfric simulate --json`` (SI, ``None`` for undefined)."""
        first = self.runs[0] if self.runs else None
        out: dict[str, Any] = {
            "scene": self.scene.name,
            "params": self.params.as_dict(),
            "method": self.method,
            "stats": first.stats_json() if first else None,
            "summary": first.summary.as_dict() if first and first.summary else None,
        }
        if len(self.runs) > 1:
            out["runs"] = [
                {"label": r.label, "dz": r.dz, "sweep_value": r.sweep_value,
                 "params": r.params.as_dict(), "stats": r.stats_json(),
                 "summary": r.summary.as_dict() if r.summary else None}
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

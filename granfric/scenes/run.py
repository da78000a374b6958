"""Running a scene of any model: analytic values, a phase diagram, or one integration per variant (or one batch)."""
from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from granfric.model.values import ModelParams
from granfric.scenes.batch import BATCH_METHOD, batchable, run_batch
from granfric.scenes.inertia import inertia_note
from granfric.scenes.load import load_scene, with_overrides
from granfric.scenes.result import SceneResult, SceneRun
from granfric.scenes.schema import PhaseSpec, Scene, without_effects
from granfric.scenes.variant import Variant, scene_variants, simulate_variant, summarize_run

if TYPE_CHECKING:
    from granfric.scenes.phase import PhaseDiagram

__all__ = ["analytic_values", "run_scene"]


def run_scene(scene: Scene | str | Path, overrides: Mapping[str, Any] | None = None,
              method: str | None = None, *, progress: bool | None = None) -> SceneResult:
    """Run a scene, simulating only what it asks for.

    Parameters
    ----------
    scene : Scene, str or Path
        A loaded scene, a built-in name or a path.
    overrides : mapping, optional
        Parameter overrides (SI) and ``"table.key"`` scene overrides, see
        :func:`granfric.scenes.scene.with_overrides`.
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
        res.phase = _phase(scene, scene.phase, method, progress)
        res.method = res.phase.method
    elif not scene.analytic_only:
        _integrate(scene, method, res)
    res.wall_time = time.perf_counter() - t_start
    return res


def _phase(scene: Scene, ph: PhaseSpec, method: str | None, progress: bool | None) -> PhaseDiagram:
    """The scene's phase diagram ``ph`` (analytic curves from the parameters with or without the stress coupling
    ``A``)."""
    from granfric.scenes.phase import phase_diagram
    curve_params = without_effects(scene.params, stress_coupling=scene.effects.stress_coupling)
    return phase_diagram(
        curve_params, v_range=(ph.v_min, ph.v_max, ph.n_v), k_range=(ph.k_min, ph.k_max, ph.n_k),
        dz=ph.dz, periods=ph.periods, t_end=scene.run.t_end, inertia=scene.effects.inertia,
        method=method or scene.run.method, stick=scene.effects.stick, progress=progress,
    )


def _integrate(scene: Scene, method: str | None, res: SceneResult) -> None:
    """Every variant into ``res.runs`` (one batch when :func:`batchable`), the method used, the inertia note."""
    variants = scene_variants(scene)
    if batchable(scene, method) and len(variants) > 1:
        res.runs.extend(run_batch(scene, variants))
        res.method = BATCH_METHOD
    else:
        res.runs.extend(_run_one(scene, v, method) for v in variants)
    used = res.runs[0].stats.get("method") if res.runs else None
    if used:
        res.method = str(used)
    note = inertia_note(scene, res, method)
    if note:
        res.notes.append(note)


def _run_one(scene: Scene, variant: Variant, method: str | None) -> SceneRun:
    """Integrate one variant, summarized when the scene asks for a summary or a plot."""
    sim, wall = simulate_variant(scene, variant, method)
    summary = summarize_run(sim) if scene.output.summary or scene.output.plot else None
    return SceneRun(label=variant.label, params=variant.params, dz=variant.dz,
                    sweep_value=variant.sweep_value, result=sim, summary=summary, wall_time=wall,
                    stats=sim.stats)


def analytic_values(params: ModelParams, names: Sequence[str]) -> dict:
    """The analytic quantities ``names`` (subset of :data:`~granfric.scenes.schema.ANALYTIC`) at ``params``, from
    the linear analysis of the model (:mod:`granfric.analysis.hopf`; the paper's model: Eqs. 8-12).

    ``fixed_point`` is steady sliding ``{"s", "v", <state>...}``; ``k_star`` (with inertia) and ``hopf_omega``
    (the frequency of the pair on the imaginary axis at ``k = k_star``) are None for ``m = 0``;
    ``k_star_quasistatic`` is k* without inertia; ``F_c`` the steady friction.  None where there is no such
    value (no Hopf point, no closed form) or it is not finite.
    """
    from granfric.analysis.hopf import critical_stiffness, hopf_frequency, steady_friction_at, steady_values
    out: dict[str, Any] = {}
    for name in names:
        if name == "fixed_point":
            y = steady_values(params)[0]
            out[name] = {k: float(x) for k, x in zip(("s", "v", *params.model.state), y)}
        elif name == "k_star":
            out[name] = None if params["m"] == 0 else _finite(critical_stiffness(params, True))
        elif name == "k_star_quasistatic":
            out[name] = _finite(critical_stiffness(params, False))
        elif name == "F_c":
            fc = steady_friction_at(params)
            out[name] = None if fc is None else _finite(fc[0])
        elif name == "hopf_omega":
            k_star = None if params["m"] == 0 else critical_stiffness(params, True)
            out[name] = None if k_star is None else _finite(hopf_frequency(params, k_star))
    return out


def _finite(x) -> float | None:
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None

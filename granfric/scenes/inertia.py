"""Is inertia worth its cost?  The note a scene gets when the quasi-static model gives the same answer.

When inertia is on but its time scale ``max(sqrt(m/k), m/nu)`` is more than
:data:`INERTIA_NOTE_RATIO` times below every other time scale of the run
(:func:`granfric.simulation.timescales.time_scales`), the note says that
``m = 0`` gives the same answer, with the measured speed-up and the
differences of the summaries (``[run] inertia_note = "measure"``) or the
time-scale ratio only (``"estimate"``).
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

from granfric.model.params import Params
from granfric.scenes.result import SceneResult, SceneRun
from granfric.scenes.schema import Scene
from granfric.scenes.variant import Variant, simulate_variant, summarize_run
from granfric.simulation.timescales import NEGLIGIBLE_RATIO, inertia_ratio, time_scales

if TYPE_CHECKING:
    from granfric.simulation.summary import Summary

__all__ = ["INERTIA_NOTE_RATIO", "inertia_note"]

#: inertia is reported as negligible when its time scale is this many times
#: shorter than every other time scale of the run
INERTIA_NOTE_RATIO = NEGLIGIBLE_RATIO
#: fewest output points of the quasi-static comparison run
MIN_COMPARISON_SAMPLES = 2001
#: summary values whose relative differences the note reports
COMPARED_KEYS = ("period", "spring_force_min", "spring_force_max", "z_max")
#: a speed-up below this is reported as not measurable
MIN_SPEEDUP = 1.2


def inertia_note(scene: Scene, res: SceneResult, method: str | None) -> str | None:
    """A note when the scene's inertia is negligible (module docstring), else None.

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
    if not isinstance(p, Params):      # the paper's time scales: the parser allows the note for its parameters only
        return None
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
    return _measured_note(scene, res.runs[0], method, head)


def _measured_note(scene: Scene, run: SceneRun, method: str | None, head: str) -> str:
    """The note with the quasi-static comparison run of ``run`` measured."""
    # sampled as densely as the main run, so that the summaries compare like with like
    samples = len(run.result.t) if run.result is not None else 0
    variant = Variant(label=run.label, params=run.params, dz=run.dz, sweep_value=run.sweep_value)
    try:
        qs, wall = simulate_variant(scene, variant, method, inertia=False,
                                    n_out=scene.run.n_out or max(samples, MIN_COMPARISON_SAMPLES))
    except Exception as exc:  # the comparison must never spoil the main run
        return head + f" (the quasi-static comparison run failed: {exc})"
    verdict = "same regime"
    if run.summary is not None:
        sq = summarize_run(qs)
        if run.summary.regime != sq.regime:
            head = head.replace("gives the same answer", "would be expected to give the same answer")
            verdict = (f"but here the regime differs ({run.summary.regime} with inertia, "
                       f"{sq.regime} without), so keep inertia")
        else:
            diffs = _relative_differences(run.summary, sq)
            verdict += f", relative differences {', '.join(diffs)}" if diffs else ""
    return f"{head}; {verdict}; {_cost(run, qs.stats or {}, wall)}"


def _relative_differences(with_inertia: Summary, without: Summary) -> list[str]:
    """``"key 0.0016"`` for every compared summary value defined (and non-zero) in both."""
    out = []
    for key in COMPARED_KEYS:
        a, b = getattr(with_inertia, key), getattr(without, key)
        if a is not None and b is not None and a != 0:
            out.append(f"{key} {abs(b - a) / abs(a):.2g}")
    return out


def _cost(run: SceneRun, stats_qs: dict, wall_qs: float) -> str:
    """Wall times and step counts with and without inertia."""
    speed = run.wall_time / wall_qs if wall_qs > 0 else math.inf
    cost = (f"measured on run {run.label!r}: {run.wall_time:.3g} s -> {wall_qs:.3g} s wall time "
            f"(x{speed:.3g})")
    st_i = run.stats
    if st_i.get("n_steps") and stats_qs.get("n_steps"):
        cost += (f", {st_i['n_steps']} -> {stats_qs['n_steps']} steps "
                 f"({st_i.get('method')} -> {stats_qs.get('method')})")
    if speed < MIN_SPEEDUP:
        cost += "; no measurable speed-up on this (short) run"
    return cost

"""Sweeps that need summaries only: every variant in one call of the parallel batch kernel."""
from __future__ import annotations

import time
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from granfric.scenes.result import SceneRun
from granfric.scenes.schema import Scene
from granfric.scenes.variant import Variant

if TYPE_CHECKING:
    from granfric.simulation.summary import Summary

__all__ = ["BATCH_METHOD", "batchable", "run_batch"]

#: the method a batch-integrated scene reports
BATCH_METHOD = "rk4 (simulate_batch)"
#: run methods the batch kernel stands for (its hybrid RK4)
BATCH_METHODS = ("auto", "rk4")
#: initial states the batch kernel starts from
BATCH_STARTS = ("rest", "fixed_point")
#: plot kinds drawn from summaries alone
SUMMARY_PLOTS = (None, "amplitude")


def batchable(scene: Scene, method: str | None) -> bool:
    """True for a sweep that needs summaries only (no series, no trajectory plot) on a constant drive.

    Such a sweep can use the parallel batch kernel (RK4, so ``method`` must
    be ``"auto"``, ``"rk4"`` or None with such a ``[run] method``), from rest
    or the fixed point (the starts of :func:`granfric.simulate_batch`).
    """
    m = method or scene.run.method
    o = scene.output
    return (scene.sweep is not None and not o.series and o.plot in SUMMARY_PLOTS
            and scene.drive.constant and m in BATCH_METHODS and scene.initial.state in BATCH_STARTS)


def run_batch(scene: Scene, variants: Sequence[Variant]) -> list[SceneRun]:
    """Summaries of every variant in one :func:`granfric.simulate_batch` call.

    Returns
    -------
    list of SceneRun
        One per variant, with ``result=None`` (no trajectory), the summary,
        the kernel's statistics and the batch's wall time shared equally.
    """
    import numpy as np

    from granfric.simulation import integrate
    if scene.sweep is None or scene.run.t_end is None:
        raise ValueError(f"run_batch needs a scene with a [sweep] and [run] t_end; {scene.name!r} has "
                         f"sweep = {scene.sweep!r}, t_end = {scene.run.t_end!r}")
    param = scene.sweep.param
    kw: dict[str, Any] = {param: np.array([v.params.as_dict()[param] for v in variants])}
    if scene.initial.state == "fixed_point":
        kw.update(start="fixed_point", dz=np.array([v.dz or 0.0 for v in variants]))
    else:
        kw.update(start="rest")
    if scene.run.dt is not None:
        kw["dt"] = scene.run.dt
    t0 = time.perf_counter()
    out = integrate.simulate_batch(scene.sim_params, scene.run.t_end, inertia=scene.effects.inertia,
                                   stick=scene.effects.stick, **kw)
    wall = (time.perf_counter() - t0) / len(variants)
    return [SceneRun(label=v.label, params=v.params, dz=v.dz, sweep_value=v.sweep_value, result=None,
                     summary=_summary(out, i, scene.run.t_end), wall_time=wall, stats=_stats(out, i))
            for i, v in enumerate(variants)]


def _summary(out, i: int, t_end: float) -> Summary:
    """The :class:`~granfric.simulation.summary.Summary` of point ``i`` of a batch: the kernel's columns
    (:data:`~granfric.simulation.summary.BATCH_KEYS`; NaN where a point failed), the period None where
    undefined, the window from ``t_end / 2`` (the kernel's transient); what the kernel does not measure is None."""
    import math

    from granfric.simulation.summary import BATCH_KEYS, TRANSIENT, Summary
    vals: dict[str, Any] = {}
    for key in BATCH_KEYS:
        val = out[key][i]
        vals[key] = val.item() if hasattr(val, "item") else val
    if vals["period"] is not None and not math.isfinite(vals["period"]):
        vals["period"] = None
    return Summary(**vals, transient=TRANSIENT * t_end)


def _stats(out, i: int) -> dict:
    """The kernel's statistics of point ``i`` of a batch."""
    return {"method": "rk4", "n_steps": int(out["n_steps"][i]), "dt": float(out["dt"][i]),
            "status": str(out["status"][i]), "batch": True}

"""The variants of a scene (one per sweep value and perturbation) and the integration of one of them."""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

from granfric.model.values import ModelParams
from granfric.scenes.builtin import SceneError
from granfric.scenes.schema import Scene

if TYPE_CHECKING:
    from granfric.simulation.integrate import SimResult
    from granfric.simulation.summary import Summary

__all__ = ["Variant", "initial_state", "scene_variants", "sim_kwargs", "simulate_variant", "summarize_run"]

#: significant digits of the swept value and the perturbation in a variant's label
LABEL_DIGITS = 4


@dataclass(frozen=True)
class Variant:
    """One integration a scene asks for.

    Attributes
    ----------
    label : str
        ``"V=0.0001, dz=-2e-09"`` (the swept value, the perturbation when the
        scene has several), or the scene's name.
    params : ModelParams
        The scene's integrated parameters with the swept value.
    dz : float or None
        Perturbation of z at the fixed point (m); None for the other initial states.
    sweep_value : float or None
        Value of the swept parameter; None without a sweep.
    """

    label: str
    params: ModelParams
    dz: float | None
    sweep_value: float | None


def scene_variants(scene: Scene) -> list[Variant]:
    """Every (sweep value, dz) pair of ``scene``, sweep values outermost."""
    params = scene.sim_params
    param = scene.sweep.param if scene.sweep else ""
    sweep_vals: tuple[float | None, ...] = scene.sweep.values if scene.sweep else (None,)
    dzs: tuple[float | None, ...] = scene.initial.dz if scene.initial.state == "fixed_point" else (None,)
    out = []
    for sv in sweep_vals:
        p = params.replace(**{param: sv}) if sv is not None else params
        for d in dzs:
            parts = []
            if sv is not None:
                parts.append(f"{param}={sv:.{LABEL_DIGITS}g}")
            if d is not None and len(dzs) > 1:
                parts.append(f"dz={d:.{LABEL_DIGITS}g}")
            out.append(Variant(label=", ".join(parts) or scene.name, params=p, dz=d, sweep_value=sv))
    return out


def initial_state(scene: Scene, params: ModelParams, dz: float | None) -> str | tuple[float, ...]:
    """The ``y0`` of :func:`granfric.simulate` for a run: ``"rest"`` or ``"steady"``, or the state
    ``(s, v, q...)`` (``v`` ignored when quasi-static)."""
    ini = scene.initial
    if ini.state in ("rest", "steady"):
        return ini.state
    if ini.state == "explicit":   # s and the state variables are given (the parser requires them)
        return (ini.s or 0.0, ini.v or 0.0, *(ini.q or ()))
    from granfric.simulation.state import fixed_point_state
    return tuple(float(c) for c in fixed_point_state(params, dz=dz or 0.0))


def sim_kwargs(scene: Scene, method: str | None) -> dict:
    """Keyword arguments of :func:`granfric.simulate` from ``[run]`` (``method`` overrides its method)."""
    r = scene.run
    kw = {"method": method or r.method, "rtol": r.rtol}
    for key in ("dt", "atol", "max_steps", "n_out"):
        val = getattr(r, key)
        if val is not None:
            kw[key] = val
    return kw


def simulate_variant(scene: Scene, variant: Variant, method: str | None, *, inertia: bool | None = None,
                     n_out: int | None = None) -> tuple[SimResult, float]:
    """Integrate one variant; returns the result and the wall time (s).

    Parameters
    ----------
    scene : Scene
    variant : Variant
    method : str or None
        Integration method overriding ``[run] method``.
    inertia : bool, optional
        Default the scene's; False integrates the quasi-static system (``m = 0``).
    n_out : int, optional
        Output points, overriding ``[run] n_out``.
    """
    from granfric.simulation import integrate
    if scene.run.t_end is None:
        raise SceneError(f"{scene.source}: [run] missing 't_end' (the duration of the run, s, > 0)")
    inertia = scene.effects.inertia if inertia is None else inertia
    p = variant.params if inertia or not variant.params["m"] else variant.params.replace(m=0.0)
    kw = sim_kwargs(scene, method)
    if n_out is not None:
        kw["n_out"] = n_out
    t0 = time.perf_counter()
    res = integrate.simulate(p, scene.run.t_end, y0=initial_state(scene, p, variant.dz), drive=scene.drive,
                             inertia=inertia, stick=scene.effects.stick, **kw)
    return res, time.perf_counter() - t0


def summarize_run(result: SimResult) -> Summary:
    """:func:`granfric.summarize` of one run."""
    from granfric.simulation.summary import summarize
    return summarize(result)

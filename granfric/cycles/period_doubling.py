r"""Branch switching at a period-doubling point: the branch of period-2 orbits born there (SI units).

At a period-doubling point ``P_PD`` of a branch of :func:`granfric.cycles.continuation.continue_cycles`
the return map :math:`\mathcal P` of the cycle's section point :math:`x^*` has a multiplier -1 with
eigenvector :math:`e`.  The second iterate :math:`\mathcal P^2` has the multiplier +1 there, and
its fixed points other than :math:`x^*` (the orbits of period 2 of the map, twice the period of the
flow) leave :math:`x^*` along :math:`\pm e` at a parameter quadratic in their distance (a pitchfork
of :math:`\mathcal P^2`):

.. math:: x = x^* + h\,e + O(h^2),\qquad P - P_{PD} = O(h^2),\qquad T = 2 T^* + O(h^2).

The doubled branch is a :class:`~granfric.cycles.continuation.CycleProblem` with ``returns = 2``
(Eq. B1 for :math:`\mathcal P^2` and the time of the two returns; its unknowns scaled as the period-1
branch's, the period's scale doubled).  At a period doubling of a branch of orbits of ``n`` returns
(a doubled branch itself) the same construction on :math:`\mathcal P^n` gives the branch of ``2n``
returns: the next step of a cascade.  Its first point is corrected from
``w* + h d``, ``w* = (x*, 2 T*, P_PD)``, ``h`` :data:`SWITCH_OFFSET` in the scaled unknowns and
``d`` the direction ``(e, 0, 0)`` made orthogonal to the tangent of the period-1 branch (whose
points are fixed points of :math:`\mathcal P^2` too, and which crosses the hyperplane only at
``O(sqrt(h))``), on the hyperplane through it orthogonal to ``d`` (the parameter free: the radius
is fixed, as for the first cycle from a Hopf point), and the same continuer follows it from there,
away from ``x*``, with its own special points (fold, grazing, and its own period doubling: the
orbit of period 4).  The Floquet multipliers of its cycles are those of :math:`\mathcal P^2`.
"""
from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from granfric.cycles.continuation import (
    SETTINGS,
    CycleContinuation,
    CycleProblem,
    SpecialPoint,
    _branch,
    _progress,
    _scales,
)
from granfric.cycles.continuer import ContinuationError, Point, continue_branch, tangent
from granfric.cycles.cycle import CycleError, return_map, section_map
from granfric.model.params import ParameterError

__all__ = ["SWITCH_OFFSET", "switch_at_period_doubling"]

#: distance of the first point of the doubled branch from the period-1 orbit, in the scaled unknowns
SWITCH_OFFSET = 0.02
#: tries of the first point, halving the offset each time
SWITCH_TRIES = 4
#: a first point is on the doubled branch when its ``n0``-th return is at least this many offsets from it
#: (measured on rate-state-two's cascade: 3.2, 4.6 and 2.9 offsets on the branches of 2, 4 and 8 returns; 4e-12
#: where the corrector fell back onto the branch switched from)
SPLIT_MIN = 0.5


def _split(prob: CycleProblem, w: np.ndarray, n0: int) -> float:
    """``|P^n0(x) - x|`` in the scaled ``x`` at ``w`` of the doubled problem: a few offsets on the
    doubled branch, 0 on the branch switched from."""
    u = w * prob.scales
    x, T, P = u[:prob.nx], float(u[prob.nx]), float(u[-1])
    Px, _T, _run = return_map(prob._map(P), x, T / 2, n0)
    return float(np.linalg.norm((Px - x) / prob.scales[:prob.nx]))


def _critical_vector(point: SpecialPoint, scale: np.ndarray) -> tuple[complex, np.ndarray]:
    """The multiplier nearest -1 of the cycle at ``point`` and its real eigenvector, unit in the scaled ``x``."""
    assert point.cycle is not None
    mu, vec = np.linalg.eig(point.cycle.jacobian)
    i = int(np.argmin(np.abs(mu + 1.0)))
    e = vec[:, i].real / scale
    return complex(mu[i]), e / np.linalg.norm(e)


def switch_at_period_doubling(cont: CycleContinuation, point: SpecialPoint | None = None, *,
                              lo: float | None = None, hi: float | None = None, offset: float = SWITCH_OFFSET,
                              max_points: int = 400, progress: bool | None = None,
                              stop_at: str | None = None) -> CycleContinuation:
    """The branch of period-2 orbits from a period-doubling point of ``cont`` (module docstring).

    Parameters
    ----------
    cont : CycleContinuation
        A continuation of :func:`~granfric.cycles.continuation.continue_cycles`.
    point : SpecialPoint, optional
        Its period-doubling point to switch at (default: the first).
    lo, hi : float, optional
        The range of the parameter (default ``cont``'s).
    offset : float
        Distance of the first point from the period-1 orbit, in the scaled unknowns.
    max_points : int
        Points of the doubled branch at most.
    progress : bool, optional
        tqdm bar on stderr; default only when stderr is a terminal.
    stop_at : str, optional
        End the branch at its first special point of this type.

    Returns
    -------
    CycleContinuation
        One branch (``start = "period_doubling"``, cycles of two returns) and its special points, the
        first the switching point itself (type ``period_doubling``, the period-1 cycle there).

    Raises
    ------
    ParameterError
        ``cont`` has no period-doubling point, ``point`` is not one, or a bad range.
    CycleError
        No first point of the doubled branch could be corrected.
    """
    t0 = time.perf_counter()
    pds = cont.special("period_doubling")
    if point is None:
        if not pds:
            raise ParameterError(f"no period-doubling point on the branch of {cont.params.model.name!r} in "
                                 f"{cont.name} over [{cont.lo:g}, {cont.hi:g}] {cont.unit}: no multiplier passes "
                                 "through -1 there")
        point = pds[0]
    if point.type != "period_doubling" or point.cycle is None:
        raise ParameterError(f"a {point.type} point is not a period-doubling point to switch at")
    lo = cont.lo if lo is None else float(lo)
    hi = cont.hi if hi is None else float(hi)
    if not (lo <= point.value <= hi):
        raise ParameterError(f"the period-doubling point {cont.name} = {point.value:.10g} lies outside "
                             f"[{lo:g}, {hi:g}]")
    name, c = cont.name, point.cycle
    rtol = float(c.stats.get("rtol") or cont.stats["rtol"])
    mp = section_map(c.params, c.stats.get("method", "auto"), rtol)
    n0 = int(c.stats.get("returns", 1))    # the branch switched from: orbits of n0 returns (1, or 2, 4... )
    scales = _scales(mp, 2 * c.period, point.value)
    scales[0] *= 0.5 / n0                  # the stretch's scale of the period-1 branch: V T* / 2 pi
    prob = CycleProblem(cont.params, name, scales, mp.method, rtol, returns=2 * n0)
    mu, e = _critical_vector(point, scales[:prob.nx])
    w_pd = np.concatenate([np.delete(c.y0, 1), [2 * c.period, point.value]]) / prob.scales
    # the period-1 branch is a curve of fixed points of P^2 too: leave along e made orthogonal to its tangent
    # (in the same scaled unknowns), whose hyperplane at the offset it crosses only at O(sqrt(offset))
    one = CycleProblem(cont.params, name, scales * np.r_[np.ones(prob.nx), 0.5, 1.0], mp.method, rtol, returns=n0)
    t1 = tangent(one.jacobian(w_pd), None)
    direction = np.concatenate([e, [0.0, 0.0]])
    direction = direction - (direction @ t1) * t1
    direction /= np.linalg.norm(direction)
    with _progress(max_points, progress, f"period-2 cycles in {name}") as bar:
        def tick(pt: Point) -> None:
            bar.update(1)
            bar.set_postfix_str(f"{name}={pt.data.params[name]:.6g}")

        last = ""
        for i in range(SWITCH_TRIES):
            h = offset / 2**i
            try:
                res = continue_branch(prob, w_pd + h * direction, direction, bounds=(lo, hi),
                                      stop_at=() if stop_at is None else (stop_at,), progress=tick,
                                      settings=replace(SETTINGS, ds=h, max_points=max_points))
            except ContinuationError as exc:
                last = str(exc)
                continue
            split = _split(prob, res.points[0].w, n0)
            if split > SPLIT_MIN * h:
                break
            last = (f"the first point (offset {h:g}) is an orbit of {n0} return(s): its {n0}-th return is "
                    f"{split:.2g} (scaled) from it")
        else:
            raise CycleError(f"no first period-2 orbit from the period-doubling point {name} = {point.value:.10g} "
                             f"(offsets {offset:g} to {offset / 2 ** (SWITCH_TRIES - 1):g} along the eigenvector of "
                             f"the multiplier {mu.real:.6g}): {last}")
    br, specials = _branch(prob, res, "period_doubling")
    start = replace(point, note=f"the doubled branch starts here: multiplier {mu.real:.9f} of the cycle of {n0} "
                                f"return(s), period 2 x {c.period:.9g} s")
    stats = dict(engine_runs=prob.runs, points=len(br.points), rtol=rtol, offset=h)
    return CycleContinuation(params=cont.params, name=name, unit=cont.unit, lo=lo, hi=hi, branches=[br],
                             special_points=[start, *specials], wall_time=time.perf_counter() - t0, stats=stats)

"""Profile likelihoods of the fitted parameters: each held on a grid, the others re-optimised.

For a parameter ``p`` of a fit, :func:`profile` holds it at each value of a
grid around the optimum and minimises the residual sum of squares over the
other free parameters, from the neighbouring grid point's optimum (the grid
is walked outward from the optimum on each side).  The profile is reported as
the likelihood-ratio statistic ``Delta chi^2(p) = (RSS(p) - RSS) / s^2`` with
``s^2 = RSS / (n - n_free)`` at the optimum (Gaussian errors of unknown
variance, scaled by the residual variance).  Its 68 % and 95 % intervals are
where ``Delta chi^2`` crosses :data:`LEVELS` (1 and 3.84), interpolated
linearly in ``sqrt(Delta chi^2)`` between grid points (exact for a parabola);
a side on which the profile stays below the level to the end of the grid (a bound of the range, or the grid's widest
extent) is *unbounded*.  The grid reaches :data:`WIDTH` linear standard errors
on each side, or a bound; a positive parameter whose linear error is as large
as its value (or infinite) is searched geometrically down to
``value / SPAN`` and up to ``value * SPAN``.

A parameter is *determined* when its 68 % interval is bounded on both sides,
and its linear (Jacobian) error is *trustworthy* when each half-width of the
68 % interval is within :data:`AGREEMENT` of it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from granfric.fitting.forward import LabParameter
from granfric.fitting.lsq import FitError, FitResult
from granfric.model.params import ParameterError

__all__ = ["AGREEMENT", "LEVELS", "Profile", "profile"]

#: Delta chi^2 of the 68 % and 95 % intervals (one parameter)
LEVELS = {"68%": 1.0, "95%": 3.84}
#: the grid's half-width in linear standard errors
WIDTH = 5.0
#: a positive parameter with no usable linear error is searched over value/SPAN .. value*SPAN
SPAN = 100.0
#: a linear error is trustworthy when both profile half-widths are within this fraction of it
AGREEMENT = 0.2
#: residual evaluations allowed per grid point, and the optimiser's tolerances there
PROFILE_NFEV = 60
PROFILE_TOL = 1e-8


@dataclass(frozen=True, eq=False)
class Profile:
    """The profile of one fitted parameter (lab units, ``unit``).

    Attributes
    ----------
    name, unit : str
    value, error : float
        The optimum and its linear 1-sigma error (Jacobian).
    grid, delta_chi2 : ndarray
        The values held, increasing, and ``Delta chi^2`` there (0 at the optimum).
    others : dict of str to ndarray
        The re-optimised values of the other free parameters along the grid.
    converged : ndarray of bool
        Whether each re-optimisation met its tolerances.
    intervals : dict
        ``"68%"`` and ``"95%"``: ``(low, high)``, None on an unbounded side.
    """

    name: str
    unit: str
    value: float
    error: float
    grid: np.ndarray
    delta_chi2: np.ndarray
    others: dict[str, np.ndarray]
    converged: np.ndarray
    intervals: dict[str, tuple[float | None, float | None]]

    @property
    def determined(self) -> bool:
        """The 68 % interval is bounded on both sides."""
        lo, hi = self.intervals["68%"]
        return lo is not None and hi is not None

    @property
    def half_widths(self) -> tuple[float | None, float | None]:
        """The 68 % interval's distances below and above the optimum (None: unbounded)."""
        lo, hi = self.intervals["68%"]
        return (None if lo is None else self.value - lo, None if hi is None else hi - self.value)

    @property
    def trustworthy(self) -> bool:
        """Both 68 % half-widths within :data:`AGREEMENT` of the linear error."""
        if not (self.determined and math.isfinite(self.error) and self.error > 0):
            return False
        return all(abs(h / self.error - 1.0) <= AGREEMENT for h in self.half_widths if h is not None)

    def describe(self) -> str:
        """One line: the intervals against the linear error, and the verdict."""
        lo, hi = self.intervals["68%"]
        below = "unbounded below" if lo is None else f"{lo:.6g}"
        above = "unbounded above" if hi is None else f"{hi:.6g}"
        lo95, hi95 = self.intervals["95%"]
        b95 = "unbounded below" if lo95 is None else f"{lo95:.6g}"
        a95 = "unbounded above" if hi95 is None else f"{hi95:.6g}"
        if not self.determined:
            verdict = "not determined by the data"
        elif self.trustworthy:
            verdict = "linear error trustworthy"
        else:
            h = self.half_widths
            verdict = f"linear error not trustworthy (profile -{h[0]:.3g} / +{h[1]:.3g})"
        return (f"{self.name:<8} = {self.value:.6g} +- {self.error:.3g} {self.unit}: profile 68% [{below}, "
                f"{above}], 95% [{b95}, {a95}]; {verdict}")

    def as_dict(self) -> dict:
        return {"value": self.value, "error": self.error, "unit": self.unit,
                "grid": self.grid.tolist(), "delta_chi2": self.delta_chi2.tolist(),
                "converged": self.converged.tolist(),
                "intervals": {k: {"low": lo, "high": hi, "unit": self.unit}
                              for k, (lo, hi) in self.intervals.items()},
                "half_widths": dict(zip(("below", "above"), self.half_widths)),
                "determined": self.determined, "linear_error_trustworthy": self.trustworthy,
                "others": {n: v.tolist() for n, v in self.others.items()}}


def _side_end(x: float, sigma: float, p: LabParameter, side: int) -> tuple[float, bool]:
    """``(far end, geometric)`` of one side of the grid."""
    bound = p.low if side < 0 else p.high
    positive = p.low is not None and p.low >= 0 and x > 0
    usable = math.isfinite(sigma) and sigma < abs(x) / 2 if positive else math.isfinite(sigma) and sigma > 0
    if usable:
        far = x + side * WIDTH * sigma
        if positive and side < 0 and far <= (p.low or 0.0):
            return max(x / SPAN, p.low or 0.0) if not p.low_open else x / SPAN, True
        if positive and side > 0 and far > SPAN * x:
            return SPAN * x, True
    elif positive:
        far = x / SPAN if side < 0 else x * SPAN
        return (far if bound is None else (max(far, bound) if side < 0 else min(far, bound))), True
    else:
        far = x + side * 10.0 * max(abs(x), 1e-6)
    if bound is not None:
        far = max(far, bound) if side < 0 else min(far, bound)
    return far, False


def _side_grid(x: float, sigma: float, p: LabParameter, side: int, m: int) -> np.ndarray:
    far, geometric = _side_end(x, sigma, p, side)
    if far == x or m == 0:
        return np.empty(0)
    j = np.arange(1, m + 1) / m
    return x * (far / x) ** j if geometric else x + (far - x) * j


def _crossing(grid: np.ndarray, chi: np.ndarray, level: float, side: int, i0: int) -> float | None:
    """The value where the profile first reaches ``level`` walking from index ``i0`` towards ``side``
    (interpolated in ``sqrt(max(Delta chi^2, 0))``)."""
    root = np.sqrt(np.clip(chi, 0.0, None))
    idx = range(i0 + side, grid.size if side > 0 else -1, side)
    prev = i0
    for i in idx:
        if chi[i] >= level:
            c0, c1 = root[prev], root[i]
            f = (math.sqrt(level) - c0) / (c1 - c0) if c1 != c0 else 0.0
            return float(grid[prev] + f * (grid[i] - grid[prev]))
        prev = i
    return None


def _walk(result: FitResult, name: str, values: np.ndarray) -> tuple[list[float], list[dict], list[bool]]:
    """RSS, the others' optimum and convergence at each of ``values``, each from the previous point's optimum."""
    prob = result.problem
    assert prob is not None
    others = [n for n in result.free if n != name]
    base = dict(result.values)
    rss, opt, ok = [], [], []
    for v in values:
        base[name] = float(v)
        if others:
            sol, _ = prob.solve(others, base, max_nfev=PROFILE_NFEV, tol=PROFILE_TOL)
            base.update(zip(others, sol.x.tolist()))
            r, good = sol.fun, bool(sol.success)
        else:
            r, good = prob.residual([], base)(np.empty(0)), True
        rss.append(float(r @ r))
        opt.append({n: base[n] for n in others})
        ok.append(good)
    return rss, opt, ok


def _one(result: FitResult, name: str, n: int) -> Profile:
    prob = result.problem
    assert prob is not None
    p = prob.exp.parameter(name)
    x, sigma = result.values[name], result.errors[name]
    m = (n - 1) // 2
    below, above = _side_grid(x, sigma, p, -1, m), _side_grid(x, sigma, p, +1, m)
    rss_b, opt_b, ok_b = _walk(result, name, below)
    rss_a, opt_a, ok_a = _walk(result, name, above)
    s2 = result.rss / max(result.n - len(result.free), 1)
    grid = np.concatenate([below[::-1], [x], above])
    rss = np.array([*rss_b[::-1], result.rss, *rss_a])
    chi = (rss - result.rss) / s2
    opts = [*opt_b[::-1], {k: result.values[k] for k in result.free if k != name}, *opt_a]
    i0 = below.size
    intervals = {k: (_crossing(grid, chi, lvl, -1, i0), _crossing(grid, chi, lvl, +1, i0))
                 for k, lvl in LEVELS.items()}
    others = {k: np.array([o[k] for o in opts]) for k in result.free if k != name}
    return Profile(name, p.unit, x, sigma, grid, chi, others, np.array([*ok_b[::-1], True, *ok_a]), intervals)


def profile(result: FitResult, names=None, n: int = 9) -> dict[str, Profile]:
    """The profile likelihood of each of ``names`` (default every fitted parameter) of the fit ``result``.

    Parameters
    ----------
    result : FitResult
        A fit made by :func:`granfric.fitting.lsq.fit` (it carries its least-squares problem).
    names : sequence of str, optional
        Fitted parameters to profile.
    n : int
        Grid points per profile, the optimum included (odd, >= 3).

    Returns
    -------
    dict of str to Profile

    Raises
    ------
    ParameterError
        A name that is not a fitted parameter of the fit, or ``n`` out of range.
    FitError
        A result without its least-squares problem.
    """
    if result.problem is None:
        raise FitError("this fit result does not carry its least-squares problem: profile a result of fit()")
    if not (isinstance(n, int) and n >= 3 and n % 2 == 1):
        raise ParameterError(f"n = {n!r}: need an odd number of grid points >= 3")
    names = list(result.free if names is None or len(names) == 0 else names)
    for name in names:
        if name not in result.free:
            raise ParameterError(f"profile {name!r}: not a fitted parameter of this fit; "
                                 f"fitted: {', '.join(result.free)}")
    return {name: _one(result, name, n) for name in names}

r"""The one rule that names the regime of a run: the attractor it ends on, judged on its late window.

Every classification in granfric goes through :func:`decide`:
:func:`granfric.summarize`, :func:`granfric.simulate_batch`, the phase diagrams
and the scenes.  A run is judged on its window ``[t_tr, t_end]`` (the part
after the transient), split into an early and a late half of length ``Delta``
each.  Measured on the window (:class:`Window`):

``rest_late``
    the slider is at rest (stuck) somewhere in the late half, or a stick or
    slip falls in it;
``amp_early``, ``amp_late``
    ``max v - min v`` over each half (m/s), from the samples *and* the located
    extrema of the run, so they do not depend on the output times;
``sigma``
    the largest real part of the eigenvalues of the Jacobian of the sliding
    field at the fixed point (Eq. 8), at the drive velocity of the end of the
    run (1/s); negative: the fixed point is linearly stable.

With ``r = amp_late / amp_early`` and ``quiet`` meaning ``amp_late <= floor V +
v_noise`` (``floor`` the noise of the method, :func:`noise_floor`; ``v_noise``
the velocity that a round-off of the force balance makes, :func:`velocity_noise`),
the rule is, in order:

``failed``
    a measurement is not finite;
``stick-slip``
    ``rest_late``, the slider having moved in the window; or at rest through
    the whole window at an unstable fixed point (it stuck, and cannot settle
    on the fixed point once it slips again); at rest through the whole window
    otherwise is ``undecided`` (no slip to judge);
``steady``
    the fixed point is stable and the run approaches it: ``quiet``, or the
    amplitude decays (``r < 1 - DECAY_TOL``) at least half as fast as the
    linear rate, ``log r <= LINEAR_FRACTION * sigma * Delta``;
``undecided``
    the attractor is not reached in the window: the amplitude still grows
    (``r > GROWTH``); or it decays around a stable fixed point more slowly
    than the linear rate allows (an approach to a cycle from outside, or a
    perturbation still in the nonlinear range); or the run is ``quiet`` at an
    unstable fixed point (the perturbation has not grown out of the noise);
``oscillating``
    otherwise: a sustained oscillation (``1 - DECAY_TOL <= r <= GROWTH``), or
    a decaying one around an unstable fixed point (the approach to a limit
    cycle from outside: the fixed point cannot be the attractor).

So ``steady`` is never given at an unstable fixed point or to a growing
oscillation, and ``undecided`` comes with its reason (run longer).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from granfric.model.quasistatic import friction_and_slope
from granfric.model.values import ModelParams

__all__ = ["DECAY_TOL", "GROWTH", "LINEAR_FRACTION", "REGIMES", "ROUNDOFF_FACTOR", "Verdict", "Window", "decide",
           "fixed_point_rate", "noise_floor", "roundoff_velocity",
           "velocity_noise"]

#: every regime :func:`decide` can return
REGIMES = ("steady", "oscillating", "stick-slip", "undecided", "failed")
#: a late amplitude below ``(1 - DECAY_TOL)`` times the early one is a decay
DECAY_TOL = 1e-3
#: a late amplitude above ``GROWTH`` times the early one is a growth
GROWTH = 1.25
#: a decay onto the fixed point is at least this fraction of its linear rate (in log amplitude)
LINEAR_FRACTION = 0.5
#: relative amplitude counted as at rest for the fixed-step RK4
RK4_FLOOR = 1e-12
#: velocity_noise: this many times the round-off velocity ``eps |F| / |dF/dv|`` at the fixed point
ROUNDOFF_FACTOR = 100.0
#: adaptive methods: amplitudes below this many times rtol are their error-control noise (the dense
#: output between steps, where the extrema are located, is measured at up to ~100 step tolerances off
#: for DOP853: a factor 10 of margin) ...
ADAPTIVE_FLOOR_RTOLS = 1e3
#: ... and never below this relative amplitude: at tight tolerances the dense output's own round-off
#: dominates (a run settled on a stable fixed point read 1.4e-9 V with DOP853 at rtol 1e-12, V = 0.6 mm/s)
DENSE_FLOOR = 1e-8


@dataclass(frozen=True)
class Window:
    """What :func:`decide` judges, measured on the window of one run (module docstring).

    Attributes
    ----------
    rest_late : bool
        At rest, or a stick or slip, in the late half of the window.
    amp_early, amp_late : float
        ``max v - min v`` over the early and the late half (m/s).
    V : float
        Velocity scale of the amplitudes: the largest drive velocity in the window (m/s).
    floor : float
        Relative amplitude counted as at rest (:func:`noise_floor`).
    sigma : float or None
        Largest real part of the fixed point's eigenvalues at the final drive
        velocity (1/s); ``-inf`` when the drive is held (the slider is at rest);
        None when unknown.
    half : float
        Length of each half of the window (s).
    v_noise : float
        Velocity amplitude that round-off alone makes at the fixed point (m/s),
        :func:`velocity_noise`; counted as at rest too.
    moved : bool
        The slider slid somewhere in the window (False: at rest through all of it).
    """

    rest_late: bool
    amp_early: float
    amp_late: float
    V: float
    floor: float
    sigma: float | None
    half: float
    v_noise: float = 0.0
    moved: bool = True


@dataclass(frozen=True)
class Verdict:
    """A regime and the sentence that says why."""

    regime: str
    reason: str


def _ratio(w: Window) -> float:
    """``amp_late / amp_early`` (inf when the early half is flat and the late one is not)."""
    if w.amp_early > 0:
        return w.amp_late / w.amp_early
    return 1.0 if w.amp_late == 0 else math.inf


def _approaches_fixed_point(w: Window, r: float) -> bool:
    """The amplitude decays at least ``LINEAR_FRACTION`` times as fast as the fixed point's linear rate."""
    assert w.sigma is not None
    if r <= 0.0 or math.isinf(w.sigma):
        return True
    return math.log(r) <= LINEAR_FRACTION * w.sigma * w.half


def _finite(w: Window) -> bool:
    """Every measurement is finite (sigma may be -inf or None)."""
    return all(math.isfinite(x) for x in (w.amp_early, w.amp_late, w.V, w.half)) and \
        (w.sigma is None or not math.isnan(w.sigma))


def _sigma_text(w: Window) -> str:
    """``max Re lambda`` of the fixed point, in words."""
    if w.sigma is None:
        return "fixed point unknown"
    if math.isinf(w.sigma):
        return "drive held, slider at rest"
    return f"fixed point {'stable' if w.sigma < 0 else 'unstable'} (max Re lambda = {w.sigma:.4g} /s)"


def decide(w: Window) -> Verdict:
    """The regime of a run from its window measurements, by the rule of the module docstring.

    Parameters
    ----------
    w : Window

    Returns
    -------
    Verdict
        ``regime`` in :data:`REGIMES` and the reason in one sentence.
    """
    if not _finite(w):
        return Verdict("failed", "a window measurement is not finite")
    if w.rest_late and not w.moved:
        if w.sigma is not None and w.sigma > 0:
            return Verdict("stick-slip", f"the slider is at rest through the whole window and the {_sigma_text(w)}:"
                           " it cannot settle on it")
        return Verdict("undecided", "the slider is at rest through the whole window: no slip to judge, run longer")
    if w.rest_late:
        return Verdict("stick-slip", "the slider is at rest in the late half of the window")
    r = _ratio(w)
    quiet = w.amp_late <= w.floor * w.V + w.v_noise
    fp = _sigma_text(w)
    stable = w.sigma is not None and w.sigma < 0
    if stable and (quiet or (r < 1.0 - DECAY_TOL and _approaches_fixed_point(w, r))):
        what = "at rest within the noise floor" if quiet else f"the v amplitude decays (late/early = {r:.4g})"
        return Verdict("steady", f"{fp}; {what}")
    if quiet:
        return Verdict("undecided", f"{fp}, but the oscillation is within the noise floor: run longer")
    if r > GROWTH:
        return Verdict("undecided", f"the v amplitude still grows (late/early = {r:.4g} > {GROWTH:g}): "
                       "the attractor is not reached, run longer")
    if stable and r < 1.0 - DECAY_TOL:
        lin = math.exp(w.sigma * w.half) if w.sigma is not None else float("nan")
        return Verdict("undecided", f"{fp}, but the v amplitude decays more slowly (late/early = {r:.4g}) "
                       f"than its linear rate allows ({lin:.4g}): approaching a cycle, or still nonlinear; "
                       "run longer")
    if w.sigma is None and r < 1.0 - DECAY_TOL:
        return Verdict("undecided", f"{fp}: a decaying oscillation cannot be told from an approach to a cycle")
    if r < 1.0 - DECAY_TOL:
        return Verdict("oscillating", f"{fp}; the oscillation decays onto a cycle (late/early = {r:.4g})")
    return Verdict("oscillating", f"{fp}; sustained oscillation (late/early = {r:.4g})")


def noise_floor(method: str | None, rtol: float | None) -> float:
    """The relative v amplitude counted as at rest for a run of ``method`` at ``rtol``.

    ``RK4_FLOOR`` (1e-12) for the fixed-step RK4 (or an unknown method without
    a tolerance), else ``ADAPTIVE_FLOOR_RTOLS * rtol`` (error-control noise,
    1e3 rtol), at least ``DENSE_FLOOR`` (1e-8, the dense output's round-off).
    """
    if method == "rk4" or rtol is None:
        return RK4_FLOOR
    return max(DENSE_FLOOR, ADAPTIVE_FLOOR_RTOLS * float(rtol))


def fixed_point_rate(params: ModelParams, V: float | None = None, inertia: bool = True) -> float | None:
    """Largest real part of the eigenvalues of the sliding field's Jacobian at steady sliding (1/s), any model.

    Parameters
    ----------
    params : ModelParams
        The values of any model (the paper's ``Params`` too).
    V : float, optional
        Drive velocity (m/s), default ``params["V"]``; ``0`` (held) gives ``-inf``.
    inertia : bool
        The inertial field, or the quasi-static one.

    Returns
    -------
    float or None
        Negative iff the fixed point is linearly stable; None if it cannot be
        evaluated (no fixed point, a singular evaluation).
    """
    from granfric.analysis.hopf import jacobian_at
    from granfric.model.params import ParameterError
    if V is not None and V == 0.0:
        return -math.inf
    p = params if V is None or params["V"] == V else params.replace(V=float(V))
    try:
        out = float(np.max(np.linalg.eigvals(jacobian_at(p, bool(inertia))).real))
    except (ValueError, ArithmeticError, np.linalg.LinAlgError, ParameterError):
        return None
    return out if math.isfinite(out) else None


def roundoff_velocity(F: float, dF: float) -> float:
    """:data:`ROUNDOFF_FACTOR` ``eps |F| / |dF/dv|`` (m/s): the velocity a round-off of the friction ``F``
    moves against the damping ``dF/dv``; 0 where there is no damping or the ratio is not finite."""
    F, dF = abs(F), abs(dF)
    if not (dF > 0 and math.isfinite(F / dF)):
        return 0.0
    return ROUNDOFF_FACTOR * float(np.finfo(float).eps) * F / dF


def velocity_noise(params: ModelParams, V: float | None = None) -> float:
    """The velocity amplitude that round-off alone makes at steady sliding (m/s), any model.

    A relative round-off ``eps`` of the friction ``F`` in the force balance
    ``m dv/dt = k s - F(v, q)`` moves the velocity by ``eps |F| / |dF/dv|``
    (the velocity the damping ``dF/dv`` needs to absorb it); this is
    :data:`ROUNDOFF_FACTOR` times that, at steady sliding (Eq. 8) at drive
    velocity ``V`` (default ``params["V"]``).  It matters where ``V`` is tiny
    against ``|F| / |dF/dv|``; 0 where it cannot be evaluated (no damping, ``V = 0``).
    """
    from granfric.analysis.hopf import steady_values
    from granfric.model.params import ParameterError
    if V is not None and V == 0.0:
        return 0.0
    p = params if V is None or params["V"] == V else params.replace(V=float(V))
    values = [p[n] for n in p.model.parameter_names]
    try:
        y = np.asarray(steady_values(p)[0], dtype=float)
        with np.errstate(all="ignore"):
            F, dF = (abs(float(x)) for x in friction_and_slope(p.model)(y[1], *y[2:], *values))
    except (ValueError, ArithmeticError, ParameterError):
        return 0.0
    return roundoff_velocity(F, dF)

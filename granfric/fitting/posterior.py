"""The Bayesian posterior of a fit's free parameters by MCMC (emcee) on the compiled forward model.

:func:`posterior` samples ``p(x | data)`` of the free parameters ``x`` of a
:class:`~granfric.fitting.lsq.FitResult` with emcee's affine-invariant ensemble
sampler (Foreman-Mackey et al. 2013, PASP 125, 306; the stretch move of
Goodman & Weare 2010, Comm. Appl. Math. Comput. Sci. 5, 65).

Likelihood: the weighted residuals ``r_i(x) = w_i (mu_i - mu(t_i; x))`` are
independent Gaussians of one unknown variance ``s^2``.  With the scale-invariant
(Jeffreys) prior ``p(s) ~ 1/s`` the noise is *marginalised* analytically,

    p(x | data) ~ prior(x) * int s^(-n-1) exp(-RSS(x) / (2 s^2)) ds ~ prior(x) * RSS(x)^(-n/2),

so ``ln p = -(n/2) ln RSS(x)``: the noise level is not fixed at the fit's
residual variance (which would understate the errors of a short record) and
costs no extra dimension of the chain.  Near the optimum ``ln RSS ~ ln RSS_min
+ Delta RSS / RSS_min``, so a near-linear problem has the Gaussian posterior of
covariance ``(RSS_min / n) (J^T J)^-1``: the fit's linear covariance times
``(n - p)/n``.  Prior: flat inside each parameter's range of the model file (the
fit's bounds; open ends excluded), improper where a range is unbounded.  A
forward run that fails (:class:`~granfric.model.errors.GranfricError`) has
``ln p = -inf``.

Walkers start in a ball around the optimum: each coordinate ``x_j + BALL
sigma_j z`` (``z`` standard normal, ``sigma_j`` the linear error), or ``x_j +
BALL_SCALE max(|x_j|, floor) z`` for a parameter whose linear error is infinite
or larger than its value; clipped into the range.  The chain's integrated
autocorrelation time ``tau`` per parameter is emcee's estimate (Goodman & Weare
2010, Sec. 3; Sokal's window); the result says when the kept chain is shorter
than :data:`TAU_FACTOR` ``tau`` (then its quantiles are rough).
"""
from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from granfric.fitting.lsq import FitError, FitResult, _scale
from granfric.model.errors import GranfricError
from granfric.model.params import ParameterError

__all__ = ["BALL", "BALL_SCALE", "QUANTILES", "TAU_FACTOR", "MCMCUnavailable", "Posterior", "fit_posterior",
           "posterior", "require_emcee"]

#: the starting ball's radius in linear errors
BALL = 0.3
#: the ball's radius in units of the value's magnitude where the linear error is not usable
BALL_SCALE = 0.01
#: the chain is called long enough when it is at least this many autocorrelation times
TAU_FACTOR = 50
#: reported quantiles (fractions)
QUANTILES = (0.025, 0.16, 0.5, 0.84, 0.975)
#: tries to draw a starting ball in which every walker has a finite probability
START_TRIES = 20


class MCMCUnavailable(GranfricError, ImportError):
    """emcee is not installed."""


def require_emcee():
    """The emcee module, or :class:`MCMCUnavailable` saying how to install it."""
    try:
        import emcee
    except ImportError:
        raise MCMCUnavailable("the MCMC posterior needs emcee: pip install emcee (or pip install "
                              "'granfric[fit]')") from None
    return emcee


@dataclass(frozen=True, eq=False)
class Posterior:
    """Samples of the posterior of a fit's free parameters (lab units, ``units``).

    Attributes
    ----------
    names : tuple of str
        The sampled parameters (the fit's free ones), the order of the chain's last axis.
    units : dict
    chain : ndarray, shape (kept steps, walkers, parameters)
        After the burn-in, thinned.
    acceptance : float
        Mean acceptance fraction of the walkers (over every step, burn-in included).
    tau : dict
        Integrated autocorrelation time of each parameter (steps, before thinning).
    long_enough : bool
        The kept chain is at least :data:`TAU_FACTOR` times the largest ``tau``.
    warning : str
        Empty, or what is wrong with the chain.
    median, q16, q84, q025, q975 : dict
        Quantiles of each parameter's marginal.
    correlation : ndarray
        Correlation matrix of the samples (order of ``names``).
    optimum, linear_error : dict
        The fit's values and linear 1-sigma errors.
    walkers, steps, burn, thin, seed : int
        ``steps`` counts every step, the ``burn`` discarded included.
    n_forward, n_failed : int
        Forward runs made, and those that failed (``ln p = -inf``).
    seconds : float
    """

    names: tuple[str, ...]
    units: dict[str, str]
    chain: np.ndarray = field(repr=False)
    acceptance: float
    tau: dict[str, float]
    long_enough: bool
    warning: str
    median: dict[str, float]
    q16: dict[str, float]
    q84: dict[str, float]
    q025: dict[str, float]
    q975: dict[str, float]
    correlation: np.ndarray
    optimum: dict[str, float]
    linear_error: dict[str, float]
    walkers: int
    steps: int
    burn: int
    thin: int
    seed: int
    n_forward: int
    n_failed: int
    seconds: float

    @property
    def samples(self) -> np.ndarray:
        """The kept chain flattened: shape (samples, parameters)."""
        return self.chain.reshape(-1, len(self.names))

    def half_widths(self, name: str) -> tuple[float, float]:
        """The 16 % and 84 % quantiles' distances below and above the median."""
        return self.median[name] - self.q16[name], self.q84[name] - self.median[name]

    def describe(self) -> list[str]:
        """Lines of text: the chain, then each parameter's median and quantiles against its linear error."""
        taus = ", ".join(f"{n} {t:.3g}" for n, t in self.tau.items())
        out = [f"MCMC posterior (emcee, {self.walkers} walkers x {self.steps} steps, burn-in {self.burn}, thin "
               f"{self.thin}; {self.samples.shape[0]} samples, acceptance {self.acceptance:.2f}, {self.seconds:.3g} s)",
               f"  autocorrelation time (steps): {taus}"]
        if self.warning:
            out.append(f"  warning: {self.warning}")
        for n in self.names:
            lo, hi = self.half_widths(n)
            out.append(f"  {n:<8} median {self.median[n]:<12.6g} 68% [{self.q16[n]:.6g}, {self.q84[n]:.6g}] "
                       f"(-{lo:.3g} / +{hi:.3g}), 95% [{self.q025[n]:.6g}, {self.q975[n]:.6g}] {self.units[n]}; "
                       f"linear +- {self.linear_error[n]:.3g}")
        return out

    def as_dict(self) -> dict:
        """The JSON content (every value with its unit; the samples left out)."""
        params = {n: {"unit": self.units[n], "median": self.median[n], "q16": self.q16[n], "q84": self.q84[n],
                      "q2.5": self.q025[n], "q97.5": self.q975[n], "tau": self.tau[n],
                      "optimum": self.optimum[n], "linear_error": self.linear_error[n]} for n in self.names}
        return {"parameters": params, "order": list(self.names), "correlation": self.correlation.tolist(),
                "acceptance": self.acceptance, "tau_unit": "steps", "long_enough": self.long_enough,
                "warning": self.warning, "walkers": self.walkers, "steps": self.steps, "burn": self.burn,
                "thin": self.thin, "seed": self.seed, "samples": int(self.samples.shape[0]),
                "n_forward": self.n_forward, "n_failed": self.n_failed,
                "seconds": {"value": self.seconds, "unit": "s"},
                "likelihood": "Gaussian, noise variance marginalised (Jeffreys prior): ln p = -(n/2) ln RSS",
                "prior": "flat inside each parameter's range of the model file"}


class _LogProb:
    """``ln p(x | data) = -(n/2) ln RSS(x)`` inside the ranges, ``-inf`` outside or where the run fails."""

    def __init__(self, result: FitResult):
        prob = result.problem
        assert prob is not None
        self.exp, self.mu, self.w = prob.exp, prob.data.friction, prob.w
        self.names, self.base = list(result.free), dict(result.values)
        self.params = [self.exp.parameter(n) for n in self.names]
        self.n_forward = self.n_failed = 0

    def inside(self, x: np.ndarray) -> bool:
        for p, v in zip(self.params, x):
            if not math.isfinite(v):
                return False
            if p.low is not None and (v <= p.low if p.low_open else v < p.low):
                return False
            if p.high is not None and (v >= p.high if p.high_open else v > p.high):
                return False
        return True

    def __call__(self, x: np.ndarray) -> float:
        if not self.inside(x):
            return -math.inf
        self.n_forward += 1
        try:
            mu = self.exp.friction({**self.base, **dict(zip(self.names, x.tolist()))})
        except GranfricError:
            self.n_failed += 1
            return -math.inf
        r = self.w * (self.mu - mu)
        rss = float(r @ r)
        return -0.5 * self.mu.size * math.log(rss) if math.isfinite(rss) and rss > 0 else -math.inf


def _ball(result: FitResult, logp: _LogProb, walkers: int, rng: np.random.Generator) -> np.ndarray:
    """Starting positions ``(walkers, parameters)`` around the optimum, each with a finite ``ln p``."""
    x0 = np.array([result.values[n] for n in logp.names])
    err = np.array([result.errors[n] for n in logp.names])
    scale = np.array([_scale(n, v) for n, v in zip(logp.names, x0)])
    usable = np.isfinite(err) & (err > 0) & (err < np.maximum(np.abs(x0), scale))
    radius = np.where(usable, BALL * np.where(usable, err, 0.0), BALL_SCALE * scale)
    lo = np.array([-np.inf if p.low is None else p.low for p in logp.params])
    hi = np.array([np.inf if p.high is None else p.high for p in logp.params])
    pad = 1e-9 * scale
    pos = np.empty((walkers, x0.size))
    todo = np.arange(walkers)
    for _ in range(START_TRIES):
        trial = np.clip(x0 + radius * rng.standard_normal((todo.size, x0.size)), lo + pad, hi - pad)
        good = np.array([math.isfinite(logp(x)) for x in trial], dtype=bool)
        pos[todo[good]] = trial[good]
        todo = todo[~good]
        if todo.size == 0:
            return pos
    raise FitError(f"the posterior's starting ball: the forward model fails or leaves the ranges at {todo.size} "
                   f"of {walkers} walkers around the optimum of {result.model!r}")


def _autocorr(sampler, burn: int) -> tuple[np.ndarray, bool, str]:
    """``(tau per parameter, long enough, warning)`` from emcee's estimate on the chain after ``burn``."""
    kept = sampler.iteration - burn
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tau = np.asarray(sampler.get_autocorr_time(discard=burn, tol=0, quiet=True), dtype=float)
    worst = float(np.nanmax(tau)) if np.any(np.isfinite(tau)) else math.inf
    if kept >= TAU_FACTOR * worst:
        return tau, True, ""
    return tau, False, (f"the kept chain ({kept} steps) is shorter than {TAU_FACTOR} autocorrelation times "
                        f"({TAU_FACTOR} x {worst:.3g} steps): the quantiles are rough; run more --steps")


def _check(walkers: int, steps: int, burn: int, ndim: int, thin: int | None) -> None:
    if not (isinstance(walkers, int) and walkers >= 2 * ndim and walkers % 2 == 0):
        raise ParameterError(f"walkers = {walkers!r}: need an even number >= {2 * ndim} (twice the {ndim} "
                             f"free parameters)")
    if not (isinstance(burn, int) and burn >= 0):
        raise ParameterError(f"burn = {burn!r}: need an integer >= 0")
    if not (isinstance(steps, int) and steps > burn + 1):
        raise ParameterError(f"steps = {steps!r}: need an integer > burn + 1 = {burn + 1}")
    if thin is not None and not (isinstance(thin, int) and thin >= 1):
        raise ParameterError(f"thin = {thin!r}: need an integer >= 1 (or None: half the shortest "
                             f"autocorrelation time)")


def posterior(result: FitResult, *, walkers: int = 24, steps: int = 600, burn: int = 200, seed: int = 0,
              thin: int | None = None, progress: bool = False) -> Posterior:
    """Sample the posterior of the free parameters of the fit ``result`` with emcee (module docstring).

    Parameters
    ----------
    result : FitResult
        A fit made by :func:`granfric.fitting.lsq.fit` (it carries its problem and forward model).
    walkers : int
        Walkers of the ensemble (even, at least twice the free parameters).
    steps : int
        Steps of every walker, the burn-in included.
    burn : int
        Steps discarded at the start.
    seed : int
        Seed of the starting ball and of the sampler's moves.
    thin : int, optional
        Keep every ``thin``-th step after the burn-in; default half the shortest autocorrelation time.
    progress : bool
        Show a tqdm progress bar.

    Returns
    -------
    Posterior

    Raises
    ------
    MCMCUnavailable
        emcee is not installed.
    ParameterError
        ``walkers``, ``steps``, ``burn`` or ``thin`` out of range.
    FitError
        A result without its problem, or no finite starting ball.
    """
    emcee = require_emcee()
    if result.problem is None:
        raise FitError("this fit result does not carry its least-squares problem: sample a result of fit()")
    clock = time.perf_counter()
    logp = _LogProb(result)
    ndim = len(logp.names)
    _check(walkers, steps, burn, ndim, thin)
    rng = np.random.default_rng(seed)
    start = _ball(result, logp, walkers, rng)
    sampler = emcee.EnsembleSampler(walkers, ndim, logp)
    sampler.random_state = np.random.RandomState(seed).get_state()
    sampler.run_mcmc(start, steps, progress=progress)
    tau, long_enough, warning = _autocorr(sampler, burn)
    finite = tau[np.isfinite(tau)]
    step = thin if thin is not None else max(1, int(0.5 * finite.min())) if finite.size else 1
    chain = sampler.get_chain(discard=burn, thin=step)
    return _summarise(result, logp, chain, sampler, tau, long_enough, warning,
                      (walkers, steps, burn, step, seed), time.perf_counter() - clock)


def _summarise(result: FitResult, logp: _LogProb, chain: np.ndarray, sampler, tau: np.ndarray, long_enough: bool,
               warning: str, sizes: tuple[int, int, int, int, int], seconds: float) -> Posterior:
    names = tuple(logp.names)
    flat = chain.reshape(-1, len(names))
    q = np.quantile(flat, QUANTILES, axis=0)
    per = [dict(zip(names, row.tolist())) for row in q]
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = np.atleast_2d(np.corrcoef(flat, rowvar=False)) if flat.shape[0] > 1 else np.full((1, 1), np.nan)
    walkers, steps, burn, thin, seed = sizes
    return Posterior(
        names=names, units={n: result.units[n] for n in names}, chain=chain,
        acceptance=float(np.mean(sampler.acceptance_fraction)), tau=dict(zip(names, tau.tolist())),
        long_enough=long_enough, warning=warning, q025=per[0], q16=per[1], median=per[2], q84=per[3], q975=per[4],
        correlation=corr, optimum={n: result.values[n] for n in names},
        linear_error={n: result.errors[n] for n in names}, walkers=walkers, steps=steps, burn=burn, thin=thin,
        seed=seed, n_forward=logp.n_forward, n_failed=logp.n_failed, seconds=seconds)


#: the public name of :func:`posterior` in the flat API (``granfric.fit_posterior``)
fit_posterior = posterior

r"""Criticality of the granular model's Hopf bifurcation; Bautin points; quasi-static centre.

Inertial model (Eqs. 1-3, state ``(s, v, z)``, SI).  Along the Hopf curve
:math:`k = k^*(V)` of Eq. (9) (the Routh-Hurwitz condition :math:`a_2 a_1 = a_0`
of the cubic characteristic polynomial, :math:`\omega^2 = a_1`), the first
Lyapunov coefficient is computed with :mod:`granfric.analysis.normal_form` (Kuznetsov's
projection formula, unit-norm eigenvector in SI state coordinates
``(s [m], v [m/s], z [m])``, ``l1 = Re(c1)/omega``; only its sign is
coordinate independent).  The field is quadratic in the state, so its
multilinear forms are ``A`` and ``B`` only; they are derived once
symbolically with the parameters as symbols and generated into numpy
functions (:mod:`granfric.analysis.generated`: ``sympy.lambdify`` with common-
subexpression elimination, cached on disk), vectorised over the points of the
curve; the curve and :func:`hopf_summary` then need neither sympy nor scipy.

Quasi-static model (m = 0, state ``(s, z)``).  With :math:`u = z_m - z` the
model is the Liénard equation

.. math::

    \ddot u + \Big(\gamma + \frac{kR}{\nu u}\Big)\dot u
      + \frac{k}{\nu}\Big(V + \frac R\eta\Big)\Big(1 - \frac{u_c}{u}\Big) = 0,
    \qquad \gamma = \frac1\eta - \frac{\beta}{R\nu},\quad u_c = \frac{z_m R}{R + \eta V}.

At :math:`k = k^*_{qs}` (Eq. 10), :math:`F(u) = \int f = c\,H(u)` with
:math:`H = \int h`, :math:`c = \gamma\nu\eta/(k(R + \eta V))`, and the system has the
exact first integral (:func:`quasistatic_first_integral`)

.. math::

    G = (1 + c\,\dot u)\,\exp\!\big(-c\,\dot u - c^2 H(u)\big),\qquad
    H(u) = \frac{k}{\nu}\Big(V + \frac R\eta\Big)\big(u - u_c\ln u\big),

whose level sets around the fixed point are closed: the critical quasi-static
system is a **nonlinear centre**, so every Lyapunov coefficient vanishes (the
paper's "reduces to zero", Sec. IV B, is exact to all orders) and the Hopf
bifurcation of the quasi-static model is degenerate (vertical): the periodic
orbits all exist at the single value k = k*.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cache
from typing import TYPE_CHECKING

import numpy as np

from granfric.analysis import generated
from granfric.analysis.enclosure import EnclosureError, ball_bounds, criticality_from_enclosure
from granfric.analysis.lyapunov import NumericForms, criticality_label, lyapunov_core
from granfric.analysis.numeric import k_star as core_k_star
from granfric.analysis.numeric import lambdified
from granfric.model.params import PARAM_INFO, ParameterError, Params

if TYPE_CHECKING:
    import sympy as sp

__all__ = [
    "BautinPoint",
    "HopfCurve",
    "bautin_points",
    "criticality_segments",
    "hopf_curve",
    "hopf_eigenvector",
    "hopf_summary",
    "quasistatic_first_integral",
    "quasistatic_k_star",
    "quasistatic_k_star_symbolic",
    "quasistatic_l1",
    "reported_l1",
]

#: parameter names in the argument order of every generated function
_PNAMES = tuple(PARAM_INFO)
#: relative tolerance on the real part of the critical pair along the curve
PAIR_TOL = 1e-7
#: ``hopf_curve(certify=...)``: ball enclosures where the double estimate cannot decide, everywhere, or nowhere
CERTIFY_MODES = ("auto", "all", "none")
#: why the quasi-static Hopf point is degenerate (l1 = 0 by derivation)
QS_DEGENERATE = ("quasi-static model at k = k*_qs (Eq. 10): a Lienard equation with an exact first integral, "
                 "a nonlinear centre, so l1 and every higher coefficient vanish")


# ---------------------------------------------------------------------------
# preparation (once per model variant)
# ---------------------------------------------------------------------------
@cache
def _numeric(stress_coupled: bool) -> dict:
    """The generated numpy functions the inertial curve evaluates: k* (Eq. 9), omega^2, fixed point, forms."""
    mod = generated.module("hopf", True, stress_coupled)
    return dict(kstar_fn=lambdified("k_star", True, stress_coupled),
                omega2_fn=lambdified("omega_sq", True, stress_coupled),
                fp_fn=mod.fixed_point, forms=NumericForms(mod.forms, mod.FORMS_N, mod.FORMS_ORDER))


@cache
def _inertial(stress_coupled: bool) -> dict:
    """:func:`_numeric` with the symbolic field, fixed point (Eq. 8), k* (Eq. 9) and the mpmath route."""
    import sympy as sp

    from granfric.model.derivation import derive
    from granfric.model.equations import PARAM_SYMBOLS, field, state_symbols
    f = field(True, stress_coupled)
    st = state_symbols(True)
    d = derive(True, stress_coupled)  # fixed point (Eq. 8), k* (Eq. 9), omega^2: one derivation
    fp = dict(zip(st, (d["fp_s"], d["fp_v"], d["fp_z"])))
    args = list(PARAM_SYMBOLS)
    # high-precision route (mpmath) for the Bautin refinement: the field is quadratic,
    # so the multilinear forms are A(x) and a constant B
    Jx = sp.Matrix(f).jacobian(st)
    T2 = [[[sp.diff(f[i], st[j], st[l]) for l in range(3)] for j in range(3)] for i in range(3)]
    if any(sp.diff(e, x_) != 0 for row in T2 for r_ in row for e in r_ for x_ in st):  # pragma: no cover
        raise AssertionError("the inertial field is expected to be quadratic in the state")
    mp_fns = dict(
        kstar=sp.lambdify(args, d["k_star"], modules="mpmath"),
        fp=sp.lambdify(args, [fp[x_] for x_ in st], modules="mpmath"),
        J=sp.lambdify(list(st) + args, Jx, modules="mpmath"),
        T2=sp.lambdify(args, T2, modules="mpmath"),
    )
    return dict(mp=mp_fns, field=f, state=st, fixed_point=fp, kstar=d["k_star"], omega2=d["omega_sq"],
                **_numeric(stress_coupled))


def _param_arrays(params: Params, **over) -> list[np.ndarray]:
    d = params.as_dict()
    d.update(over)
    return [np.asarray(d[n_], dtype=float) for n_ in _PNAMES]


def _k_star(params: Params, V: np.ndarray) -> np.ndarray:
    """Inertial k*(V), Eq. (9) (:func:`granfric.k_star`; the raw expression when A != 0)."""
    if not params.stress_coupled:
        return np.asarray(core_k_star(params, V=V), dtype=float)
    fn = _numeric(params.stress_coupled)["kstar_fn"]
    return np.broadcast_to(np.asarray(fn(*_param_arrays(params, V=V)), dtype=float), V.shape)


# ---------------------------------------------------------------------------
# Hopf curve
# ---------------------------------------------------------------------------
def criticality_segments(V, labels) -> list[tuple[float, float, str]]:
    """Maximal runs of equal labels along ``V``: ``[(V_first, V_last, label), ...]``."""
    out: list[tuple[float, float, str]] = []
    for Vi, c in zip(V, labels):
        if out and out[-1][2] == c:
            out[-1] = (out[-1][0], float(Vi), str(c))
        else:
            out.append((float(Vi), float(Vi), str(c)))
    return out


def reported_l1(l1: float, l1_err: float, lo: float, hi: float, certified: bool) -> dict:
    """The l1 a result states: the double with its error estimate, unless a rigorous enclosure ``[lo, hi]``
    excludes it; then the enclosure's midpoint and half-width, so that the value never contradicts the
    label taken from the enclosure.  ``l1_route`` says which.
    """
    if certified and not lo <= l1 <= hi:
        return dict(l1=0.5 * (lo + hi), l1_err=0.5 * (hi - lo), l1_route="enclosure midpoint (the double lay "
                    "outside the rigorous enclosure)")
    return dict(l1=float(l1), l1_err=float(l1_err), l1_route="double")


@dataclass(frozen=True)
class HopfCurve:
    """The inertial Hopf curve k*(V) with its normal-form data (SI).

    Attributes
    ----------
    V, k_star, omega, l1, l1_err : ndarray
        Points where a Hopf point exists (k* > 0 and omega^2 = a1 > 0).
        ``l1`` as in :mod:`granfric.analysis.normal_form`; ``l1_err`` its round-off scale.
    criticality : ndarray of str
        'subcritical' / 'supercritical' / 'undecided' per point: from the
        enclosure where ``certified``, else from the sign of l1 against its error
        estimate ``l1_err``.
    excluded_V : ndarray
        Requested velocities with no Hopf point (k* <= 0 or omega^2 <= 0).
    l1_lo, l1_hi : ndarray
        Rigorous enclosure of l1 (ball arithmetic) where ``certified``, NaN elsewhere.
    certified : ndarray of bool
        Points whose label comes from a ball enclosure.
    """

    V: np.ndarray
    k_star: np.ndarray
    omega: np.ndarray
    l1: np.ndarray
    l1_err: np.ndarray
    criticality: np.ndarray
    excluded_V: np.ndarray
    l1_lo: np.ndarray = field(default_factory=lambda: np.empty(0))
    l1_hi: np.ndarray = field(default_factory=lambda: np.empty(0))
    certified: np.ndarray = field(default_factory=lambda: np.empty(0, dtype=bool))

    def segments(self) -> list[tuple[float, float, str]]:
        """Maximal runs of equal criticality: ``[(V_first, V_last, label), ...]``."""
        return criticality_segments(self.V, self.criticality)

    def points(self) -> list[dict]:
        """JSON-ready list of ``{V, k_star, omega, l1, l1_err, l1_route, l1_enclosure, certified, criticality}``.

        ``l1_enclosure`` is ``[lo, hi]`` where certified, else None; ``l1`` is :func:`reported_l1`'s.
        """
        cert = self.certified if len(self.certified) == len(self.V) else np.zeros(len(self.V), dtype=bool)
        out = []
        for i in range(len(self.V)):
            enc = [float(self.l1_lo[i]), float(self.l1_hi[i])] if cert[i] else None
            l1 = reported_l1(float(self.l1[i]), float(self.l1_err[i]), float(self.l1_lo[i]) if cert[i] else 0.0,
                             float(self.l1_hi[i]) if cert[i] else 0.0, bool(cert[i]))
            out.append(dict(V=float(self.V[i]), k_star=float(self.k_star[i]), omega=float(self.omega[i]), **l1,
                            l1_enclosure=enc, certified=bool(cert[i]), criticality=str(self.criticality[i])))
        return out


def _curve_core(params: Params, V: np.ndarray):
    """k*, omega^2, the mask of genuine points and the :func:`lyapunov_core` result along k = k*(V)."""
    sym = _numeric(params.stress_coupled)
    ks = _k_star(params, V)
    with np.errstate(invalid="ignore"):
        pa = _param_arrays(params, V=V, k=np.where(ks > 0, ks, 1.0))
        om2 = np.broadcast_to(np.asarray(sym["omega2_fn"](*pa), dtype=float), V.shape)
    ok = np.isfinite(ks) & (ks > 0) & np.isfinite(om2) & (om2 > 0)
    fp = [np.broadcast_to(np.asarray(c_, dtype=float), V.shape) for c_ in sym["fp_fn"](*pa)]
    vals = sym["forms"].evaluate_args(*fp, *pa)
    res = lyapunov_core(vals[1], vals[2:], tol=PAIR_TOL)
    ok &= res["status"] == 0
    return ks, om2, ok, res


def hopf_curve(params: Params, V, *, certify: str = "auto") -> HopfCurve:
    """First Lyapunov coefficient along the inertial Hopf curve k = k*(V).

    The vectorised double route gives l1 and its error estimate at every point;
    where the estimate cannot decide the sign (``certify='auto'``), or at every
    point (``'all'``), l1 is enclosed in ball arithmetic
    (:func:`granfric.analysis.hopf_balls.curve_enclosure`) and the label
    follows the enclosure; ``'none'`` keeps the double route only.

    Parameters
    ----------
    params : Params
        Parameters (SI); ``params.k`` and ``params.V`` are ignored (k = k*(V)).
        Needs ``m > 0`` (inertia): the quasi-static Hopf point is a centre,
        see :func:`quasistatic_first_integral`.
    V : array_like
        Drive velocities (m/s), > 0.
    certify : {'auto', 'all', 'none'}
        Where to enclose l1 in balls.

    Returns
    -------
    HopfCurve
        Only the velocities that have a Hopf point; the others in ``excluded_V``.

    Raises
    ------
    ParameterError
        For m = 0, non-positive or non-finite V, or when no V has a Hopf point.
    """
    if params.quasistatic:
        raise ParameterError("hopf_curve needs inertia (m > 0); the quasi-static Hopf point is a "
                             "nonlinear centre (l1 = 0 exactly), see quasistatic_first_integral")
    if certify not in CERTIFY_MODES:
        raise ParameterError(f"certify must be one of {', '.join(CERTIFY_MODES)}, got {certify!r}")
    V = np.atleast_1d(np.asarray(V, dtype=float))
    if V.ndim != 1 or not np.all(np.isfinite(V)) or np.any(V <= 0):
        raise ParameterError("V must be a 1-D array of finite velocities > 0 m/s")
    ks, _om2, ok, res = _curve_core(params, V)
    if not np.any(ok):
        raise ParameterError(
            f"no Hopf point for V in [{V.min():g}, {V.max():g}] m/s (k* <= 0 or omega^2 <= 0 everywhere)")
    l1, err = res["l1"][ok], res["l1_err"][ok]
    crit = np.array([criticality_label(a, b) for a, b in zip(l1, err)], dtype=object)
    lo, hi = np.full(l1.shape, np.nan), np.full(l1.shape, np.nan)
    cert = np.zeros(l1.shape, dtype=bool)
    todo = {"auto": crit == "undecided", "all": np.ones(l1.shape, dtype=bool), "none": cert}[certify]
    for i in np.nonzero(todo)[0]:
        lo[i], hi[i] = _enclose_l1(params, float(V[ok][i]))
        cert[i] = True
        crit[i] = criticality_from_enclosure(lo[i], hi[i])
    arrs = [V[ok], ks[ok], res["omega"][ok], l1, err, crit.astype(str), V[~ok], lo, hi, cert]
    for a in arrs:
        a.setflags(write=False)
    return HopfCurve(*arrs)


def _enclose_l1(params: Params, V: float) -> tuple[float, float]:
    """Ball enclosure ``[lo, hi]`` of l1 at (k*(V), V); ``(-inf, inf)`` when no step can be certified."""
    from granfric.analysis.hopf_balls import curve_enclosure
    try:
        return curve_enclosure(params, V).bounds("l1")
    except EnclosureError:
        return (-np.inf, np.inf)


# ---------------------------------------------------------------------------
# Bautin points
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class BautinPoint:
    """A generalised-Hopf point on the curve: l1(V) = 0 (SI).

    Normal form ``r' = r (beta1 + omega l1 r^2 + omega l2 r^4)``: with ``l2 < 0``
    the fold of cycles emanates into the subcritical side (l1 > 0), where an
    unstable small cycle and a stable larger one coexist with the stable
    equilibrium (local hysteresis); with ``l2 > 0`` it emanates into the
    supercritical side, where the stable small cycle is surrounded by an
    unstable one.

    Attributes
    ----------
    V, k_star, omega : float
        Midpoint of ``V_interval``, k* and the Hopf frequency there.
    l2, l2_err : float
        Midpoint and radius of ``l2_enclosure``.
    V_interval : (float, float) or None
        Certified: the enclosures of l1 at its two ends exclude 0 with opposite
        signs, so l1 = 0 in between (l1 is continuous along the curve).
    l2_enclosure : (float, float) or None
        Rigorous enclosure of l2 for every V in ``V_interval``.
    """

    V: float
    k_star: float
    omega: float
    l2: float
    l2_err: float = 0.0
    V_interval: tuple[float, float] | None = None
    l2_enclosure: tuple[float, float] | None = None

    @property
    def rel_width(self) -> float | None:
        """``(V_hi - V_lo) / V_lo`` of the certified interval."""
        if self.V_interval is None:
            return None
        return (self.V_interval[1] - self.V_interval[0]) / self.V_interval[0]

    def as_dict(self) -> dict:
        return dict(V=self.V, k_star=self.k_star, omega=self.omega, l2=self.l2,
                    V_interval=list(self.V_interval) if self.V_interval else None,
                    rel_width=self.rel_width,
                    l2_enclosure=list(self.l2_enclosure) if self.l2_enclosure else None)


def _l1_mp(params: Params, V, dps: int = 40):
    """l1 at k*(V) in ``dps``-digit arithmetic (mpmath): same formula and normalisation.

    The wet set is stiff (|lambda| from 1e-2 to 1e5 1/s) and the contributions
    to c1 cancel to about 1e-6 of their size, so double precision leaves l1
    with an absolute noise ~1e-4 near a Bautin point: too much to place l1 = 0
    to 1e-8 relative in V.  40 digits remove the problem.
    """
    import mpmath as mp
    with mp.workdps(dps):
        fns = _inertial(params.stress_coupled)["mp"]
        pd = params.as_dict()
        pd["V"] = mp.mpf(V)
        pa = [mp.mpf(pd[n_]) if n_ != "V" else pd["V"] for n_ in _PNAMES]
        pa[_PNAMES.index("k")] = mp.mpf(1)
        ks = fns["kstar"](*pa)
        pa[_PNAMES.index("k")] = ks
        x0 = fns["fp"](*pa)
        A = mp.matrix(fns["J"](*x0, *pa))
        T2 = fns["T2"](*pa)
        E, EL, ER = mp.eig(A, left=True, right=True)
        j = max(range(3), key=lambda i_: mp.im(E[i_]))
        om = mp.im(E[j])
        q = ER[:, j]
        q = q / mp.norm(q)
        pbar = EL[j, :]
        pbar = pbar / sum(pbar[i_] * q[i_] for i_ in range(3))

        def B(u, w):
            return mp.matrix([sum(T2[i][a][b] * u[a] * w[b] for a in range(3) for b in range(3))
                              for i in range(3)])
        qb = q.apply(mp.conj)
        I3 = mp.eye(3)
        h20 = mp.lu_solve(2j * om * I3 - A, B(q, q))
        h11 = -mp.lu_solve(A, B(q, qb))
        F21 = B(qb, h20) + 2 * B(q, h11)
        c1 = sum(pbar[i_] * F21[i_] for i_ in range(3)) / 2
        return mp.re(c1) / om


def _at_point(sym: dict, params: Params) -> dict:
    """``{symbol: value}`` of the state at the fixed point (Eq. 8) and of every parameter."""
    from granfric.model.equations import SYMBOLS
    pd = params.as_dict()
    fpv = [float(c_) for c_ in sym["fp_fn"](*[pd[n_] for n_ in _PNAMES])]
    at = dict(zip(sym["state"], fpv))
    at.update({SYMBOLS[n_]: pd[n_] for n_ in _PNAMES})
    return at


def bautin_points(params: Params, v_min: float, v_max: float, n: int = 4000, rtol: float = 0.0
                  ) -> list[BautinPoint]:
    """All zeros of l1 along the Hopf curve for V in [v_min, v_max], as certified intervals.

    A log-spaced scan of ``n`` points (the double route with its error
    estimate) brackets the sign changes, only between neighbours that both have
    a Hopf point; the signs at the two ends are confirmed by ball enclosures of
    l1 (:func:`granfric.analysis.hopf_balls.curve_enclosure`), and the bracket is
    bisected, each midpoint's sign again from its enclosure, until its relative
    width is at most ``rtol`` or its ends are neighbouring doubles (the default
    ``rtol = 0``: a relative width of about 2e-16).  l2 is enclosed over the
    final interval, so its width grows with the interval's (about 1e-5 relative
    at one ulp for the wet set).  A bracket whose enclosures do not confirm a
    sign change is dropped.
    """
    if not (0 < v_min < v_max) or not np.isfinite(v_max):
        raise ParameterError(f"need 0 < v_min < v_max (m/s), got v_min={v_min!r}, v_max={v_max!r}")
    if n < 3:
        raise ParameterError(f"n must be >= 3, got {n}")
    if not rtol >= 0:
        raise ParameterError(f"rtol must be >= 0 (0: bisect to neighbouring doubles), got {rtol!r}")
    V = np.geomspace(v_min, v_max, n)
    _ks, _om2, ok, res = _curve_core(params, V)
    sign = np.where(res["l1"] > res["l1_err"], 1, np.where(res["l1"] < -res["l1_err"], -1, 0))
    out = []
    for a, b in _brackets(ok, sign):
        iv = _certified_root(params, float(V[a]), float(V[b]), rtol)
        if iv is not None:
            out.append(_bautin_at(params, iv))
    return out


def _brackets(ok: np.ndarray, sign: np.ndarray) -> list[tuple[int, int]]:
    """Index pairs (a, b) of decided points of opposite sign with only undecided, valid points between."""
    out, last = [], None
    for i in range(len(ok)):
        if not ok[i]:
            last = None
            continue
        if sign[i] == 0:
            continue
        if last is not None and sign[last] == -sign[i]:
            out.append((last, i))
        last = i
    return out


def _sign_ball(params: Params, V: float) -> int:
    """Sign of l1 at (k*(V), V) from its enclosure (0: undecided)."""
    lo, hi = _enclose_l1(params, V)
    return 1 if lo > 0 else (-1 if hi < 0 else 0)


def _certified_root(params: Params, a: float, b: float, rtol: float) -> tuple[float, float] | None:
    """Bisect [a, b] on certified signs of l1 to relative width <= rtol; None if the signs do not differ."""
    sa, sb = _sign_ball(params, a), _sign_ball(params, b)
    if sa == 0 or sb == 0 or sa == sb:
        return None
    while b - a > rtol * a:
        m = float(np.sqrt(a) * np.sqrt(b)) if b / a > 2 else 0.5 * (a + b)
        if not a < m < b:  # neighbouring doubles
            break
        sm = _sign_ball(params, m)
        if sm == 0:  # l1 enclosed around 0 at m: try a neighbouring binary velocity
            m = float(np.nextafter(m, b))
            sm = _sign_ball(params, m) if m < b else 0
            if sm == 0:
                break
        if sm == sa:
            a = m
        else:
            b = m
    return (a, b)


def _bautin_at(params: Params, iv: tuple[float, float]) -> BautinPoint:
    """The Bautin point of a certified interval: k*, omega at its midpoint, l2 enclosed over it."""
    from granfric.analysis.hopf_balls import curve_enclosure
    Vm = 0.5 * (iv[0] + iv[1])
    kb = float(_k_star(params, np.array([Vm]))[0])
    try:
        enc = curve_enclosure(params, iv, second=True, decide=False)
        l2 = enc.l2
        if l2 is None:  # pragma: no cover - second=True always encloses l2
            raise EnclosureError("l2 was not enclosed")
    except EnclosureError:  # l2 not certified over the interval: keep the interval, say so
        om = float(np.sqrt(_numeric(params.stress_coupled)["omega2_fn"](*_param_arrays(params, V=Vm, k=kb))))
        return BautinPoint(V=Vm, k_star=kb, omega=om, l2=np.nan, l2_err=np.inf, V_interval=iv,
                           l2_enclosure=(-np.inf, np.inf))
    return BautinPoint(V=Vm, k_star=kb, omega=float(enc.omega.mid()), l2=float(l2.mid()), l2_err=float(l2.rad()),
                       V_interval=iv, l2_enclosure=ball_bounds(l2))


# ---------------------------------------------------------------------------
# summary for `granfric stability --json`
# ---------------------------------------------------------------------------
_NO_HOPF = dict(k_star=None, omega=None, l1=None, criticality=None, l1_enclosure=None, bautin_distance=None,
                criticality_note=None)


def hopf_summary(params: Params, *, enclose: bool = True) -> dict:
    """l1 and criticality on the Hopf curve at ``params.V`` (``params.k`` ignored).

    Inertial model: k* of Eq. (9), l1 from the generated numeric route of
    :func:`hopf_curve` at one point and its ball enclosure (``enclose=True``);
    quasi-static model: k*_qs of Eq. (10).

    Returns
    -------
    dict
        ``{"V", "k_star", "omega", "l1", "criticality", "l1_enclosure",
        "bautin_distance", "criticality_note"}``.  ``criticality`` is
        'subcritical' / 'supercritical' when the enclosure ``[lo, hi]`` of l1
        excludes 0, else 'undecided' with ``bautin_distance``, the relative
        distance ``|V - V_B| / V_B`` (an upper bound) to the nearest certified
        Bautin point within a factor 2 in V (None if there is none).  For the
        quasi-static model ``l1 = 0.0``, ``l1_enclosure = [0, 0]`` and
        ``criticality = "degenerate"`` (a nonlinear centre, exact by derivation;
        the note says why).  With ``enclose=False`` the label is the sign of the
        double l1 against its error estimate.  ``None`` values where there is no
        Hopf point at this V.
    """
    V = params.V
    if params.quasistatic:
        kq = quasistatic_k_star(params)
        if not kq > 0:
            return dict(V=V, **_NO_HOPF)
        om2 = _qs_omega2(params.replace(k=kq))
        return dict(V=V, k_star=kq, omega=float(np.sqrt(om2)) if om2 > 0 else None, l1=0.0,
                    criticality="degenerate", l1_enclosure=[0.0, 0.0], bautin_distance=None,
                    criticality_note=QS_DEGENERATE)
    ks, _om2, ok, res = _curve_core(params, np.array([V]))
    if not ok[0]:
        return dict(V=V, **_NO_HOPF)
    l1 = float(res["l1"][0])
    out = dict(V=V, k_star=float(ks[0]), omega=float(res["omega"][0]), l1=l1,
               criticality=criticality_label(l1, float(res["l1_err"][0])), l1_enclosure=None,
               bautin_distance=None, criticality_note="sign of the double l1 against its error estimate")
    if not enclose:
        return out
    lo, hi = _enclose_l1(params, V)
    out.update(l1_enclosure=[lo, hi], criticality=criticality_from_enclosure(lo, hi),
               criticality_note="from the ball enclosure of l1")
    if out["criticality"] == "undecided":
        near = [b.V_interval for b in bautin_points(params, V / 2, 2 * V, n=65) if b.V_interval]
        if near:
            out["bautin_distance"] = min(max(abs(V - iv[0]), abs(V - iv[1])) / iv[0] for iv in near)
        out["criticality_note"] = "the enclosure of l1 contains 0: the sign is not certified"
    return out


def hopf_eigenvector(params: Params) -> dict:
    """The critical eigenvector of the inertial model at a Hopf point, for the cycles born there.

    Near the Hopf point the cycle is ``x(t) = x* + 2 Re(w(t) q)`` to first order, with the normal
    form ``dw/dt = (alpha + i omega) w + omega l1 w |w|^2`` (Kuznetsov's projection, the
    convention of :func:`hopf_curve`: ``<q, q> = 1``, ``<p, q> = 1``), so its radius is
    ``|w| = sqrt(-alpha / (omega l1))`` where ``alpha = Re(lambda)`` of the critical pair at the
    parameters of the cycle.

    Parameters
    ----------
    params : Params
        Inertial parameters on the Hopf curve (``k = k*(V)`` of Eq. 9 to the relative tolerance
        :data:`PAIR_TOL` of the critical pair), e.g. after locating the point in any parameter.

    Returns
    -------
    dict
        ``fixed_point`` (3,) (Eq. 8, SI), ``q`` (3,) complex, ``omega`` (rad/s), ``l1``,
        ``l1_err``, ``eigenvalues`` (3,) complex.

    Raises
    ------
    ParameterError
        The model is quasi-static, or ``params`` has no simple purely imaginary pair.
    """
    if params.quasistatic:
        raise ParameterError("m = 0: the quasi-static Hopf point is a centre (Eq. 10), it has no cycle branch")
    sym = _numeric(params.stress_coupled)
    pa = _param_arrays(params)
    fp = np.array([float(np.asarray(c_)) for c_ in sym["fp_fn"](*pa)])
    vals = sym["forms"].evaluate_args(*fp, *pa)
    res = lyapunov_core(vals[1][None], [v_[None] for v_ in vals[2:]], tol=PAIR_TOL)
    if res["status"][0] != 0:
        raise ParameterError(f"no simple purely imaginary pair at k = {params.k!r} N/m, V = {params.V!r} m/s "
                             f"(eigenvalues {np.round(res['eigenvalues'][0], 6).tolist()}): not a Hopf point")
    return dict(fixed_point=fp, q=np.asarray(res["q"][0]), omega=float(res["omega"][0]), l1=float(res["l1"][0]),
                l1_err=float(res["l1_err"][0]), eigenvalues=np.asarray(res["eigenvalues"][0]))


# ---------------------------------------------------------------------------
# quasi-static model
# ---------------------------------------------------------------------------
def quasistatic_k_star_symbolic() -> sp.Expr:
    """k*_qs from the trace condition of the quasi-static Jacobian (Eq. 10), see :func:`granfric.derive`."""
    return _quasistatic()["kstar"]


@cache
def _quasistatic_numeric() -> dict:
    """Generated numpy functions of the quasi-static model (A = 0): k*_qs (Eq. 10), det J, fixed point."""
    mod = generated.module("hopf", False, False)
    return dict(kstar_fn=mod.k_star, det_fn=mod.det, fp_fn=mod.fixed_point)


@cache
def _quasistatic() -> dict:
    """:func:`_quasistatic_numeric` with the symbolic field, fixed point, k*_qs and det J."""
    from granfric.model.derivation import derive
    from granfric.model.equations import field, state_symbols
    st = state_symbols(False)
    d = derive(False, False)  # fixed point, k* from the trace condition (Eq. 10), charpoly
    det = d["charpoly"][-1]  # lambda^2 + a1 lambda + a0 with a0 = det J
    return dict(field=field(False), state=st, fixed_point=dict(zip(st, (d["fp_s"], d["fp_z"]))),
                kstar=d["k_star"], det=det, **_quasistatic_numeric())


def quasistatic_k_star(params: Params) -> float:
    """k*_qs at params.V (Eq. 10) from the symbolic trace condition."""
    return float(_quasistatic_numeric()["kstar_fn"](*_param_arrays(params)))


def _qs_omega2(params: Params) -> float:
    return float(_quasistatic_numeric()["det_fn"](*_param_arrays(params)))


def quasistatic_first_integral() -> sp.Expr:
    """Exact first integral G(s, z) of the quasi-static model at k = k*_qs (A = 0).

    ``G = (1 + c u') exp(-c u' - c^2 H(u))`` with ``u = z_m - z``,
    ``u' = -dz/dt`` (a function of s and z through force balance),
    ``c = gamma nu eta / (k (R + eta V))``, ``gamma = 1/eta - beta/(R nu)``,
    ``H(u) = (k/nu) (V + R/eta) (u - u_c ln u)``, ``u_c = z_m R/(R + eta V)``.
    ``dG/dt = 0`` identically when ``k = k*_qs`` (verified symbolically in the
    tests); G has a non-degenerate extremum at the fixed point, so the
    equilibrium is a nonlinear centre.
    """
    import sympy as sp

    from granfric.model.equations import SYMBOLS, field, state_symbols
    S = SYMBOLS
    nu, eta, R, z_m, beta, k, V = (S[n_] for n_ in ("nu", "eta", "R", "z_m", "beta", "k", "V"))
    f = field(False)
    _s, z = state_symbols(False)
    u = z_m - z
    up = -f[1]
    gam = 1 / eta - beta / (R * nu)
    c = gam * nu * eta / (k * (eta * V + R))
    uc = z_m * R / (R + eta * V)
    H = (k / nu) * (V + R / eta) * (u - uc * sp.log(u))
    return (1 + c * up) * sp.exp(-c * up - c**2 * H)


def quasistatic_l1(params: Params, second: bool = False):
    """Numerical l1 (and l2) of the quasi-static model at (k*_qs, params.V) with the generic engine.

    Returns the :class:`granfric.analysis.normal_form.HopfNormalForm` with
    ``degenerate_reason`` set (l1 = 0 by derivation at the exact k*_qs); the
    computed |l1| at the binary point is within its error estimate ``l1_err``.
    """
    from granfric.analysis.normal_form import first_lyapunov_coefficient, second_lyapunov_coefficient
    kq = quasistatic_k_star(params)
    if not kq > 0:
        raise ParameterError(f"no quasi-static Hopf point: k*_qs = {kq:g} N/m <= 0 (need beta/R > nu/eta)")
    at = _at_point(_quasistatic(), params.replace(k=kq, m=0.0))
    fn = second_lyapunov_coefficient if second else first_lyapunov_coefficient
    nf = fn(_quasistatic()["field"], _quasistatic()["state"], at, tol=PAIR_TOL)
    return replace(nf, degenerate_reason=QS_DEGENERATE)

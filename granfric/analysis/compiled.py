r"""The generated fast path of the model files ``lzh`` and ``lzh-coupled``: one point without sympy.

The paper's model (Eqs. 1-3, or 1, 2, 7) has its derivation printed once into
plain numpy modules (:mod:`granfric.analysis.generated`, from
:mod:`granfric.model.derivation`) and arb modules
(:mod:`granfric.analysis.hopf_balls`), cached on disk: a warm process
evaluates the fixed point (Eq. 8), k* (Eqs. 9, 10), the multilinear forms of
the field and the ball enclosure of l1 at k*(V) importing numpy and flint, not
sympy.  It agrees with the route of :mod:`granfric.analysis.hopf` (tested),
which :func:`granfric.analysis.stability.stability_report` takes for every model.

The quasi-static Hopf point of these files is a nonlinear centre (l1 = 0 to all
orders, :mod:`granfric.analysis.paper`); :func:`hopf_summary` says so.
"""
from __future__ import annotations

from functools import cache

import numpy as np

from granfric.analysis import generated
from granfric.analysis.enclosure import EnclosureError, criticality_from_enclosure
from granfric.analysis.lyapunov import NumericForms, criticality_label, lyapunov_core
from granfric.analysis.numeric import k_star as core_k_star
from granfric.analysis.numeric import lambdified
from granfric.model.params import PARAM_INFO, ParameterError, Params

__all__ = ["QS_DEGENERATE", "hopf_eigenvector", "hopf_summary", "quasistatic_k_star"]

#: parameter names in the argument order of every generated function
_PNAMES = tuple(PARAM_INFO)
#: relative tolerance on the real part of the critical pair along the curve
PAIR_TOL = 1e-7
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


def _enclose_l1(params: Params, V: float) -> tuple[float, float]:
    """Ball enclosure ``[lo, hi]`` of l1 at (k*(V), V); ``(-inf, inf)`` when no step can be certified."""
    from granfric.analysis.hopf_balls import curve_enclosure
    try:
        return curve_enclosure(params, V).bounds("l1")
    except EnclosureError:
        return (-np.inf, np.inf)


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


# ---------------------------------------------------------------------------
# summary for `granfric stability --json`
# ---------------------------------------------------------------------------
_NO_HOPF = dict(k_star=None, omega=None, l1=None, criticality=None, l1_enclosure=None, bautin_distance=None,
                criticality_note=None)


def hopf_summary(params: Params, *, enclose: bool = True, bautin_points=None) -> dict:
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
        Bautin point within a factor 2 in V found by ``bautin_points`` (None if there is none or it is
        not given).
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
        near = [] if bautin_points is None else [b.V_interval for b in bautin_points(params, V / 2, 2 * V, n=65)
                                                 if b.V_interval]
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


@cache
def _quasistatic_numeric() -> dict:
    """Generated numpy functions of the quasi-static model (A = 0): k*_qs (Eq. 10), det J, fixed point."""
    mod = generated.module("hopf", False, False)
    return dict(kstar_fn=mod.k_star, det_fn=mod.det, fp_fn=mod.fixed_point)


def quasistatic_k_star(params: Params) -> float:
    """k*_qs at params.V (Eq. 10) from the symbolic trace condition."""
    return float(_quasistatic_numeric()["kstar_fn"](*_param_arrays(params)))


def _qs_omega2(params: Params) -> float:
    return float(_quasistatic_numeric()["det_fn"](*_param_arrays(params)))

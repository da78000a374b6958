"""Sensitivities of model runs (granfric.simulation.engine.sensitivity) against independent routes.

Each sensitivity is compared with central finite differences of ``simulate`` (step
``rtol^(1/3)`` relative, where truncation ``h^2`` and the runs' noise ``rtol/h`` balance), or with
the run of another stepper; errors are relative to the largest entry of the column compared, so
``rtol^(2/3)`` (2e-7 at rtol 1e-10) is the level finite differences can show.
"""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import granfric as gf
from granfric.model.params import ParameterError
from granfric.simulation.engine.field_code import compiled_field
from granfric.simulation.engine.sensitivity import model_sensitivity
from granfric.simulation.engine.variational import augmented_rest_is_affine, compiled_variational

RTOL = 1e-10
H_REL = RTOL ** (1.0 / 3.0)


@pytest.fixture(scope="module")
def ageing():
    m = gf.load_model("rate-state-ageing")
    return m, m.values("lab", k=450.0)      # k* = 500 N/m: a slowly growing oscillation


@pytest.fixture(scope="module")
def lzh():
    m = gf.load_model("lzh")
    return m, m.values("dry")


def _fd_params(model, p, names, t_end, y0, method, rtol=RTOL, drive=None, scale=1.0):
    """Central differences of y(t_end) in each parameter, step ``scale H_REL`` relative."""
    cols = []
    for name in names:
        h = scale * H_REL * abs(p[name])
        runs = [gf.simulate(p.replace(**{name: p[name] + sgn * h}), t_end, y0=y0, method=method,
                                  rtol=rtol, drive=drive).y[-1] for sgn in (1, -1)]
        cols.append((runs[0] - runs[1]) / (2 * h))
    return np.array(cols).T


def _fd_state(model, p, t_end, y0, method, rtol=RTOL, scale=1.0):
    """Central differences of y(t_end) in each start component, step ``scale H_REL`` of its size."""
    y0 = np.asarray(y0, dtype=float)
    out = np.zeros((y0.size, y0.size))
    for j in range(y0.size):
        h = np.broadcast_to(scale, y0.shape)[j] * H_REL * abs(y0[j])
        ends = []
        for sgn in (1, -1):
            y = y0.copy()
            y[j] += sgn * h
            ends.append(gf.simulate(p, t_end, y0=y, method=method, rtol=rtol).y[-1])
        out[:, j] = (ends[0] - ends[1]) / (2 * h)
    return out


def _rel(a, b):
    """Largest difference per column, relative to the column's largest entry."""
    scale = np.max(np.abs(b), axis=0)
    return np.max(np.abs(a - b), axis=0) / np.where(scale > 0, scale, 1.0)


def test_ageing_oscillation_against_finite_differences(ageing, method="radau5"):
    """k below k*: a growing oscillation; S in a, b, Dc, k and Phi against central differences (the lab slider
    is light and the field stiff: radau5, as method="auto" takes at this rtol; dp8 on the lzh runs below).

    The oscillation's size is the start's perturbation, 1e-3 of s, so the differences' steps are 1e-2 H_REL:
    at H_REL itself their truncation error shows (2e-3 in k and s0, falling as h^2: 2e-5, 2e-7 at 0.1, 0.01).
    """
    m, p = ageing
    t_end = 150.0
    names = ("a", "b", "Dc", "k")
    r = model_sensitivity(m, p, t_end, params=names, method=method, rtol=RTOL)
    y0 = r.y[0]
    err_s = _rel(r.S[-1], _fd_params(m, p, names, t_end, y0, method, scale=1e-2))
    # a perturbation of v relaxes in m/(dF/dv) = 1e-6 s: its column is small and its differences noisy
    # (2.8e-4, 1.8e-4, 5.4e-5 at steps 1, 10, 100 H_REL), so it takes 100 H_REL and a looser bound
    err_phi = _rel(r.Phi[-1], _fd_state(m, p, t_end, y0, method, scale=np.array([1e-2, 1e2, 1e-2])))
    print(method, "S", err_s, "Phi", err_phi, "steps", r.n_steps)
    assert np.all(err_s < 1e-6) and np.all(err_phi[[0, 2]] < 1e-6) and err_phi[1] < 2e-4


def test_lzh_phi_across_methods(lzh):
    """Stick-slip from rest: Phi and S through four stick and four slip events agree between dp8, radau5 and
    rodas4, each at RTOL: within 100 RTOL of the column (a global error of each run up to 100 times its local
    tolerance), and y within 100 RTOL."""
    m, p = lzh
    y0 = np.zeros(3)
    names = ("nu", "beta", "k")
    assert compiled_field(m).rest_affine and augmented_rest_is_affine(m, names)
    runs = {method: model_sensitivity(m, p, 8.0, params=names, y0=y0, method=method, rtol=RTOL)
            for method in ("dp8", "radau5", "rodas4")}
    ref = runs.pop("dp8")
    assert [e.kind for e in ref.events] == ["slip", "stick"] * 4
    assert np.all(ref.Phi[-1][:, 1] == 0.0)          # a start at rest: no dependence on v0
    for method, r in runs.items():
        assert [e.kind for e in r.events] == [e.kind for e in ref.events]
        err_phi, err_s = _rel(r.Phi[-1], ref.Phi[-1]), _rel(r.S[-1], ref.S[-1])
        print(method, "vs dp8: Phi", err_phi, "S", err_s)
        assert np.all(err_phi < 100 * RTOL) and np.all(err_s < 100 * RTOL)
        assert np.allclose(r.y[-1], ref.y[-1], rtol=100 * RTOL, atol=1e-18)


@pytest.mark.parametrize("method,rtol,bound", [("dp8", RTOL, 2e-6), ("radau5", RTOL, 2e-6), ("rodas4", 1e-8, 2e-6)])
def test_lzh_parameters_against_finite_differences(lzh, method, rtol, bound):
    """S in nu, beta, k across stick and slip events (saltation, closed-form stuck phase) against differences."""
    m, p = lzh
    y0 = np.zeros(3)
    t_end = 6.0                      # ends sliding, after three slips and two sticks
    names = ("nu", "beta", "k")
    r = model_sensitivity(m, p, t_end, params=names, y0=y0, method=method, rtol=rtol)
    fd = _fd_params(m, p, names, t_end, y0, method, rtol=rtol)
    err = _rel(r.S[-1], fd)
    print(method, "S", err, [e.kind for e in r.events])
    assert np.all(err < bound)


def test_tangent_vector_is_transported(ageing, method="radau5"):
    """Phi(t) f(y(0)) = f(y(t)) along a smooth sliding run (no event)."""
    m, p = ageing
    r = model_sensitivity(m, p, 100.0, params=(), method=method, rtol=RTOL)
    cf = compiled_field(m)
    par = cf.pack(p)
    f0 = np.empty(cf.n)
    cf.slide(r.y[0].copy(), par, p["V"], f0)
    worst = 0.0
    for k in range(0, r.t.size, max(1, r.t.size // 50)):
        fk = np.empty(cf.n)
        cf.slide(r.y[k].copy(), par, p["V"], fk)
        worst = max(worst, float(np.max(np.abs(r.Phi[k] @ f0 - fk) / np.abs(fk).max())))
    print(method, "Phi f0 - f", worst)
    assert worst < 1e-6


def test_velocity_step_and_refusals(ageing):
    """A velocity step (time events, continuous sensitivities) against differences; V refused with a step."""
    m, p = ageing
    p = m.values("lab")                # k = 1000 N/m: stable, the step relaxes to the new steady state
    drive = gf.Drive(segments=((0.0, 1e-6), (20.0, 1e-5)))
    names = ("a", "b", "Dc")
    r = model_sensitivity(m, p, 40.0, params=names, method="radau5", rtol=RTOL, drive=drive)
    fd = _fd_params(m, p, names, 40.0, r.y[0], "radau5", drive=drive, scale=0.1)   # 6e-6 at 1, h^2 truncation
    err = _rel(r.S[-1], fd)
    print("step S", err)
    assert np.all(err < 1e-6)
    with pytest.raises(ParameterError, match="constant drive"):
        model_sensitivity(m, p, 40.0, params=("V",), drive=drive)
    with pytest.raises(ParameterError, match="unknown"):
        model_sensitivity(m, p, 40.0, params=("nope",))


def _sympy_augmented(m, names, f):
    """The augmented field ``(f, J Phi, J S + df/dp)`` of the sympy field ``f`` and its Jacobian in ``Y``, in full."""
    ys = list(m.state_symbols(True))
    n, k = len(ys), len(names)
    w = sp.symbols(f"w0:{n * n + n * k}", real=True)
    fm = sp.Matrix(f)
    J = fm.jacobian(ys)
    F = [*fm, *(J * sp.Matrix(n, n, w[:n * n])),
         *(J * sp.Matrix(n, k, w[n * n:]) + fm.jacobian([m.symbols[q] for q in names]))]
    return [*ys, *w], sp.Matrix(F), sp.Matrix(F).jacobian([*ys, *w])


@pytest.mark.parametrize("name,preset,names", [("lzh", "dry", ("nu", "beta", "k")),
                                               ("rate-state-ageing", "lab", ("a", "b", "Dc", "k", "mu0"))])
def test_augmented_jacobians_against_sympy_and_differences(name, preset, names):
    """The generated dF/dY (sliding and at rest) at a random augmented state equals the sympy Jacobian of the
    augmented field written in full, and central differences of the generated field, independently of how the
    generated code is laid out; the generated field equals the sympy one.  A model that cannot stick has NaN."""
    m = gf.load_model(name)
    p = m.values(preset)
    cv = compiled_variational(m, names)
    cf = compiled_field(m)
    par = cf.pack(p)
    n, N = cv.n, cv.size
    rng = np.random.default_rng(7)
    run = gf.simulate(p, 2.0, rtol=1e-8, y0="steady")
    y = run.y[len(run.t) // 2] * (1 + 0.1 * rng.standard_normal(n))
    y[1] = abs(y[1]) if y[1] != 0 else 1e-3
    # Phi and S at their natural scales y_i/y_j and y_i/p_j, so each row's terms are alike and the differences'
    # rounding stays small (at unit entries it is 1e-6 of an ageing column)
    sc, ps = np.abs(y), np.array([abs(p[q]) for q in names])
    Y = np.concatenate([y, (rng.standard_normal((n, n)) * sc[:, None] / sc[None, :]).ravel(),
                        (rng.standard_normal((n, len(names))) * sc[:, None] / ps[None, :]).ravel()])
    values = {m.symbols[q]: p[q] for q in m.parameter_names}
    rest = [m.symbols["V"], sp.Integer(0), *(g.subs(m.symbols["v"], 0) for g in m.evolution)]
    for field, jac, f in ((cv.slide, cv.slide_jac, m.field(True)), (cv.rest, cv.rest_jac, rest)):
        out = np.empty((N, N))
        jac(Y.copy(), par, p["V"], out)
        if field is cv.rest and not m.can_stick:
            assert np.all(np.isnan(out))
            F0 = np.empty(N)
            field(Y.copy(), par, p["V"], F0)
            assert np.all(np.isnan(F0))
            continue
        syms, F, JF = _sympy_augmented(m, names, f)
        Fs = sp.lambdify(syms, F.xreplace(values), "numpy")(*Y).ravel()
        JFs = np.array(sp.lambdify(syms, JF.xreplace(values), "numpy")(*Y), dtype=float)
        F0 = np.empty(N)
        field(Y.copy(), par, p["V"], F0)
        assert np.allclose(F0, Fs, rtol=1e-12, atol=1e-12 * np.abs(Fs).max())
        fd = np.empty((N, N))
        for j in range(N):
            h = 1e-4 * abs(Y[j])             # truncation (1e-8) and rounding balance
            Fp, Fm = np.empty(N), np.empty(N)
            Yp, Ym = Y.copy(), Y.copy()
            Yp[j] += h
            Ym[j] -= h
            field(Yp, par, p["V"], Fp)
            field(Ym, par, p["V"], Fm)
            fd[:, j] = (Fp - Fm) / (2 * h)
        err_sym, err_fd = _rel(out, JFs), _rel(out, fd)
        print(name, field.__name__, "sympy", err_sym.max(), "differences", err_fd.max())
        assert np.all(err_sym < 1e-12) and np.all(err_fd < 1e-7)


def _natural_augmented(m, p, names, rng):
    """A random augmented state of ``m`` near its run, ``Phi`` and ``S`` at their natural scales."""
    n = len(m.state_symbols(True))
    run = gf.simulate(p, 2.0, rtol=1e-8, y0="steady")
    y = run.y[rng.integers(len(run.t) // 2, len(run.t))]
    sc, ps = np.abs(y), np.array([abs(p[q]) for q in names])
    return np.concatenate([y, (rng.standard_normal((n, n)) * sc[:, None] / sc[None, :]).ravel(),
                           (rng.standard_normal((n, len(names))) * sc[:, None] / ps[None, :]).ravel()])


@pytest.mark.parametrize("method", ["rodas4", "radau5"])
def test_block_steppers_equal_full_ones(method, monkeypatch):
    """The block steppers (one n x n LU, column-block solves) give the full-LU steppers' step to a few ulps times
    the condition of the step's matrix, from a random augmented state of rate-state-ageing in 5 parameters, and
    the same sensitivity run to 1e-3 of the tolerance asked."""
    from granfric.simulation.engine import driver
    from granfric.simulation.engine.linalg import block_atol
    from granfric.simulation.engine.radau5 import GAMMA
    from granfric.simulation.engine.signatures import N_COUNTS
    from granfric.simulation.engine.variational import augmented_atol
    from granfric.simulation.tableaus import ROS4_GAMMA

    m = gf.load_model("rate-state-ageing")
    p = m.values("lab", k=450.0)
    names = ("a", "b", "Dc", "k", "mu0")
    cv = compiled_variational(m, names)
    par = compiled_field(m).pack(p)
    n, N = cv.n, cv.size
    assert N == 27
    full, blocks = driver.STEPPERS[method].load(), driver.INTERNAL_STEPPERS[driver.BLOCK_STEPPERS[method]].load()
    rng = np.random.default_rng(11)
    atol = augmented_atol(np.full(n, 1e-12), 1e-8, np.array([p[q] for q in names]))
    for h in (1e-5, 1e-3, 1e-1):
        Y = _natural_augmented(m, p, names, rng)
        F0 = np.empty(N)
        cv.slide(Y, par, p["V"], F0)
        out = []
        for step, a in ((full, atol), (blocks, block_atol(atol, n))):
            Y1, F1 = np.empty(N), np.empty(N)
            err = step(cv.slide, cv.slide_jac, Y, F0, par, p["V"], h, 1e-8, a, Y1, F1, np.zeros((32 + 7 * N, 3 * N)),
                       np.zeros(N_COUNTS, dtype=np.int64))
            out.append((err, Y1))
        Jf = np.empty((N, N))
        cv.slide_jac(Y, par, p["V"], Jf)
        d = 1.0 / (h * ROS4_GAMMA) if method == "rodas4" else GAMMA / h
        # the condition of the step's matrix at the state's scales (Phi and S at y_i/y_j, y_i/p_j)
        sc = np.abs(Y) + 1e-300
        cond = np.linalg.cond((d * np.eye(N) - Jf) * sc[None, :] / sc[:, None])
        # per component, relative to the step's largest increment in its column of y, Phi or S
        dY, inc = np.abs(out[0][1] - out[1][1]), np.abs(out[0][1] - Y)
        cols = [np.arange(n)] + [n + j + n * np.arange(n) for j in range(n)] + \
            [n + n * n + j + len(names) * np.arange(n) for j in range(len(names))]
        worst = max(dY[c].max() / inc[c].max() for c in cols)
        print(method, h, "cond", f"{cond:.1e}", "worst", worst, "err", out[0][0], out[1][0])
        assert worst < 10 * np.finfo(float).eps * cond
        assert out[0][0] == pytest.approx(out[1][0], rel=1e-6)
    rtol = 1e-8
    kw = dict(params=names, method=method, rtol=rtol)
    r_blocks = model_sensitivity(m, p, 20.0, **kw)
    monkeypatch.setattr(driver, "BLOCK_STEPPERS", {})
    r_full = model_sensitivity(m, p, 20.0, **kw)
    assert r_full.n_steps == r_blocks.n_steps
    errs = [_rel(r_blocks.y[-1][:, None], r_full.y[-1][:, None]).max(), _rel(r_blocks.Phi[-1], r_full.Phi[-1]).max(),
            _rel(r_blocks.S[-1], r_full.S[-1]).max()]
    print(method, "run y, Phi, S", errs)
    assert max(errs) < 1e-3 * rtol

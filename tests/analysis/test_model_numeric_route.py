"""k* of states too large for symbolic Hurwitz determinants: the eigenvalue route agrees with the symbolic roots
where both exist, and answers for a four-state law (a 6-D state) against a bisection on a hand-written Jacobian."""
from __future__ import annotations

import numpy as np
import pytest

from granfric.analysis.hopf import critical_stiffness, k_star_route
from granfric.analysis.stability import stability_report
from granfric.model.catalog import load_model, model_from_toml
from granfric.model.linear import SYMBOLIC_MAX_DIM

D = (1e-5, 3e-5, 1e-4, 3e-4)
B = (0.006, 0.004, 0.003, 0.002)
FOUR = f'''
name = "rate-state-four"
state = ["t1", "t2", "t3", "t4"]

[parameters]
sigma = {{ unit = "N", value = 1.0, gt = 0.0 }}
a = {{ unit = "1", value = 0.01, gt = 0.0 }}
{"".join(f'b{i + 1} = {{ unit = "1", value = {b!r} }}{chr(10)}' for i, b in enumerate(B))}
{"".join(f'D{i + 1} = {{ unit = "m", value = {d!r}, gt = 0.0 }}{chr(10)}' for i, d in enumerate(D))}
V0 = {{ unit = "m/s", value = 1e-6, gt = 0.0 }}
mu0 = {{ unit = "1", value = 0.6 }}

[equations]
friction = "sigma*(mu0 + a*log(v/V0) + {" + ".join(f"b{i}*log(V0*t{i}/D{i})" for i in range(1, 5))})"
{"".join(f't{i} = "1 - v*t{i}/D{i}"{chr(10)}' for i in range(1, 5))}
[presets.lab]
m = 0.01
k = 1000.0
V = 1e-6
'''


@pytest.mark.parametrize("name", ["rate-state-ageing", "rate-state-two", "lzh"])
@pytest.mark.parametrize("inertia", [True, False])
def test_the_eigenvalue_route_agrees_with_the_symbolic_roots(name, inertia):
    M = load_model(name)
    p = M.values(next(iter(M.presets)))
    p = p if inertia else p.replace(m=0.0)
    assert k_star_route(M, inertia) == "symbolic"
    symbolic = critical_stiffness(p, inertia, route="symbolic")
    numeric = critical_stiffness(p, inertia, route="numeric")
    assert symbolic is not None and numeric is not None
    assert abs(numeric - symbolic) <= 1e-8 * symbolic


def _hand_jacobian(k: float, m: float = 0.01, V: float = 1e-6, sigma: float = 1.0, a: float = 0.01) -> np.ndarray:
    """d(s, v, t1..t4)/dt linearised by hand at v = V, t_i = D_i / V (the ageing law for each state)."""
    n = 2 + len(D)
    J = np.zeros((n, n))
    J[0, 1] = -1.0
    J[1, 0] = k / m
    J[1, 1] = -sigma * a / V / m
    for i, (b, d) in enumerate(zip(B, D)):
        t = d / V
        J[1, 2 + i] = -sigma * b / t / m
        J[2 + i, 1] = -t / d
        J[2 + i, 2 + i] = -V / d
    return J


def _reference_k_star() -> float:
    """Bisection (in log k) on the sign of the spectral abscissa of :func:`_hand_jacobian`."""
    abscissa = lambda k: np.linalg.eigvals(_hand_jacobian(k)).real.max()
    lo, hi = 1.0, 1e4
    assert abscissa(lo) > 0 > abscissa(hi)
    for _ in range(200):
        mid = np.sqrt(lo * hi)
        lo, hi = (mid, hi) if abscissa(mid) > 0 else (lo, mid)
    return float(np.sqrt(lo * hi))


def test_a_four_state_law_gets_k_star_from_its_eigenvalues():
    M = model_from_toml(FOUR)
    assert len(M.state_symbols(True)) > SYMBOLIC_MAX_DIM
    assert k_star_route(M, True) == "numeric"
    p = M.values("lab")
    ref = _reference_k_star()
    k = critical_stiffness(p, True)
    assert k is not None and abs(k - ref) <= 1e-8 * ref
    lam = np.linalg.eigvals(_hand_jacobian(k))
    pair = lam[np.argmax(lam.imag)]
    assert abs(pair.real) <= 1e-8 * abs(pair)       # a pair on the axis at k*
    r = stability_report(p)
    assert r["model"]["k_star_route"] == "numeric" and r["k_star"] == pytest.approx(ref, rel=1e-8)
    assert r["omega"] == pytest.approx(abs(pair.imag), rel=1e-6)
    np.testing.assert_allclose(np.sort_complex(np.array([complex(*e) for e in r["eigenvalues"]])),
                               np.sort_complex(np.linalg.eigvals(_hand_jacobian(p["k"]))), rtol=1e-9, atol=1e-9)

"""A pair that sits on the imaginary axis for every stiffness is no Hopf point: with sigma = 0 the friction
vanishes, the slider is a free oscillator (eigenvalues +- i sqrt(k/m)) and the state relaxes at -V/Dc, for every k;
the Hurwitz condition then holds identically and its generic root k* must not be reported."""
from __future__ import annotations

import numpy as np
import pytest

from granfric.analysis.hopf import critical_stiffness, crossing_speed
from granfric.analysis.stability import stability_point, stability_report
from granfric.model.catalog import load_model, model_from_toml

# the ageing law with sigma allowed to vanish (the built-in file requires sigma > 0)
ZERO_SIGMA = '''
name = "ageing-sigma-0"
state = ["theta"]

[parameters]
sigma = { unit = "N", value = 0.0, min = 0.0 }
a = { unit = "1", value = 0.01, gt = 0.0 }
b = { unit = "1", value = 0.015, min = 0.0 }
Dc = { unit = "m", value = 1e-5, gt = 0.0 }
V0 = { unit = "m/s", value = 1e-6, gt = 0.0 }
mu0 = { unit = "1", value = 0.6 }

[equations]
friction = "sigma*(mu0 + a*log(v/V0) + b*log(V0*theta/Dc))"
theta = "1 - v*theta/Dc"

[presets.lab]
m = 0.01
k = 1000.0
V = 1e-6
'''


def _free_oscillator_spectrum(k: float, m: float, V: float, Dc: float) -> np.ndarray:
    """Eigenvalues (numpy) of the Jacobian written by hand for F = 0 in (s, v, theta), theta* = Dc/V."""
    J = np.array([[0.0, -1.0, 0.0],
                  [k / m, 0.0, 0.0],
                  [0.0, -(Dc / V) / Dc, -V / Dc]])
    return np.linalg.eigvals(J)


def test_zero_normal_force_has_no_hopf_point():
    M = model_from_toml(ZERO_SIGMA)
    p = M.values("lab")
    ks = np.logspace(-8, 8, 33)
    spectra = [np.sort_complex(_free_oscillator_spectrum(k, p["m"], p["V"], p["Dc"])) for k in ks]
    # the independent answer: for every k a pair on the axis and -V/Dc, so no crossing and no k*
    for k, lam in zip(ks, spectra):
        np.testing.assert_allclose(sorted(lam.real), [-p["V"] / p["Dc"], 0.0, 0.0], atol=1e-12 * np.sqrt(k / p["m"]))
    assert critical_stiffness(p, True) is None
    r = stability_point(p)
    assert r.k_star is None and r.omega is None and r.l1 is None
    rep = stability_report(p)
    assert rep["hopf"]["exists"] is False and rep["k_star"] is None
    mine = np.sort_complex(np.array(r.eigenvalues))
    ref = np.sort_complex(_free_oscillator_spectrum(p["k"], p["m"], p["V"], p["Dc"]))
    np.testing.assert_allclose(mine, ref, atol=1e-9 * np.abs(ref).max())


@pytest.mark.parametrize("inertia", [True, False])
def test_crossing_speed_is_the_finite_difference_of_the_eigenvalues(inertia):
    M = load_model("rate-state-ageing")
    p = M.values("lab") if inertia else M.values("lab", m=0.0)
    k = critical_stiffness(p, inertia)
    assert k is not None

    def pair(kk: float) -> complex:
        from granfric.analysis.hopf import jacobian_at
        lam = np.linalg.eigvals(jacobian_at(p.replace(k=kk), inertia))
        return complex(lam[np.argmax(lam.imag)])

    h = 1e-4 * k
    fd = (pair(k + h) - pair(k - h)) / (2 * h)
    d = crossing_speed(p, k, inertia)
    d = d if d.imag * fd.imag > 0 else d.conjugate()
    assert abs(d - fd) <= 1e-6 * abs(fd)
    assert d.real < 0          # stable for stiffer springs: the pair moves left as k grows

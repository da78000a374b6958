"""The Hopf normal form's prediction of where a branch of cycles folds, for the cycles tests."""
import numpy as np

from granfric.analysis.hopf import jacobian_at, steady_values
from granfric.analysis.normal_form import second_lyapunov_coefficient

__all__ = ["critical_eigenvalue", "normal_form_fold_offset"]


def critical_eigenvalue(model, p):
    """The eigenvalue of the inertial Jacobian at steady sliding with the largest imaginary part."""
    lam = np.linalg.eigvals(jacobian_at(p, True))
    return lam[np.argmax(lam.imag)]


def normal_form_fold_offset(model, p, name: str):
    """``(alpha_F / alpha'(name), nf)`` at the Hopf point ``p``: the fold's offset in parameter ``name`` predicted
    by the quintic normal form (``alpha_F = omega l1^2 / (4 l2)``; the slope of the critical real part by central
    differences of relative step 1e-6), and the normal form itself."""
    y, _route = steady_values(p)
    at = {**dict(zip(model.state_symbols(True), y)), **dict(zip(model.parameter_symbols, p.values()))}
    nf = second_lyapunov_coefficient(model.field(True), model.state_symbols(True), at, enclose=False)
    h = 1e-6 * p[name]
    up, down = (critical_eigenvalue(model, p.replace(**{name: p[name] + s * h})).real for s in (1, -1))
    return nf.omega * nf.l1 ** 2 / (4 * nf.l2) / ((up - down) / (2 * h)), nf

"""Continuation of cycles toward a Hopf point: the branch ends on the normal form, with no fold in the noise.

Near a Hopf point every multiplier of the small cycle is 1 to within the shooting's accuracy, so
the periodicity condition no longer resolves the parameter.  The continuation ends the branch
there on the normal form's ``P - P_H = c A^2``.  The reference here is computed independently:
the Hopf point as the root of the real part of the numpy eigenvalues of the Jacobian, the
crossing speed as their central difference, ``l1``, ``omega`` and the eigenvector ``q`` from
:func:`granfric.analysis.compiled.hopf_eigenvector`, and ``c = -omega l1 / (alpha' (4 k |q_s|)^2)``
(the radius ``|w|^2 = -alpha / (omega l1)``, the force swing ``4 k |q_s| |w|``).
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from granfric.analysis.compiled import hopf_eigenvector
from granfric.analysis.numeric import eigenvalues
from granfric.cycles.continuation import continue_cycles
from granfric.model.params import preset


def _alpha(p, k):
    lam = eigenvalues(p.replace(k=k))
    return float(lam[np.abs(lam.imag) > 0].real.max())


def _normal_form(p, lo, hi):
    """``k_H`` and ``c`` of ``k - k_H = c A^2`` (module docstring)."""
    kH = brentq(lambda k: _alpha(p, k), lo, hi, xtol=1e-14 * hi, rtol=4 * np.finfo(float).eps)
    nf = hopf_eigenvector(p.replace(k=kH))
    h = 1e-6 * kH
    slope = (_alpha(p, kH + h) - _alpha(p, kH - h)) / (2 * h)
    return kH, -nf["omega"] * nf["l1"] / (slope * (4 * kH * abs(nf["q"][0])) ** 2), nf["l1"], slope


def _check_branch(res, kH, c, rel, a_max=np.inf):
    (br,) = res.branches
    assert br.end == "hopf" and not res.special("fold")
    (hopf,) = res.special("hopf")
    assert hopf.value == pytest.approx(kH, rel=1e-12)
    assert hopf.normal_form["coefficient"] == pytest.approx(c, rel=1e-4)
    assert all(k < kH for k in br.values)  # supercritical: the cycles lie below k_H
    smooth = [(k, cy) for k, cy in zip(br.values, br.points) if cy.kind == "smooth"]
    for k, cy in smooth:
        if cy.amplitude > a_max:
            continue
        assert k - kH == pytest.approx(c * cy.amplitude**2, rel=rel)
    return br, hopf, smooth


def test_wet_branch_toward_its_hopf_point_has_no_fold_and_ends_on_the_normal_form():
    """The wet preset from the stick-slip cycle at k = 100 toward its supercritical Hopf point.

    The smooth cycles exist only within 7e-8 N/m of k_H, where the largest multiplier is
    1 - 1.3e-8, about the stiff flow's multiplier accuracy (1e-8): their distance from k_H cannot
    be resolved, so the branch keeps the stick-slip cycles and ends on the normal form after the
    last (within 1e-5 N/m of k_H: 1e-7 relative), saying that it grazes in between.  A noise-borne
    fold, or branch points above k_H (the old failures: +1.4e-8 N/m at A = 4e-5 N; folds at
    k - k_H = -5.4e-9), fail it.
    """
    p = preset("wet")
    kH, c, l1, slope = _normal_form(p, 116.6, 116.7)
    assert l1 < 0 and slope < 0
    res = continue_cycles(p, "k", 100.0, 120.0, start="cycle", progress=False)
    br, hopf, smooth = _check_branch(res, kH, c, rel=0.05)
    assert not smooth and br.points[-1].kind == "stick-slip"
    assert 0 < kH - br.values[-1] < 1e-5 and "grazes" in hopf.note


def test_dry_branch_from_a_smooth_cycle_ends_on_the_normal_form():
    """dry, V = 0.01: from a smooth cycle 18 N/m below k_H, continued in k up to its Hopf point.

    Tolerance 1 % for the cycles of A <= 4e-3 N: the normal form's next term is of relative order
    A^2 (3.7 % at the first cycle, A = 9.3e-3 N; 2.7e-3 at A = 2.6e-3 N; 3.5e-4 at 9.3e-4 N), and
    1e-3 at the last point, the promise of ``HOPF_RESOLUTION``: the branch keeps a cycle only where
    its multipliers lie 1e3 multiplier accuracies (1e-8) from 1.  Without that rule the branch went
    on to A = 7.7e-5 N (|1 - mu| = 1.2e-7, 1.2 % off the normal form) and 2.3e-5 N (9e-9, 44 %).
    """
    p = preset("dry", V=0.01)
    kH, c, _l1, _slope = _normal_form(p, 260.0, 270.0)
    start = continue_cycles(p, "k", 200.0, 300.0, max_points=8, progress=False).branches[0].points[-1]
    res = continue_cycles(p, "k", start.params["k"], 300.0, start="cycle", guess=start, progress=False)
    _br, _hopf, smooth = _check_branch(res, kH, c, rel=1e-2, a_max=4e-3)
    k_last, last = smooth[-1]
    assert k_last - kH == pytest.approx(c * last.amplitude**2, rel=1e-3)

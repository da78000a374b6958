"""The forward model's Jacobian from the compiled sensitivities, against central differences of the forward model.

The sensitivities (``Experiment.friction_jacobian``) carry the start's own dependence on the parameters
(steady sliding at the first velocity, ``d y0/d p = -J^-1 df/dp``): without it the columns of ``mu0`` and ``k``
would be wrong by their whole size.  The reference differentiates the plain forward run (a separate route:
no variational equations, no saltation, no implicit-function step) at rtol 1e-12 with steps of 1e-4 of each
value, where the differences' own error (truncation ~1e-8, rounding ~1e-8 of a column) is far below the bound.
"""
import numpy as np
import pytest
from fitting._synthetic import TRUTH

from granfric.fitting.forward import Experiment
from granfric.fitting.steps import Segments
from granfric.model.catalog import load_model

#: largest error of a column, relative to the column's largest entry (measured: 1.2e-11 .. 1.5e-8 at rtol 1e-10)
JAC_TOL = 1e-6
T = np.arange(0.0, 100.0, 0.25)
SEG = Segments(t=(0.0, 40.0), V=(1.0, 10.0), rms=0.0)


def _differences(exp: Experiment, lab: dict, names) -> np.ndarray:
    cols = []
    for n in names:
        h = 1e-4 * max(abs(lab[n]), 1e-3)
        up, down = {**lab, n: lab[n] + h}, {**lab, n: lab[n] - h}
        cols.append((exp.friction(up) - exp.friction(down)) / (2 * h))
    return np.column_stack(cols)


@pytest.mark.parametrize("per_step, detrend", [("none", False), ("mu0", False), ("none", True)])
def test_sensitivity_jacobian_equals_central_differences(per_step, detrend):
    model = load_model("rate-state-ageing")
    exp = Experiment(model, SEG, T, rtol=1e-10, per_step=per_step, detrend=detrend)
    ref = Experiment(model, SEG, T, rtol=1e-12, per_step=per_step, detrend=detrend)
    lab = {n: TRUTH.get(n, 2e-4) for n in exp.names}
    mu, J = exp.friction_jacobian(lab, exp.names)
    Jd = _differences(ref, lab, exp.names)
    err = np.max(np.abs(J - Jd), axis=0) / np.max(np.abs(Jd), axis=0)
    assert np.all(err <= JAC_TOL), dict(zip(exp.names, err))
    assert np.max(np.abs(mu - exp.friction(lab))) <= 100 * exp.rtol * np.max(np.abs(mu))


def test_a_subset_of_the_parameters_takes_the_same_columns():
    exp = Experiment(load_model("rate-state-ageing"), SEG, T, rtol=1e-10)
    lab = {n: TRUTH[n] for n in exp.names}
    _, full = exp.friction_jacobian(lab, exp.names)
    _, part = exp.friction_jacobian(lab, ["k", "a"])
    assert np.array_equal(part, full[:, [exp.names.index("k"), exp.names.index("a")]])

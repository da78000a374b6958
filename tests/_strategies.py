"""Hypothesis strategies shared by the tests."""
import numpy as np
from hypothesis import strategies as st

from granfric import Params

#: the physical box of the tests (SI): log-uniform ranges around the paper's dry and wet sets, the
#: ratio (beta/R)/(nu/eta) (> 1: a genuine Hopf point), F_d uniform
BOX = {"nu": (10.0, 2e4), "eta": (1e-2, 1e2), "R": (4e-6, 2e-4), "z_m": (4e-6, 2e-5), "m": (1e-3, 5e-2),
       "V": (1e-8, 1e-2), "k": (10.0, 1e4), "A": (1e-8, 1e-6)}
HOPF_RATIO, NO_HOPF_RATIO, F_D = (1.2, 30.0), (0.05, 0.95), (0.0, 0.1)


def _loguniform(lo, hi):
    return st.floats(np.log10(lo), np.log10(hi)).map(lambda e: float(10.0**e))


def _params(values: dict, ratio: float, quasistatic: bool, stress: bool) -> Params:
    """Params from drawn box values: beta from the ratio, m = 0 if quasi-static, A = 0 unless stress."""
    v = dict(values)
    v["beta"] = ratio * v["nu"] * v["R"] / v["eta"]
    v["m"] = 0.0 if quasistatic else v["m"]
    v["A"] = v["A"] if stress else 0.0
    return Params(**v)


@st.composite
def physical_params(draw, hopf=True, quasistatic=False, stress=False):
    """Random physical parameters of :data:`BOX` (SI).

    With ``hopf=True``, beta/R > nu/eta so that a genuine Hopf point exists.
    """
    values = {name: draw(_loguniform(*BOX[name])) for name in ("nu", "eta", "R", "z_m", "m", "V", "k", "A")}
    ratio = draw(st.floats(*(HOPF_RATIO if hopf else NO_HOPF_RATIO)))
    values["F_d"] = draw(st.floats(*F_D))
    return _params(values, ratio, quasistatic, stress)


def sample_physical(rng: np.random.Generator, hopf=True, quasistatic=False, stress=False) -> Params:
    """One point of :data:`BOX` drawn with numpy (for scripts; the tests use :func:`physical_params`)."""
    values = {name: float(10 ** rng.uniform(np.log10(lo), np.log10(hi))) for name, (lo, hi) in BOX.items()}
    values["F_d"] = float(rng.uniform(*F_D))
    return _params(values, float(rng.uniform(*(HOPF_RATIO if hopf else NO_HOPF_RATIO))), quasistatic, stress)

"""Fixtures of the fitting tests: a synthetic velocity step and its fit."""
import numpy as np
import pytest
from fitting._synthetic import START, TRUTH, synthetic_run

from granfric.fitting.lsq import fit
from granfric.fitting.steps import Segments


@pytest.fixture(scope="session")
def synthetic():
    """One step 1 -> 10 um/s at 50 s, 1500 samples to 150 s: every parameter well determined."""
    t = np.arange(0.0, 150.0, 0.1)
    seg = Segments(t=(0.0, 50.0), V=(1.0, 10.0), rms=0.0)
    data, clean = synthetic_run(TRUTH, seg, t)
    return data, seg, clean


@pytest.fixture(scope="session")
def recovered(synthetic):
    data, seg, _ = synthetic
    return fit(data, "rate-state-ageing", segments=seg, start=START)

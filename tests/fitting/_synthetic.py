"""Synthetic velocity-step runs from the forward model (helpers of the fitting tests)."""
import numpy as np

from granfric.fitting.forward import Experiment
from granfric.fitting.labdata import VelocityStep
from granfric.fitting.steps import Segments
from granfric.model.catalog import load_model

TRUTH = {"a": 0.010, "b": 0.013, "Dc": 8.0, "mu0": 0.6, "k": 0.005}     # lab units: 1, 1, um, 1, 1/um
NOISE = 5e-4                                                             # friction, Gaussian, sd
SEED = 3
START = {"a": 0.013, "b": 0.010, "Dc": 12.0, "mu0": 0.601, "k": 0.008}


def synthetic_run(truth, segments, t, *, per_step="none", detrend=False, seed=SEED, noise=NOISE,
                  model="rate-state-ageing"):
    """``(data, clean)``: the forward model at ``truth`` sampled at ``t`` plus Gaussian noise."""
    exp = Experiment(load_model(model), segments, t, detrend=detrend, per_step=per_step)
    clean = exp.friction(truth)
    mu = clean + np.random.default_rng(seed).normal(0.0, noise, t.size)
    return VelocityStep("synthetic", "", t, 0.0, segments.position(t), mu, None, "synthetic"), clean

#: a record that ends 2 s (20 um of load-point slip) after its step, with Dc = 50 um: b and Dc not determined
SHORT_TRUTH = {**TRUTH, "Dc": 50.0}
SHORT_END = 52.0


def short_run():
    """``(data, segments)`` of the too-short record: the step at 50 s, the record ending at 52 s.

    Within 20 um of slip after the step the state of Dc = 50 um has decayed only along its initial,
    linear part (``exp(-x/Dc) ~ 1 - x/Dc``), so the data see ``b/Dc`` and not ``b`` and ``Dc`` apart:
    larger ``Dc`` with proportionally larger ``b`` fits as well, and the profile of ``Dc`` is flat above.
    """
    t = np.arange(0.0, SHORT_END, 0.1)
    seg = Segments(t=(0.0, 50.0), V=(1.0, 10.0), rms=0.0)
    data, _ = synthetic_run(SHORT_TRUTH, seg, t)
    return data, seg


def write_run(path, data) -> None:
    """``data`` as a tab-separated file in the bundled runs' format."""
    rows = np.column_stack([data.t, data.displacement, data.friction])
    np.savetxt(path, rows, delimiter="\t", header="Time(s)\tDispl(microns)\tFriction", comments="", fmt="%.9g")

"""merge_known_states: the samples and the located extrema merged in time order, against a stable sort of both."""
from __future__ import annotations

import numpy as np
import pytest

from granfric.simulation.result import merge_known_states


@pytest.mark.parametrize("n_ext", [0, 1, 2, 30, 66, 67, 256, 3000, 20_000])   # slices below 20,000/300
def test_merge_is_the_stable_sort_of_samples_and_extrema(n_ext):
    rng = np.random.default_rng(n_ext)
    t = np.sort(rng.uniform(0.0, 20.0, 20_000))
    t[100:103] = t[100]                                    # repeated sample times (a transition's two rows)
    y = rng.normal(size=(t.size, 3))
    te = np.sort(np.r_[rng.uniform(0.0, 20.0, n_ext), t[100], t[0], t[-1]])[:n_ext]   # ties with samples
    ye = rng.normal(size=(te.size, 3))
    tk, yk = merge_known_states(t, y, te, ye)
    order = np.argsort(np.r_[t, te], kind="stable")        # a sample before an extremum at the same time
    assert np.array_equal(tk, np.r_[t, te][order])
    assert np.array_equal(yk, np.concatenate([y, ye])[order])

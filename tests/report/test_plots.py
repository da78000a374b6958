"""Figures to bytes in one place, and the force-velocity figure's friction taken from the model."""
import numpy as np
import pytest
from _strategies import physical_params
from hypothesis import given, settings

from granfric.model.params import ParameterError
from granfric.report.figures import _friction
from granfric.report.plots import figure_bytes, pyplot

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture
def fig():
    plt = pyplot()
    f, ax = plt.subplots()
    ax.plot([0, 1], [1, 0])
    yield f
    plt.close(f)


@pytest.mark.parametrize("target", ["png", "out.png", "dir/out.PNG", "no_suffix"])
def test_png_from_a_format_name_a_suffix_or_nothing(fig, target):
    assert figure_bytes(fig, target)[:8] == PNG


def test_other_formats(fig):
    assert figure_bytes(fig, "x.svg").lstrip().startswith(b"<?xml")
    assert figure_bytes(fig, "pdf")[:5] == b"%PDF-"


def test_unknown_format_names_the_path_and_close_still_closes(fig):
    plt = pyplot()
    with pytest.raises(ParameterError, match=r"cannot write a figure to 'out\.xyz'"):
        figure_bytes(fig, "out.xyz", close=True)
    assert not plt.fignum_exists(fig.number)


def test_backend_is_agg():
    import matplotlib
    pyplot()
    assert matplotlib.get_backend().lower() == "agg"


@settings(max_examples=20)
@given(p=physical_params())
def test_friction_is_printed_eq2(p):
    """``_friction`` is lambdified from the model; the expected value is Eq. (2) as printed in the paper."""
    z = np.linspace(0.0, p.z_m, 7)
    v = np.geomspace(1e-9, 1e-1, 7)
    printed = p.F_d - p.beta * (z - p.z_m) / p.R - p.nu * v * (z - p.z_m) / p.R
    got = _friction()(z, v, *p.as_dict().values())
    scale = p.F_d + p.beta * p.z_m / p.R + p.nu * v * p.z_m / p.R
    np.testing.assert_allclose(got, printed, rtol=0, atol=1e-14 * scale.max())

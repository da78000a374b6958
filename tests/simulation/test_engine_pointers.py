"""The pointer intrinsics of ``engine/pointers.py`` and the pointer and array forms of a model's functions.

Independent answers: numpy's own indexing of the same arrays (a pointer reads and writes the entries numpy
sees, at the offsets numpy's strides give), and the model's field and Jacobian evaluated by sympy.
"""
import numpy as np
import pytest
import sympy as sp
from numba import njit
from numba.core.errors import TypingError

from granfric.model.catalog import load_model
from granfric.simulation.engine.field_code import compiled_field
from granfric.simulation.engine.pointers import offset_ptr, row_ptr, vec_ptr
from granfric.simulation.engine.signatures import pointer_form


@njit
def _read_write(a, i, value):
    """Entry ``i`` of ``a``'s memory read through ``vec_ptr``, then ``value`` written there."""
    p = vec_ptr(a)
    old = p[i]
    p[i] = value
    return old


@njit
def _row_entry(a, i, j, value):
    """``a[i, j]`` read through ``row_ptr(a, i)`` and ``offset_ptr``, then ``value`` written there."""
    p = offset_ptr(row_ptr(a, i), j)
    old = p[0]
    p[0] = value
    return old


def test_vec_ptr_reads_and_writes_the_entries_of_the_array():
    a = np.arange(6.0)
    assert _read_write(a, 4, -1.0) == 4.0
    assert a.tolist() == [0.0, 1.0, 2.0, 3.0, -1.0, 5.0]
    m = np.arange(12.0).reshape(3, 4)
    assert _read_write(m, 7, 100.0) == 7.0          # the flat index of (1, 3)
    assert m[1, 3] == 100.0


def test_row_ptr_and_offset_ptr_address_the_entry_of_row_and_column():
    m = np.arange(15.0).reshape(3, 5)
    ref = m.copy()
    for i in range(3):
        for j in range(5):
            assert _row_entry(m, i, j, -ref[i, j]) == ref[i, j]
    np.testing.assert_array_equal(m, -ref)
    rows = np.arange(40.0).reshape(8, 5)[2:6]        # a block of rows: C-contiguous, its own first row
    assert _row_entry(rows, 1, 2, 0.0) == 17.0


def test_a_strided_array_has_no_pointer():
    with pytest.raises(TypingError):
        _read_write(np.arange(10.0)[::2], 0, 0.0)


def test_the_array_form_of_a_model_function_calls_its_pointer_form():
    """lzh's sliding field and Jacobian in the array form (which passes its arrays' pointers, the Jacobian's
    row length that of a wider matrix) against sympy; the pointer form is the array form's ``kernel``."""
    model = load_model("lzh")
    cf = compiled_field(model)
    p = model.values("dry")
    par, V = cf.pack(p), p["V"]
    y = np.array([1.3e-4, 0.7 * V, 0.4 * p["z_m"]])
    ys = model.state_symbols(True)
    f = sp.Matrix([sp.sympify(e).subs(p.subs()) for e in model.field(True)])
    at = dict(zip(ys, y))
    want_f = np.array([float(e.subs(at)) for e in f])
    want_J = np.array(f.jacobian(list(ys)).subs(at).tolist(), dtype=float)
    out = np.empty(3)
    cf.slide(y, par, V, out)
    np.testing.assert_allclose(out, want_f, rtol=1e-13, atol=1e-13 * np.abs(want_f).max())
    J = np.full((3, 7), np.nan)
    cf.slide_jac(y, par, V, J[:, :])
    np.testing.assert_allclose(J[:, :3], want_J, rtol=1e-13, atol=1e-13 * np.abs(want_J).max())
    assert np.isnan(J[:, 3:]).all()                  # the rest of each row is not written
    assert pointer_form(cf.slide) is cf.slide_ptr and pointer_form(cf.slide_ptr) is cf.slide_ptr

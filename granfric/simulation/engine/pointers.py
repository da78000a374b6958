"""Raw pointers into arrays, for the calls between the engine's compiled parts.

A first-class function (:mod:`granfric.simulation.engine.signatures`) is
called through its address, never inlined.  Given arrays, each such call
takes a new reference to every array argument and drops it at the end
(``NRT_incref``/``NRT_decref``, atomic operations), and a view such as
``K[i]`` builds a new array structure with one more reference.  Given raw
pointers (``numba.types.CPointer(float64)``; ``p[i]`` reads and writes entry
``i``) a call costs no reference counting.  The caller keeps the arrays alive
(they are its own locals or arguments), so the pointers stay valid during
the call.

:func:`vec_ptr`
    the address of the first entry of a C-contiguous array (of any
    dimension);
:func:`row_ptr`
    the address of row ``i`` of a C-contiguous 2-D array (``a[i, 0]``);
:func:`offset_ptr`
    ``p + k`` (entry ``k`` of the memory ``p`` points to).

Each is a numba intrinsic: it compiles to a read of the array structure's
``data`` member and an address computation, inline in the caller.

The same cost is paid inside one compiled function wherever numba copies an
array's structure: at each call of a function inlined by numba
(``inline="always"``) that takes arrays, and at some calls of compiled
functions (numba's pruning of the pairs does not reach every one).
:func:`borrow` gives an array whose structure has no owner (numba's
``carray`` of its pointer): its reference counts cost a test, no atomic
operation.  The owner must outlive it: the function that borrows keeps it
(:func:`keep_alive` after the last use of the borrowed array).
"""
from __future__ import annotations

from numba import carray, njit, types
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = ["borrow", "keep_alive", "offset_ptr", "row_ptr", "vec_ptr"]


def _contiguous(arr, ndim: int | None = None) -> bool:
    return isinstance(arr, types.Array) and arr.layout == "C" and (ndim is None or arr.ndim == ndim)


@intrinsic
def vec_ptr(typingctx, arr):
    """The address of ``arr``'s first entry (a C-contiguous array), as a ``CPointer`` of its dtype."""
    if not _contiguous(arr):
        return None

    def codegen(context, builder, signature, args):
        return cgutils.create_struct_proxy(signature.args[0])(context, builder, value=args[0]).data

    return types.CPointer(arr.dtype)(arr), codegen


@intrinsic
def row_ptr(typingctx, arr, i):
    """The address of ``arr[i, 0]`` (a C-contiguous 2-D array), as a ``CPointer`` of its dtype."""
    if not (_contiguous(arr, 2) and isinstance(i, types.Integer)):
        return None

    def codegen(context, builder, signature, args):
        ary = cgutils.create_struct_proxy(signature.args[0])(context, builder, value=args[0])
        cols = cgutils.unpack_tuple(builder, ary.shape, 2)[1]
        row = context.cast(builder, args[1], signature.args[1], types.intp)
        return builder.gep(ary.data, [builder.mul(row, cols)])

    return types.CPointer(arr.dtype)(arr, i), codegen


@intrinsic
def offset_ptr(typingctx, ptr, k):
    """``ptr + k``: the address of entry ``k`` of the memory ``ptr`` points to."""
    if not (isinstance(ptr, types.CPointer) and isinstance(k, types.Integer)):
        return None

    def codegen(context, builder, signature, args):
        return builder.gep(args[0], [context.cast(builder, args[1], signature.args[1], types.intp)])

    return ptr(ptr, k), codegen


@njit(cache=True, inline="always")
def borrow(arr):
    """A C-contiguous array over the memory of ``arr``, with no owner (module docstring)."""
    return carray(vec_ptr(arr), arr.shape)


@njit(cache=True)
def keep_alive(*arrays):
    """Nothing: a use of ``arrays`` after the borrowed views of them are last used, so that numba keeps them."""
    return

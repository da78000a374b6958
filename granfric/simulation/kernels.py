"""Compiled kernels of a model: hybrid stick-slip RK4 for one trajectory and for batches of points.

:func:`kernels_for` returns the kernel module of a model, generated from its
sympy expressions by :mod:`granfric.simulation.codegen` (the model section)
and completed by the numerical method of :mod:`granfric.simulation.kernel_template`.
Its functions work on the packed coefficient vector ``par = pack(params)``
(SI; the parameters, then the parameter-only coefficients of the model's
expressions, listed in ``COEFFICIENTS``):

``pack(params)``
    the packed vector;
``rhs(par, qs, coupled, V, s, v, z)``
    the sliding field (Eq. 1 with the model's friction and evolution; Eqs. 1-3
    and 7 for LZH2000);
``v_qs(par, s, z)``, ``g_static(par, s, z)``
    the quasi-static velocity (force balance k s = F(z, v)) and the release
    function ``k s - F(z, 0)``;
``stuck_state(par, coupled, V, s0, z0, tau)``, ``stuck_dg(par, coupled, V, s, z)``,
``release_time(par, coupled, V, s0, z0, T)``
    the exact stuck phase, the rate of the release function in it, the first release;
``run_traj(...)``, ``run_batch(...)``
    one trajectory with its events, summaries of many points in parallel.

The kernels of LZH2000 are also this module's attributes (``kernels.rhs`` is
``kernels_for().rhs``), loaded on first use.  The phase, event and status
codes the kernels return are those of :mod:`granfric.simulation.codes`.
"""
from __future__ import annotations

from types import ModuleType

from granfric.model.equations import Model
from granfric.simulation.codegen import load_kernels

__all__ = ["KERNEL_NAMES", "kernels_for"]

#: names of a kernel module that are also attributes of this module (the LZH2000 kernels)
KERNEL_NAMES = frozenset({
    "pack", "coef", "rhs", "v_qs", "g_static", "stuck_state", "stuck_state_e", "stuck_rate", "stuck_g_coeffs",
    "stuck_dg", "release_time", "rk4_step", "rk4_spec", "stick_time", "advance_events", "run_traj",
    "_one_point", "run_batch", "drive_velocity", "spring_force", "COEFFICIENTS", "COEFFICIENT_EXPRESSIONS",
    "MODEL_NAME", "FINGERPRINT",
})


def kernels_for(model: Model | None = None) -> ModuleType:
    """The compiled kernels of ``model`` (default :data:`granfric.model.equations.LZH2000`).

    Parameters
    ----------
    model : Model, optional
        A model whose stuck phase has the closed form required by
        :mod:`granfric.simulation.codegen` (otherwise
        :class:`~granfric.simulation.codegen.KernelModelError`).

    Returns
    -------
    module
        Generated once per model and process (compiled code cached on disk by
        numba): ``pack``, ``rhs``, ``v_qs``, ``g_static``, ``stuck_state``,
        ``stuck_dg``, ``release_time``, ``run_traj``, ``run_batch`` and the
        helpers they use, and the coefficient names.
    """
    return load_kernels(model)


def __getattr__(name: str):
    """The LZH2000 kernels as attributes of this module (loaded on first use)."""
    if name in KERNEL_NAMES:
        return getattr(kernels_for(), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

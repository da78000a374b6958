"""The compiled adaptive methods: a driver around the ``run_adaptive`` kernel.

The whole hybrid run happens in the kernel (:mod:`granfric.simulation.adaptive_template`):
adaptive steps of Dormand-Prince 8(5,3) (``"dp8"``) or RODAS4 with the
generated Jacobian (``"rodas4"``), stick events and extrema located on the
method's own continuous solution, the stuck and held phases in closed form.
This module resolves the tolerances, sizes the buffers (grown and the run
repeated when one fills), turns the codes into words and sorts the extrema
and phase-boundary states into an :class:`~granfric.simulation.contract.Extrema`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from granfric.model.params import ParameterError
from granfric.simulation.codes import EVENT_NAMES, SLIDE, ST_EVBUF, ST_NONFINITE, VTOL_REL
from granfric.simulation.contract import HybridMethod, Problem, RunSpec, Trajectory, Transition
from granfric.simulation.diagnose import nonfinite_error
from granfric.simulation.result import status_message
from granfric.simulation.rk4 import kernel_extrema
from granfric.simulation.scipy_driver import resolve_atol

__all__ = ["DP8", "RODAS4", "CompiledMethod"]

#: first capacity of the output samples, the events and the extremum rows; each grows by
#: BUFFER_GROWTH when it fills (the run is then repeated)
OUTPUT_BUFFER = 1 << 16
EVENT_BUFFER = 4096
EXTREMA_BUFFER = 16384
BUFFER_GROWTH = 8
#: positions of the kernel's results
_R_N_OUT, _R_N_EV, _R_STATS, _R_STATUS, _R_T, _R_STATE, _R_N_X = 3, 8, 9, 10, 11, 12, 14


def _check_tolerance(spec: RunSpec) -> None:
    """The compiled methods need ``rtol`` above a few ulp (the error norm divides by it)."""
    if not spec.rtol >= 1e-15:
        raise ParameterError(f"rtol = {spec.rtol!r}: the compiled adaptive methods need rtol >= 1e-15")


def _run_kernel(problem: Problem, code: int, rtol: float, atol: np.ndarray) -> tuple:
    """``run_adaptive`` with its buffers grown until the output, the events and the extrema fit."""
    K = problem.kernels
    vtol = VTOL_REL * float(np.max(problem.seg_V))
    t_eval = problem.t_eval if problem.t_eval is not None else np.empty(0)
    cap_out = t_eval.size + 1 if t_eval.size else OUTPUT_BUFFER
    cap_ev, cap_x = EVENT_BUFFER, EXTREMA_BUFFER
    while True:
        r = K.run_adaptive(code, problem.par, problem.quasistatic, problem.stick, problem.coupled,
                           problem.y0.copy(), problem.phase0, problem.t_end, rtol, atol, np.inf, problem.seg_t,
                           problem.seg_V, problem.hold, t_eval, cap_out, cap_ev, problem.max_steps, vtol, cap_x)
        if r[_R_STATUS] != ST_EVBUF:
            return r
        if r[_R_N_EV] >= cap_ev:
            cap_ev *= BUFFER_GROWTH
        elif r[_R_N_OUT] >= cap_out:
            cap_out *= BUFFER_GROWTH
        else:
            cap_x *= BUFFER_GROWTH


@dataclass(frozen=True)
class CompiledMethod(HybridMethod):
    """An adaptive method compiled with the model's kernels (contract: :mod:`granfric.simulation.contract`).

    Attributes
    ----------
    name : str
        Key in :data:`granfric.simulation.methods.METHODS`.
    stepper : str
        Name of the kernel module's stepper code (``"M_DP8"``, ``"M_ROS4"``).
    implicit : bool
        Uses the generated Jacobian (counts Jacobians and LU factorisations).

    ``stats``: ``n_steps``, ``n_rejected``, ``n_rhs_evals`` (every field
    evaluation, those of the event and extremum location included),
    ``n_substeps`` (the sub-steps that located them), ``n_jac_evals`` and ``n_lu``
    for the implicit method, ``rtol``, ``atol``.
    """

    name: str
    stepper: str
    implicit: bool

    def run(self, problem: Problem, spec: RunSpec) -> Trajectory:
        """Integrate ``problem`` in the compiled kernel ``run_adaptive``."""
        _check_tolerance(spec)
        atol = resolve_atol(problem, spec.rtol, spec.atol)
        K = problem.kernels
        r = _run_kernel(problem, int(getattr(K, self.stepper)), float(spec.rtol), atol)
        (out_t, out_y, out_ph, n_out, ev_t, ev_k, _, ev_r, n_ev, st, status, t_last, state, x_rows, n_x) = r
        if status == ST_NONFINITE:
            raise nonfinite_error(problem.params, problem.inertia, t_last, state, self.name, None, problem.stick,
                                  problem.model)
        trans = [Transition(float(ev_t[i]), EVENT_NAMES[int(ev_k[i])], float(ev_r[i])) for i in range(n_ev)]
        stats = {"n_steps": int(st[K.S_STEPS]), "n_rhs_evals": int(st[K.S_RHS]), "n_rejected": int(st[K.S_REJ]),
                 "n_substeps": int(st[K.S_SUB])}
        if self.implicit:
            stats.update(n_jac_evals=int(st[K.S_JAC]), n_lu=int(st[K.S_LU]))
        stats.update(rtol=float(spec.rtol), atol=tuple(float(a) for a in atol))
        msg = status_message(int(status), t=t_last, max_steps=problem.max_steps, method=self.name,
                             detail="the step size fell below 16 ulp of t")
        return Trajectory(t=out_t[:n_out].copy(), y=out_y[:n_out].copy(), stuck=out_ph[:n_out] != SLIDE,
                          transitions=trans, stats=stats, status=int(status), message=msg,
                          extrema=kernel_extrema(K, x_rows[:n_x]))


#: the registered instances (:data:`granfric.simulation.methods.METHODS`)
DP8 = CompiledMethod("dp8", "M_DP8", implicit=False)
RODAS4 = CompiledMethod("rodas4", "M_ROS4", implicit=True)

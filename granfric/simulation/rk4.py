"""The fixed-step RK4 method (the paper's, Sec. III): a driver around the compiled ``run_traj`` kernel.

The whole hybrid run (sliding RK4 steps, stick events located inside a step,
the closed-form stuck and held phases) happens in the kernel; this module
sizes its buffers, resolves the step, turns its codes into words, merges the
event points into the output and sorts the located extrema and phase-boundary
states (contract item 6) into an :class:`~granfric.simulation.contract.Extrema`.

Extrema are located on the continuous solution of each step: the cubic Hermite
interpolant through the values and rates at the step's ends (quasi-static: of
s and z, with v = v_qs(s, z) along them).  Their values carry the RK4 error,
O(dt^4); their times O(dt^3) (the interpolant's rate).  A sliding step whose
interpolated v dips to or below 0 while both ends have v > 0 is a grazing
stick event, located before the dip (see :mod:`granfric.simulation.kernel_template`).
"""
from __future__ import annotations

import math

import numpy as np

from granfric.simulation.codes import EV_SLIP, EVENT_NAMES, SLIDE, ST_EVBUF, ST_NONFINITE, VTOL_REL
from granfric.simulation.contract import Extrema, HybridMethod, Problem, RunSpec, Trajectory, Transition
from granfric.simulation.diagnose import nonfinite_error
from granfric.simulation.result import status_message
from granfric.simulation.stiffness import check_rk4_step, default_dt

__all__ = ["MAX_OUT", "RK4", "RK4Method", "kernel_extrema"]

#: rk4 without t_eval/n_out stores at most this many grid points (evenly strided steps)
MAX_OUT = 2_000_000
#: initial capacity of the kernel's event buffer and of its extremum rows (both grown by
#: EVENT_BUFFER_GROWTH when one is full, and the run repeated)
EVENT_BUFFER = 4096
EXTREMA_BUFFER = 16384
EVENT_BUFFER_GROWTH = 8
#: points added to the step-count estimate (the start and the end)
_EXTRA_POINTS = 2
#: spare output slots beyond the strided estimate
_SPARE_OUTPUTS = 3


def _step(problem: Problem, spec: RunSpec) -> float:
    """The RK4 step: ``spec.dt`` (checked against the stability region) or :func:`default_dt`."""
    p, kw = problem.params, {"inertia": problem.inertia, "velocities": problem.velocities, "model": problem.model}
    if spec.dt is None:
        return default_dt(p, problem.t_end, **kw)
    if spec.check_stability:
        check_rk4_step(p, spec.dt, **kw)
    return spec.dt


def _output_plan(problem: Problem, dt: float) -> tuple[np.ndarray, int, int]:
    """Output times for the kernel (empty: every ``stride``-th step), output stride and output capacity."""
    if problem.t_eval is not None:
        return problem.t_eval, 1, problem.t_eval.size + 1
    n_est = int(math.ceil(problem.t_end / dt)) + len(problem.seg_t) + _EXTRA_POINTS
    stride = max(1, int(math.ceil(n_est / MAX_OUT)))
    return np.empty(0), stride, n_est // stride + _SPARE_OUTPUTS


def _run_kernel(problem: Problem, dt: float, t_eval: np.ndarray, stride: int, cap_out: int) -> tuple:
    """``run_traj`` with the event and extremum buffers grown until they hold every event and extremum."""
    K = problem.kernels
    vtol = VTOL_REL * float(np.max(problem.seg_V))
    cap_ev, cap_x = EVENT_BUFFER, EXTREMA_BUFFER
    while True:
        r = K.run_traj(problem.par, problem.quasistatic, problem.stick, problem.coupled, problem.y0.copy(),
                       problem.phase0, problem.t_end, dt, problem.seg_t, problem.seg_V, problem.hold, t_eval,
                       stride, cap_out, cap_ev, problem.max_steps, vtol, cap_x)
        if r[10] != ST_EVBUF:
            return r
        if r[8] >= cap_ev:
            cap_ev *= EVENT_BUFFER_GROWTH
        else:
            cap_x *= EVENT_BUFFER_GROWTH


def kernel_extrema(K, rows: np.ndarray) -> Extrema:
    """The kernel's extremum and boundary rows (columns ``X_T .. X_KIND``) sorted by time (stably)."""
    order = np.argsort(rows[:, K.X_T], kind="stable")
    r = rows[order]
    return Extrema(t=r[:, K.X_T].copy(), y=r[:, K.X_S:K.X_Z + 1].copy(), var=r[:, K.X_VAR].astype(np.int64),
                   kind=r[:, K.X_KIND].astype(np.int64))


def _merge_events(t, y, stuck, ev_t, ev_k, ev_y):
    """The output grid with the event points inserted in time order (stable: an event before an equal time)."""
    tt = np.concatenate([ev_t, t])
    yy = np.concatenate([ev_y, y])
    ss = np.concatenate([ev_k != EV_SLIP, stuck])
    order = np.argsort(tt, kind="stable")
    return tt[order], yy[order], ss[order]


class RK4Method(HybridMethod):
    """Classical RK4 with a fixed step, compiled (numba); stick events located inside the step.

    ``spec.dt`` is the step (default :func:`~granfric.simulation.stiffness.default_dt`);
    ``spec.rtol``/``spec.atol`` are not used.  Without ``t_eval`` every step is
    stored (at most :data:`MAX_OUT`, evenly strided) and the event points are
    merged in; ``extrema`` holds the located extrema and the phase-boundary states.
    ``stats``: ``dt``, ``n_steps``, ``n_rhs_evals``, ``n_rejected`` (0).
    """

    name = "rk4"
    adaptive = False

    def run(self, problem: Problem, spec: RunSpec) -> Trajectory:
        """Integrate ``problem`` with RK4 (contract: :mod:`granfric.simulation.contract`)."""
        dt = _step(problem, spec)
        t_eval, stride, cap_out = _output_plan(problem, dt)
        (out_t, out_y, out_ph, n_out, ev_t, ev_k, ev_y, ev_r, n_ev, kst, status, t_last, st, x_rows, n_x) = \
            _run_kernel(problem, dt, t_eval, stride, cap_out)
        if status == ST_NONFINITE:
            raise nonfinite_error(problem.params, problem.inertia, t_last, st, self.name, dt, problem.stick,
                                  problem.model)
        trans = [Transition(float(ev_t[i]), EVENT_NAMES[int(ev_k[i])], float(ev_r[i])) for i in range(n_ev)]
        t, y, stuck = out_t[:n_out], out_y[:n_out], out_ph[:n_out] != SLIDE
        if problem.t_eval is None and n_ev:
            t, y, stuck = _merge_events(t, y, stuck, ev_t[:n_ev], ev_k[:n_ev], ev_y[:n_ev])
        stats = {"dt": dt, "n_steps": int(kst[0]), "n_rhs_evals": int(kst[1]), "n_rejected": 0}
        msg = status_message(int(status), t=t_last, max_steps=problem.max_steps, method=self.name)
        return Trajectory(t=t, y=y, stuck=stuck, transitions=trans, stats=stats, status=int(status), message=msg,
                          extrema=kernel_extrema(problem.kernels, x_rows[:n_x]))


#: the registered instance (:data:`granfric.simulation.methods.METHODS` ``["rk4"]``)
RK4 = RK4Method()

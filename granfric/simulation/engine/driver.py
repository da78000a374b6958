"""Python side of the engine: the method table of the compiled steppers and :func:`run`, which sizes the buffers.

:func:`run` calls :func:`granfric.simulation.engine.hybrid.run_hybrid` with
the model's compiled functions, the stepper of ``method`` and the stepper of
the field at rest (the exact flow :func:`~granfric.simulation.engine.affine.affine_step`
where that field is affine, :attr:`~granfric.simulation.engine.field_code.CompiledField.rest_affine`,
else the stepper of ``method``), grows a buffer that fills (by
:data:`BUFFER_GROWTH`, the run repeated) and returns the samples and events as
a :class:`HybridRun`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from granfric.simulation.codes import ST_EVBUF
from granfric.simulation.engine.field_code import CompiledField
from granfric.simulation.engine.signatures import C_FIELD, C_JAC, C_LU, N_COUNTS

__all__ = ["BUFFER_GROWTH", "STEPPERS", "HybridRun", "Stepper", "run"]

#: first capacities of the samples and the events; each grows by BUFFER_GROWTH when it fills
OUTPUT_BUFFER = 1 << 14
EVENT_BUFFER = 1024
BUFFER_GROWTH = 8


@dataclass(frozen=True)
class Stepper:
    """A compiled one-step method: the stepper function, the order of its error estimate, whether it is implicit."""

    name: str
    module: str
    attr: str
    error_order: int
    implicit: bool

    def load(self):
        import importlib

        return getattr(importlib.import_module(self.module), self.attr)


#: the compiled steppers by method name (each module is compiled and cached on its own)
STEPPERS = {
    "dp8": Stepper("dp8", "granfric.simulation.engine.dp8", "dp8_step", 7, False),
    "rodas4": Stepper("rodas4", "granfric.simulation.engine.rodas4", "rodas4_step", 3, True),
    "radau5": Stepper("radau5", "granfric.simulation.engine.radau5", "radau5_step", 3, True),
}


def _affine_step():
    """The exact-flow stepper of an affine field at rest (:mod:`granfric.simulation.engine.affine`)."""
    from granfric.simulation.engine.affine import affine_step

    return affine_step


@dataclass(frozen=True, eq=False)
class HybridRun:
    """Samples, events and counts of one run of the hybrid driver.

    Attributes
    ----------
    t, y, phase : ndarray
        Sample times (s), states ``(s, v, q...)`` (SI) and phase codes (``SLIDE``, ``STUCK``, ``HOLD``).
    ev_t, ev_kind, ev_y, ev_residual : ndarray
        Event times, kinds (``EV_STICK``, ``EV_SLIP``, ``EV_HOLD``), states after the event, residuals.
    status : int
        ``ST_OK`` or the code of :mod:`granfric.simulation.codes` /
        :data:`~granfric.simulation.engine.hybrid.ST_CANNOT_STICK` that stopped the run.
    t_last : float
        The time reached (s).
    n_steps, n_rejected, n_substeps, n_field, n_jac, n_lu : int
        Accepted and rejected steps, sub-steps of event and sample location, evaluations.
    """

    t: np.ndarray
    y: np.ndarray
    phase: np.ndarray
    ev_t: np.ndarray
    ev_kind: np.ndarray
    ev_y: np.ndarray
    ev_residual: np.ndarray
    status: int
    t_last: float
    n_steps: int
    n_rejected: int
    n_substeps: int
    n_field: int
    n_jac: int
    n_lu: int


def run(cf: CompiledField, par: np.ndarray, y0: np.ndarray, phase0: int, t_end: float, method: str, rtol: float,
        atol: np.ndarray, seg_t: np.ndarray, seg_V: np.ndarray, hold_from: float, t_eval: np.ndarray | None,
        max_steps: int, vtol: float, h_max: float = np.inf, lo: np.ndarray | None = None,
        hi: np.ndarray | None = None, section: tuple[float, int, float] | None = None) -> HybridRun:
    """Run the hybrid driver (see the module docstring); ``t_eval`` None: every step is a sample.

    ``lo``, ``hi``: bounds of the state; the run stops at the first step outside them (default none).
    ``section``: ``(v_level, count, t_after)``: the run ends at the ``count``-th upward crossing of
    ``v = v_level`` after ``t_after`` (located; the last sample), each crossing an event of kind
    :data:`~granfric.simulation.engine.hybrid.EV_SECTION`.
    """
    from granfric.simulation.engine import hybrid as H

    st = STEPPERS[method]
    step = st.load()
    rest_step = _affine_step() if cf.rest_affine else step
    grid = np.empty(0) if t_eval is None else np.ascontiguousarray(t_eval, dtype=float)
    n = y0.size
    lo = np.full(n, -np.inf) if lo is None else np.ascontiguousarray(lo, dtype=float)
    hi = np.full(n, np.inf) if hi is None else np.ascontiguousarray(hi, dtype=float)
    sec_v, sec_n, sec_t0 = (0.0, 0, 0.0) if section is None else (float(section[0]), int(section[1]),
                                                                   float(section[2]))
    cap_out = grid.size + 1 if grid.size else OUTPUT_BUFFER
    cap_ev = EVENT_BUFFER
    while True:
        out_t, out_y, out_ph = np.empty(cap_out), np.empty((cap_out, n)), np.empty(cap_out, dtype=np.int64)
        ev_t, ev_k, ev_y, ev_r = np.empty(cap_ev), np.empty(cap_ev, dtype=np.int64), np.empty((cap_ev, n)), \
            np.empty(cap_ev)
        counts = np.zeros(N_COUNTS, dtype=np.int64)
        info = np.zeros(H.N_INFO, dtype=np.int64)
        t_last = H.run_hybrid(step, rest_step, st.error_order, cf.slide, cf.slide_jac, cf.rest, cf.rest_jac, cf.release,
                              cf.model.can_stick, par, np.ascontiguousarray(y0, dtype=float), int(phase0),
                              float(t_end), float(rtol), np.ascontiguousarray(atol, dtype=float), float(h_max),
                              np.ascontiguousarray(seg_t, dtype=float), np.ascontiguousarray(seg_V, dtype=float),
                              float(hold_from), grid, float(vtol), int(max_steps), lo, hi, sec_v, sec_n, sec_t0,
                              out_t, out_y, out_ph, ev_t, ev_k, ev_y, ev_r, counts, info)
        if info[H.I_STATUS] != ST_EVBUF:
            break
        if info[H.I_EVENTS] >= cap_ev:
            cap_ev *= BUFFER_GROWTH
        else:
            cap_out *= BUFFER_GROWTH
    no, ne = int(info[H.I_OUT]), int(info[H.I_EVENTS])
    return HybridRun(t=out_t[:no].copy(), y=out_y[:no].copy(), phase=out_ph[:no].copy(), ev_t=ev_t[:ne].copy(),
                     ev_kind=ev_k[:ne].copy(), ev_y=ev_y[:ne].copy(), ev_residual=ev_r[:ne].copy(),
                     status=int(info[H.I_STATUS]), t_last=float(t_last), n_steps=int(info[H.I_STEPS]),
                     n_rejected=int(info[H.I_REJECTED]), n_substeps=int(info[H.I_SUBSTEPS]),
                     n_field=int(counts[C_FIELD]), n_jac=int(counts[C_JAC]), n_lu=int(counts[C_LU]))

"""Python side of the engine: the method table of the compiled steppers and :func:`run`, which sizes the buffers.

:func:`run` calls :func:`granfric.simulation.engine.hybrid.run_hybrid` with
the model's compiled functions, the stepper of ``method`` and the stepper of
the field at rest (the exact flow :func:`~granfric.simulation.engine.affine.affine_rest_kernel`
where that field is affine, :attr:`~granfric.simulation.engine.field_code.CompiledField.rest_affine`,
else the stepper of ``method``; for ``rk4`` the model's own RK4 steps, :func:`_steppers`), grows a buffer that fills (by
:data:`BUFFER_GROWTH`, the run repeated) and returns the samples and events as
a :class:`HybridRun`.  It calls the driver's compiled entry
(:func:`~granfric.simulation.engine.signatures.compiled_entry`), not its dispatcher:
the dispatcher types every argument at each call (some 75 us of a run's Python on f2, most of it the eight
first-class functions), the entry unboxes each by the one signature, so :func:`run` hands it arrays of exactly
the signature's dtype, dimension and layout.  The driver and the steppers are compiled (or loaded from
numba's cache) when :func:`run` first asks for them, the batch when :func:`run_batch` first does
(:func:`~granfric.simulation.engine.signatures.compiled`).

:func:`run_batch` runs many points of one model in one compiled, parallel call
(:mod:`granfric.simulation.engine.batch`) and returns a summary per point, a
:class:`BatchRun`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numba
import numpy as np

from granfric.model.params import ParameterError
from granfric.simulation.codes import ST_EVBUF
from granfric.simulation.engine.field_code import CompiledField
from granfric.simulation.engine.signatures import (
    C_FIELD,
    C_JAC,
    C_LU,
    N_COUNTS,
    compiled,
    compiled_entry,
    first_class,
    pointer_form,
)

if TYPE_CHECKING:
    from granfric.simulation.engine.variational import CompiledVariational

__all__ = ["BLOCK_STEPPERS", "BUFFER_GROWTH", "FIXED_STEPPERS", "INTERNAL_STEPPERS", "STEPPERS", "BatchRun",
           "HybridRun", "Stepper", "compiled_entry", "run", "run_batch", "stick_mode"]

#: first capacities of the samples and the events; each grows by BUFFER_GROWTH when it fills, and the run is
#: then repeated, so the first capacity is large (np.empty reserves it; only the pages written are used):
#: f2 at rtol 1e-10 has 34,128 samples with rodas4, and repeating it made the run 1.5x slower
OUTPUT_BUFFER = 1 << 17
EVENT_BUFFER = 1024
#: the first capacity of each point's events in a batch (np.empty per point: only the pages written are used):
#: a point whose events fill it runs again from the start; the f12 scene (144 points, rk4, 568 million steps)
#: took 18.8 s of CPU time with 1024, 15.6 s with this (best of 3, load 2.5-3)
BATCH_EVENT_BUFFER = 1 << 14
#: the largest first capacity of the samples of a fixed-step run (sized from its number of steps)
FIXED_STEP_BUFFER = 1 << 25
BUFFER_GROWTH = 8
#: the sample accumulator of run_hybrid, off: every sample is written
_NO_ACC = np.empty(0)


@dataclass(frozen=True)
class Stepper:
    """A compiled one-step method: the stepper function, the order of its error estimate, whether it is implicit,
    whether it takes a fixed step ``dt`` (no error estimate: ``error_order`` is the method's order)."""

    name: str
    module: str
    attr: str
    error_order: int
    implicit: bool
    fixed_step: bool = False

    def load(self):
        """The stepper's array form (an :class:`~granfric.simulation.engine.signatures.ArrayStepper`)."""
        import importlib

        return getattr(importlib.import_module(self.module), self.attr)

    def kernel(self, entry: bool = False, n: int | None = None):
        """The stepper of the pointer contract, which the driver calls (as a first-class function,
        :func:`~granfric.simulation.engine.signatures.first_class` of ``entry``): the one for states of ``n``
        entries where the method has one (:meth:`~granfric.simulation.engine.signatures.ArrayStepper.for_size`)."""
        stepper = self.load()
        return first_class(stepper.kernel if n is None else stepper.for_size(n), entry)


#: the compiled steppers by method name (each module is compiled and cached on its own)
STEPPERS = {
    "dp8": Stepper("dp8", "granfric.simulation.engine.dp8", "dp8_step", 7, False),
    "rodas4": Stepper("rodas4", "granfric.simulation.engine.rodas4", "rodas4_step", 3, True),
    "radau5": Stepper("radau5", "granfric.simulation.engine.radau5", "radau5_step", 3, True),
}
#: steppers :func:`run` takes by name that are not values of ``method=`` (engine_run.METHODS lists STEPPERS):
#: the block steppers of an augmented state whose ``atol`` carries its structure (the block lower triangular
#: linear algebra of :mod:`granfric.simulation.engine.rodas4`, "Augmented systems")
INTERNAL_STEPPERS = {
    "rodas4-blocks": Stepper("rodas4-blocks", "granfric.simulation.engine.rodas4", "rodas4_block_step", 3, True),
    "radau5-blocks": Stepper("radau5-blocks", "granfric.simulation.engine.radau5", "radau5_block_step", 3, True),
}
#: steppers of a fixed step ``dt`` (run and run_batch take them by name, with ``dt``; not among the adaptive
#: methods of engine_run.METHODS)
FIXED_STEPPERS = {
    "rk4": Stepper("rk4", "granfric.simulation.engine.rk4", "rk4_step", 4, False, fixed_step=True),
}
#: the block stepper of each method that has one (the sensitivity runs' choice)
BLOCK_STEPPERS = {"rodas4": "rodas4-blocks", "radau5": "radau5-blocks"}


def _stepper(method: str) -> Stepper:
    """The stepper named ``method`` in any of the tables."""
    for table in (STEPPERS, FIXED_STEPPERS, INTERNAL_STEPPERS):
        if method in table:
            return table[method]
    raise ParameterError(f"method = {method!r}; the engine's steppers: "
                         f"{', '.join([*STEPPERS, *FIXED_STEPPERS, *INTERNAL_STEPPERS])}")


def _fixed_dt(st: Stepper, dt) -> float:
    """The driver's fixed step of ``st``: ``dt`` (finite, > 0) for a fixed-step method, else 0."""
    if not st.fixed_step:
        if dt is not None:
            raise ParameterError(f"dt = {dt!r}: method {st.name!r} controls its step size (dt is for "
                                 f"{', '.join(FIXED_STEPPERS)})")
        return 0.0
    if dt is None or not (np.isfinite(dt) and dt > 0):
        raise ParameterError(f"dt = {dt!r}: method {st.name!r} takes a fixed step, need a finite dt > 0")
    return float(dt)


def _output_capacity(n_grid: int, t_end: float, dt: float, max_steps: int) -> int:
    """The first capacity of the samples: the grid's and one, or for a fixed step ``dt`` every step's sample and
    those of up to :data:`EVENT_BUFFER` events (a repeated run would double the run's time; at most
    :data:`FIXED_STEP_BUFFER`), else :data:`OUTPUT_BUFFER`."""
    if n_grid:
        return n_grid + 1
    if dt > 0.0:
        steps = min(np.ceil(t_end / dt), max_steps, FIXED_STEP_BUFFER)
        return max(OUTPUT_BUFFER, int(steps) + 2 * EVENT_BUFFER)
    return OUTPUT_BUFFER


def _affine_step(entry: bool = False):
    """The exact-flow stepper kernel of an affine field at rest (:mod:`granfric.simulation.engine.affine`): the
    one that keys its cache by the drive velocity, the run's parameters being fixed and its stepper at rest
    having a scratch array of its own."""
    from granfric.simulation.engine.affine import affine_rest_kernel

    return first_class(affine_rest_kernel, entry)


def _steppers(cf, st: Stepper, n: int, entry: bool = False) -> tuple:
    """The stepper kernels of the sliding phase and of the phase at rest of ``cf`` with method ``st`` for a state
    of ``n`` entries, as first-class functions (:func:`~granfric.simulation.engine.signatures.first_class` of
    ``entry``).

    The phase at rest takes the exact flow where its field is affine (:func:`_affine_step`), else the method's
    stepper.  For ``rk4`` a model's own RK4 steps, its fields written in (``rk4_slide_ptr``, ``rk4_rest_ptr``
    of :mod:`~granfric.simulation.engine.field_code`, the same steps as
    :func:`~granfric.simulation.engine.rk4.rk4_kernel` to the bit), where ``cf`` has them (not the augmented
    functions of a variational run).
    """
    slide_rk4, rest_rk4 = getattr(cf, "rk4_slide_ptr", None), getattr(cf, "rk4_rest_ptr", None)
    if st.name == "rk4" and slide_rk4 is not None and rest_rk4 is not None:
        step, at_rest = first_class(slide_rk4, entry), first_class(rest_rk4, entry)
    else:
        step = at_rest = st.kernel(entry, n)
    return step, (_affine_step(entry) if cf.rest_affine else at_rest)


def _rest_run(cf):
    """The loop at rest of a batch run of ``cf`` (its own entry, a first-class function): the model's
    ``rest_run_ptr`` on the exact flow where its field at rest is affine
    (:func:`granfric.simulation.engine.hybrid.run_hybrid`), else
    :func:`~granfric.simulation.engine.hybrid.no_rest_run`."""
    from granfric.simulation.engine import hybrid as H

    own = getattr(cf, "rest_run_ptr", None) if cf.rest_affine else None
    return first_class(H.no_rest_run if own is None else own, True)


def _slide_run(cf, st: Stepper):
    """The sliding loop of a batch run of ``cf`` with method ``st`` (its own entry): the model's RK4 loop
    ``slide_run_ptr`` for ``rk4`` (whose steps are its ``rk4_slide_ptr``, :func:`_steppers`), else
    :func:`~granfric.simulation.engine.hybrid.no_slide_run`."""
    from granfric.simulation.engine import hybrid as H

    own = getattr(cf, "slide_run_ptr", None) if st.name == "rk4" and getattr(cf, "rk4_slide_ptr", None) else None
    return first_class(H.no_slide_run if own is None else own, True)


def stick_mode(can_stick: bool, stick: bool = True) -> int:
    """The hybrid driver's ``stick_mode`` of a model that can (``can_stick``) or cannot stick: its own with
    ``stick``, else ``NO_EVENTS``, the continuation without events (:mod:`~granfric.simulation.engine.hybrid`)."""
    from granfric.simulation.engine import hybrid as H

    if not stick:
        return H.NO_EVENTS
    return H.CAN_STICK if can_stick else H.CANNOT_STICK


def jump_and_mode(cf, stick: bool, jump=None, entry: bool = False):
    """The first-class jump function of a run and its driver's ``stick_mode`` (:func:`stick_mode`): ``jump``
    (a plain jump function, or None for none), or, for a quasi-static reduction kept on its force balance
    (``cf.project``), the projection with :data:`~granfric.simulation.engine.hybrid.PROJECT_V` added to the mode;
    ``entry`` as for :func:`~granfric.simulation.engine.signatures.first_class`."""
    from granfric.simulation.engine import hybrid as H

    mode = stick_mode(cf.model.can_stick, stick)
    if jump is None and hasattr(cf, "project"):
        return first_class(pointer_form(cf.project), entry), mode + H.PROJECT_V
    return first_class(H.no_jump if jump is None else pointer_form(jump), entry), mode


def _model_functions(cf, entry: bool = False) -> tuple:
    """The pointer forms of ``cf``'s sliding field and Jacobian, field at rest and Jacobian, release function (as
    first-class functions, :func:`~granfric.simulation.engine.signatures.first_class` of ``entry``)."""
    return tuple(first_class(pointer_form(f), entry)
                 for f in (cf.slide, cf.slide_jac, cf.rest, cf.rest_jac, cf.release))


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


def run(cf: CompiledField | CompiledVariational, par: np.ndarray, y0: np.ndarray, phase0: int, t_end: float,
        method: str, rtol: float, atol: np.ndarray, seg_t: np.ndarray, seg_V: np.ndarray, hold_from: float,
        t_eval: np.ndarray | None, max_steps: int, vtol: float, h_max: float = np.inf, lo: np.ndarray | None = None,
        hi: np.ndarray | None = None, section: tuple[float, int, float] | None = None, jump=None,
        dt: float | None = None, stick: bool = True) -> HybridRun:
    """Run the hybrid driver (see the module docstring); ``t_eval`` None: every step is a sample.

    ``cf``: the compiled functions (a :class:`CompiledField`, or the augmented functions of
    :mod:`~granfric.simulation.engine.variational`, with the same attributes); ``jump``: the driver's
    jump at events (default :func:`~granfric.simulation.engine.hybrid.no_jump`, a plain run; a quasi-static
    reduction whose functions have ``project``: that, called after each accepted sliding step as well).

    ``lo``, ``hi``: bounds of the state; the run stops at the first step outside them (default none).
    ``section``: ``(v_level, count, t_after)``: the run ends at the ``count``-th upward crossing of
    ``v = v_level`` after ``t_after`` (located; the last sample), each crossing an event of kind
    :data:`~granfric.simulation.engine.hybrid.EV_SECTION`.
    ``dt``: the step of a fixed-step method (:data:`FIXED_STEPPERS`), required there and refused elsewhere.
    ``stick``: False for the continuation without events (no stick, release or grazing event; v may become
    negative; :func:`stick_mode`).
    """
    from granfric.simulation.engine import hybrid as H

    st = _stepper(method)
    fixed_dt = _fixed_dt(st, dt)
    step, rest_step = _steppers(cf, st, np.size(y0))
    slide, slide_jac, rest, rest_jac, release = _model_functions(cf)
    jump, mode = jump_and_mode(cf, stick, jump)
    grid = np.empty(0) if t_eval is None else np.ascontiguousarray(np.ravel(t_eval), dtype=float)
    par, y0, atol = (np.ascontiguousarray(np.ravel(x), dtype=float) for x in (par, y0, atol))
    seg_t, seg_V = (np.ascontiguousarray(np.ravel(x), dtype=float) for x in (seg_t, seg_V))
    hybrid = compiled_entry(H.run_hybrid)
    n = y0.size
    lo = np.full(n, -np.inf) if lo is None else np.ascontiguousarray(np.ravel(lo), dtype=float)
    hi = np.full(n, np.inf) if hi is None else np.ascontiguousarray(np.ravel(hi), dtype=float)
    sec_v, sec_n, sec_t0 = (0.0, 0, 0.0) if section is None else (float(section[0]), int(section[1]),
                                                                   float(section[2]))
    cap_out = _output_capacity(grid.size, float(t_end), fixed_dt, int(max_steps))
    cap_ev = EVENT_BUFFER
    while True:
        out_t, out_y, out_ph = np.empty(cap_out), np.empty((cap_out, n)), np.empty(cap_out, dtype=np.int64)
        ev_t, ev_k, ev_y, ev_r = np.empty(cap_ev), np.empty(cap_ev, dtype=np.int64), np.empty((cap_ev, n)), \
            np.empty(cap_ev)
        counts = np.zeros(N_COUNTS, dtype=np.int64)
        info = np.zeros(H.N_INFO, dtype=np.int64)
        t_last = hybrid(step, rest_step, st.error_order, slide, slide_jac, rest, rest_jac, release, jump,
                        first_class(H.no_rest_run), first_class(H.no_slide_run), mode,
                        par, y0, int(phase0), float(t_end), float(rtol), atol, float(h_max), fixed_dt, seg_t, seg_V,
                        float(hold_from), grid, float(vtol), int(max_steps), lo, hi, sec_v, sec_n, sec_t0, out_t, out_y,
                        out_ph, ev_t, ev_k, ev_y, ev_r, counts, info, _NO_ACC)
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


@dataclass(frozen=True, eq=False)
class BatchRun:
    """Summaries of the points of one :func:`run_batch` (row ``i``: point ``i``).

    Attributes
    ----------
    summary : ndarray, shape (P, N_SUMMARY)
        The summary rows, columns ``S_*`` of :mod:`granfric.simulation.engine.batch`.
    y_last : ndarray, shape (P, n)
        The state of each point's last sample.
    status : ndarray of int, shape (P,)
        ``ST_OK`` or the code that stopped the point's run (as :attr:`HybridRun.status`).
    t_last : ndarray, shape (P,)
        The time reached (s).
    n_steps, n_rejected, n_substeps, n_field, n_jac, n_lu : ndarray of int, shape (P,)
        Per point, as in :class:`HybridRun`.
    """

    summary: np.ndarray
    y_last: np.ndarray
    status: np.ndarray
    t_last: np.ndarray
    n_steps: np.ndarray
    n_rejected: np.ndarray
    n_substeps: np.ndarray
    n_field: np.ndarray
    n_jac: np.ndarray
    n_lu: np.ndarray

    def column(self, name: str) -> np.ndarray:
        """The summary column ``name`` (``"period"``, ``"vmax_l"``, ...: ``S_<NAME>`` of the batch module)."""
        from granfric.simulation.engine import batch as B

        key = "S_" + name.upper()
        if not hasattr(B, key):
            raise KeyError(f"no summary column {name!r}")
        return self.summary[:, getattr(B, key)]


def _per_point(x, n_points: int, width: int | None, name: str) -> np.ndarray:
    """``x`` as a contiguous float array of ``n_points`` rows (of ``width`` columns), a scalar broadcast."""
    shape = (n_points,) if width is None else (n_points, width)
    arr = np.asarray(x, dtype=float)
    try:
        arr = np.broadcast_to(arr if width is None or arr.ndim != 1 or arr.size != n_points else arr[:, None], shape)
    except ValueError:
        raise ParameterError(f"{name} has shape {np.shape(x)}; need {shape} or one that broadcasts to it") from None
    return np.ascontiguousarray(arr)


def _batch_args(cf: CompiledField, pars, y0s, phase0s, t_ends, t_from, t_mid, method: str, rtol: float, atol,
                seg_t, seg_V, hold_from, vtol, lo, hi, section) -> dict:
    """The checked, contiguous per-point arrays of :func:`run_batch` (a one-line ParameterError otherwise)."""
    if method not in STEPPERS and method not in FIXED_STEPPERS:
        raise ParameterError(f"method = {method!r}; the engine's steppers: "
                             f"{', '.join([*STEPPERS, *FIXED_STEPPERS])}")
    y0s = np.ascontiguousarray(np.atleast_2d(np.asarray(y0s, dtype=float)))
    n_points, n = y0s.shape
    if n != cf.n or n_points < 1:
        raise ParameterError(f"y0s has shape {y0s.shape}; need (points >= 1, {cf.n}) for model {cf.model.name!r}")
    pars = _per_point(pars, n_points, len(cf.model.parameter_names), "pars")
    t_ends = _per_point(t_ends, n_points, None, "t_end")
    if not np.all(np.isfinite(t_ends) & (t_ends > 0)):
        raise ParameterError("t_end: every duration must be finite and > 0")
    t_from = _per_point(0.0 if t_from is None else t_from, n_points, None, "t_from")
    t_mid = _per_point(t_from if t_mid is None else t_mid, n_points, None, "t_mid")
    if not np.all((t_from >= 0) & (t_from <= t_mid) & (t_mid <= t_ends)):
        raise ParameterError("t_from, t_mid: need 0 <= t_from <= t_mid <= t_end at every point")
    if not (isinstance(rtol, (int, float)) and 1e-15 <= rtol < 1):
        raise ParameterError(f"rtol = {rtol!r}: need 1e-15 <= rtol < 1")
    atol = _per_point(atol, n_points, n, "atol")
    if not np.all(np.isfinite(atol) & (atol > 0)):
        raise ParameterError("atol: need finite values > 0")
    seg_t = np.ascontiguousarray(np.atleast_1d(np.asarray(seg_t, dtype=float)))
    sec_v, sec_t0 = (0.0, 0.0) if section is None else section
    return dict(pars=pars, y0s=y0s, phase0s=np.ascontiguousarray(np.broadcast_to(phase0s, (n_points,)),
                                                                    dtype=np.int64),
                t_ends=t_ends, t_from=t_from, t_mid=t_mid, atol=atol, seg_t=seg_t,
                seg_V=_per_point(seg_V, n_points, seg_t.size, "seg_V"),
                hold_from=_per_point(hold_from, n_points, None, "hold_from"), vtol=_per_point(vtol, n_points, None,
                                                                                             "vtol"),
                lo=_per_point(-np.inf if lo is None else lo, n_points, n, "lo"),
                hi=_per_point(np.inf if hi is None else hi, n_points, n, "hi"),
                sec_v=_per_point(sec_v, n_points, None, "section level"),
                sec_t0=_per_point(sec_t0, n_points, None, "section start"), sec_on=section is not None)


def run_batch(cf: CompiledField, pars, y0s, phase0s, t_ends, method: str, rtol: float, atol, seg_t, seg_V, *,
              t_from=None, t_mid=None, hold_from=np.inf, vtol=0.0, max_steps: int = 10_000_000,
              h_max: float = np.inf, lo=None, hi=None, section: tuple | None = None, dt=None,
              stick: bool = True) -> BatchRun:
    """Run many points of one model in one compiled call (:mod:`granfric.simulation.engine.batch`).

    Each point is the run :func:`run` would make with its row of each per-point argument (``t_eval``
    None, every step a sample) and gets a summary row instead of its samples.

    Parameters
    ----------
    cf : CompiledField
    pars, y0s : array_like, shape (P, n_par), (P, n)
        Packed parameters (:meth:`CompiledField.pack`) and start states; ``y0s`` fixes ``P``.
    phase0s : int or array_like of int
        Start phases (``SLIDE``, ``STUCK``, ``HOLD``).
    t_ends : float or array_like
        Durations (s), > 0.
    method : str
        A key of :data:`STEPPERS`.
    rtol : float
    atol : float or array_like, shape (P, n) or (n,)
    seg_t, seg_V : array_like
        Drive segments: start times (shared, the first 0) and velocities, shape (P, n_seg), (P,) or (n_seg,).
    t_from, t_mid : float or array_like, optional
        The summary window's start (default 0) and split (default ``t_from``), ``t_from <= t_mid <= t_end``.
    hold_from, vtol, max_steps, h_max, lo, hi
        As for :func:`run`, per point or shared.
    section : (float or array_like, float or array_like), optional
        ``(v_level, t_after)``: count the upward crossings of ``v = v_level`` after ``t_after`` (the
        run does not end at one).
    dt : float or array_like, optional
        The step per point (s) of a fixed-step method (:data:`FIXED_STEPPERS`), required there.
    stick : bool
        False: every point is the continuation without events (:func:`stick_mode`).

    Returns
    -------
    BatchRun
        A point whose event buffer fills is run again with a larger one (by :data:`BUFFER_GROWTH`);
        a point that stops early keeps its status and does not affect the others.
    """
    from granfric.simulation.engine import batch as B
    from granfric.simulation.engine import hybrid as H

    a = _batch_args(cf, pars, y0s, phase0s, t_ends, t_from, t_mid, method, rtol, atol, seg_t, seg_V, hold_from, vtol,
                    lo, hi, section)
    if not (isinstance(max_steps, (int, np.integer)) and max_steps > 0):
        raise ParameterError(f"max_steps = {max_steps!r}: need a positive integer")
    st = _stepper(method)
    n_points, n = a["y0s"].shape
    if st.fixed_step:
        a["dts"] = _per_point(np.nan if dt is None else dt, n_points, None, "dt")
        for x in a["dts"]:
            _fixed_dt(st, x)
    else:
        a["dts"] = np.full(n_points, _fixed_dt(st, dt))
    step, rest_step = _steppers(cf, st, n, entry=True)       # one long call: the functions' own entries
    slide, slide_jac, rest, rest_jac, release = _model_functions(cf, entry=True)
    jump, mode = jump_and_mode(cf, stick, entry=True)
    # the loop of a projected run is the step loop, which projects after each step
    slide_run = first_class(H.no_slide_run, True) if hasattr(cf, "project") else _slide_run(cf, st)
    summary, y_last = np.full((n_points, B.N_SUMMARY), np.nan), np.full((n_points, n), np.nan)
    infos, counts = np.zeros((n_points, H.N_INFO), dtype=np.int64), np.zeros((n_points, N_COUNTS), dtype=np.int64)
    t_last = np.zeros(n_points)
    todo, cap_ev = np.arange(n_points), BATCH_EVENT_BUFFER
    while todo.size:
        sub = {k: (np.ascontiguousarray(v[todo]) if isinstance(v, np.ndarray) and k != "seg_t" else v)
               for k, v in a.items()}
        m = todo.size
        s_sum, s_y = np.empty((m, B.N_SUMMARY)), np.empty((m, n))
        s_inf, s_cnt, s_t = np.zeros((m, H.N_INFO), dtype=np.int64), np.zeros((m, N_COUNTS), dtype=np.int64), \
            np.empty(m)
        chunk = numba.set_parallel_chunksize(B.POINTS_PER_CHUNK)
        try:
            compiled(B.run_batch)(step, rest_step, st.error_order, slide, slide_jac, rest, rest_jac, release,
                        jump, _rest_run(cf), slide_run, mode,
                        sub["pars"], sub["y0s"],
                        sub["phase0s"], sub["t_ends"], sub["t_from"], sub["t_mid"], float(rtol), sub["atol"],
                        float(h_max), sub["dts"], sub["seg_t"], sub["seg_V"], sub["hold_from"], sub["vtol"],
                        int(max_steps), sub["lo"], sub["hi"], sub["sec_v"], bool(sub["sec_on"]), sub["sec_t0"],
                        int(cap_ev), s_sum, s_y, s_inf, s_cnt, s_t)

        finally:
            numba.set_parallel_chunksize(chunk)
        summary[todo], y_last[todo], infos[todo], counts[todo], t_last[todo] = s_sum, s_y, s_inf, s_cnt, s_t
        todo = todo[s_inf[:, H.I_STATUS] == ST_EVBUF]
        cap_ev *= BUFFER_GROWTH
    return BatchRun(summary=summary, y_last=y_last, status=infos[:, H.I_STATUS].copy(), t_last=t_last,
                    n_steps=infos[:, H.I_STEPS].copy(), n_rejected=infos[:, H.I_REJECTED].copy(),
                    n_substeps=infos[:, H.I_SUBSTEPS].copy(), n_field=counts[:, C_FIELD].copy(),
                    n_jac=counts[:, C_JAC].copy(), n_lu=counts[:, C_LU].copy())

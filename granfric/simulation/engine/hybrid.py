"""The stick-slip phase machine, written once over a stepper and a model's compiled functions.

:func:`run_hybrid` integrates ``y = (s, v, q...)`` from t = 0 to ``t_end`` in
three phases (codes of :mod:`granfric.simulation.codes`):

``SLIDE``
    the model's sliding field; ends where ``v`` reaches 0 from above: at the
    end of a step (``v1 < 0``), or inside one whose ends have ``v > 0`` when
    the acceleration turns from negative to positive and the minimum of ``v``
    lies at or below 0 (a grazing contact).  At ``v = 0`` the slider sticks if
    the spring does not beat static friction (``g = k s - F(0, q) < 0``) and
    slides on otherwise; a model that cannot stick stops the run there
    (status ``ST_CANNOT_STICK``).  Which of the two, or neither, is the run's
    ``stick_mode``: :data:`CAN_STICK`, :data:`CANNOT_STICK`, or
    :data:`NO_EVENTS`, the continuation without events: no stick and no grazing
    contact is looked for, the sliding field is integrated as it is and v may
    become negative (a field that is not finite there stops the run,
    ``ST_NONFINITE``).
``STUCK``
    the field at rest ``(V, 0, G(0, q, s)...)``, integrated by the stepper
    ``rest_step``; ends where ``g`` reaches 0 from below (the release).
``HOLD``
    from ``hold_from`` on the drive is stopped (``V = 0``).  A model that can
    stick holds the slider too: the field at rest with ``V = 0`` (the spring
    force stays constant, the state relaxes), integrated by ``rest_step``; in
    a model that cannot stick, and in a run without events, the slider keeps
    creeping and the spring relaxes: the sliding field with ``V = 0``,
    integrated by ``step``.  No event ends it.

``step`` is the run's method; ``rest_step`` is the stepper of the field at
rest: the exact flow :func:`~granfric.simulation.engine.affine.affine_step`
where that field is affine in the state, else ``step`` itself (the driver's
choice, :func:`granfric.simulation.engine.driver.run`).  Every step, sub-step,
located event and sample of a phase is taken by the phase's stepper.  In a
run whose samples go to the accumulator (a batch point) the fixed steps at
rest go on from the exact flow's cached matrix in the model's own loop
``rest_run`` (``rest_run_ptr`` of :mod:`~granfric.simulation.engine.field_code`:
the stepper's steps to the bit, no call per step), and the fixed RK4 sliding
steps in its loop ``slide_run`` (``slide_run_ptr``, ``rk4_slide_ptr``'s steps)
until a step holds an event, an extremum or a section crossing, each folded
into the accumulator one piece of the window at a time.

Drive segments (``seg_t``, ``seg_V``: start times and velocities) and the hold
are step boundaries; the start of each segment after the first is recorded
(kind ``EV_DRIVE``).  Every extremum of v (its rate turns), of s (v
crosses V) and of each state variable q_i (its rate turns) inside a
piece is located and recorded (kind ``EV_EXTREMUM``, residual the code
:func:`extremum_code` of the column and the kind).  A Poincaré section ``v = sec_v``
crossed upward while sliding is an event too when ``sec_n > 0``: each
crossing after ``sec_t0`` is located and recorded (kind ``EV_SECTION``), and
the run ends at the ``sec_n``-th, with the located crossing as its last
sample.  Events are located on the phase stepper's own sub-steps: the event
function at ``tau`` is evaluated on one step of length ``tau`` from the step's
start, and the root is bracketed by the Illinois method; the output samples of
a grid ``t_eval`` are sub-steps too, so every sample and event has the
stepper's own accuracy.  An extremum is first guessed on the piece's cubic
Hermite interpolant (the states and rates at its ends): where the cubic's
excursion beyond the ends is within :data:`EXCURSION_SCALES` error scales
``atol_j + rtol |y_j|`` of the column, the guess is kept (its value is then
within the tolerance; near a stable fixed point the rates are round-off, which
sub-steps would resolve as noise), else it is located on sub-steps (f2 at rtol
1e-6 with dp8: 361 sub-steps instead of 598, 35,200 field evaluations instead
of 38,000).  Without a grid every accepted step is a sample.
Step-size control: ``h_new = h min(5, max(0.2, 0.9 err^(-1/(order + 1))))``,
``h_new = 5 h`` after a step whose error norm is 0 (every step of the exact
flow), at most ``h_max``.  With a fixed step ``dt > 0`` (a method without an
error estimate, :mod:`~granfric.simulation.engine.rk4`) every step is ``dt``,
shortened only to end on a drive boundary or the hold, and the next one starts
``dt`` after a located event; no step is rejected, and a state or field that
is not finite stops the run (``ST_NONFINITE``).

A ``stick_mode`` plus :data:`PROJECT_V` projects the state after each accepted
sliding step without an event: ``jump(JUMP_PROJECT, y, par, V)`` sets v back on
the force balance of a quasi-static reduction whose reduced field is evaluated
at the balance's velocity (``project_ptr`` of
:mod:`~granfric.simulation.engine.field_code`), before the step's samples are
taken; the fused loops of a batch point do not project.

At a stick, a release and (for a model that can stick) the hold, once the
driver has set ``v = 0``, it calls ``jump(kind, y, par, V)`` (``V`` the drive
velocity of the phase that ends): :func:`no_jump` for a plain run, the
saltation of the sensitivities for a run of the augmented state
(:mod:`granfric.simulation.engine.variational`, whose functions read the
first n entries of ``y`` as the state, as the event logic does).

The driver and the steppers are compiled once for every model (the model's
functions and the steppers are first-class function arguments), each when a
run first needs it, not at import
(:func:`~granfric.simulation.engine.signatures.compiled`: :func:`run_hybrid`,
:func:`no_jump`, :func:`no_rest_run` and :func:`no_slide_run` carry their one
signature as a mark, :func:`~granfric.simulation.engine.signatures.on_first_use`).
"""
from __future__ import annotations

import math
import warnings

import numpy as np
from numba import njit, types
from numba.core.errors import NumbaExperimentalFeatureWarning

from granfric.simulation.codes import (
    EV_HOLD,
    EV_SLIP,
    EV_STICK,
    HOLD,
    MAX_ZERO_PHASES,
    SLIDE,
    ST_CHATTER,
    ST_EVBUF,
    ST_MAXSTEPS,
    ST_NONFINITE,
    ST_OK,
    ST_SOLVER_FAILED,
    STUCK,
)
from granfric.simulation.engine.affine import (
    N_RUN_STATS,
    REST_RUN,
    REST_RUN_SIG,
    RUN_PENDING,
    RUN_SMAX,
    RUN_SMIN,
    RUN_T,
    RUN_VMAX,
    RUN_VMIN,
    cached_flow_row,
)
from granfric.simulation.engine.pointers import borrow, keep_alive, offset_ptr, row_ptr, vec_ptr
from granfric.simulation.engine.rk4 import SLIDE_RUN, SLIDE_RUN_SIG
from granfric.simulation.engine.signatures import (
    C_FIELD,
    FIELD,
    IVEC,
    JACOBIAN,
    JUMP,
    JUMP_PROJECT,
    JUMP_SIG,
    MAT,
    SCALAR,
    STEP,
    VEC,
    block_structure,
    on_first_use,
)

__all__ = [
    "A_HOLD_L",
    "A_N",
    "A_N_E",
    "A_N_L",
    "A_PHASE_LAST",
    "A_QMAX",
    "A_QMIN",
    "A_SMAX",
    "A_SMIN",
    "A_STUCK_L",
    "A_T_FROM",
    "A_T_LAST",
    "A_T_MID",
    "A_VMAX",
    "A_VMAX_E",
    "A_VMAX_L",
    "A_VMIN",
    "A_VMIN_E",
    "A_VMIN_L",
    "A_XSMAX",
    "A_XSMIN",
    "A_XVMAX_E",
    "A_XVMAX_L",
    "A_XVMIN_E",
    "A_XVMIN_L",
    "CANNOT_STICK",
    "CAN_STICK",
    "EV_DRIVE",
    "EV_EXTREMUM",
    "EV_SECTION",
    "I_EVENTS",
    "I_OUT",
    "I_REJECTED",
    "I_STATUS",
    "I_STEPS",
    "I_SUBSTEPS",
    "NO_EVENTS",
    "N_ACC",
    "N_INFO",
    "PROJECT_V",
    "ST_CANNOT_STICK",
    "ST_RANGE",
    "X_S_MAX",
    "X_S_MIN",
    "X_V_MAX",
    "X_V_MIN",
    "extremum_code",
    "no_jump",
    "no_rest_run",
    "no_slide_run",
    "run_hybrid",
]

# numba marks first-class function types experimental and says so at every compilation of the driver; the
# engine is built on them (module docstring) and its tests check what they compute, so the notice is not shown
warnings.filterwarnings("ignore", message="First-class function type feature is experimental",
                        category=NumbaExperimentalFeatureWarning)

#: status: v reached 0 in a model whose static friction is not finite
ST_CANNOT_STICK = 6
#: ``stick_mode`` of :func:`run_hybrid`: what v reaching 0 while sliding does (module docstring): the run stops
#: (a model whose static friction is not finite), the tie rule decides between sticking and sliding on (a model
#: that can stick), or nothing (the continuation without events: no stick and no grazing event)
CANNOT_STICK, CAN_STICK, NO_EVENTS = 0, 1, 2
#: added to ``stick_mode``: after each accepted sliding step the driver calls ``jump(JUMP_PROJECT, y, par, V)``,
#: which sets v back on an algebraic constraint (the force balance of a quasi-static reduction)
PROJECT_V = 4
#: status: a state variable left the bounds ``[lo, hi]`` given to the run (its last sample is outside)
ST_RANGE = 7
#: entries of the ``info`` array: status, samples written, events written, steps, rejected steps, sub-steps
I_STATUS, I_OUT, I_EVENTS, I_STEPS, I_REJECTED, I_SUBSTEPS = 0, 1, 2, 3, 4, 5
N_INFO = 6
#: iterations of the Illinois root finder (each one sub-step)
MAX_ITER = 80
#: a sub-step whose error norm exceeds this is retaken in pieces (:func:`_substep`), at most 2**MAX_HALVINGS
SUBSTEP_MAX_ERR, MAX_HALVINGS = 1.0, 12
#: an extremum whose cubic Hermite guess lies within this many error scales beyond its piece's ends is taken
#: from the cubic (:func:`_hermite_extremum`), else located on sub-steps (the paper's kernels' rule)
EXCURSION_SCALES = 2.0
#: step-size factors: safety, largest growth, largest shrink
SAFETY, GROW, SHRINK = 0.9, 5.0, 0.2
#: event kinds recorded (numbers of :data:`granfric.simulation.codes.EVENT_NAMES`, and the section crossing)
_STICK, _SLIP, _HOLD = EV_STICK, EV_SLIP, EV_HOLD
EV_SECTION = 3
#: an extremum of a state column inside a piece (of any phase), located; its residual is the code of what it is:
#: 2 j for a minimum of column j, 2 j + 1 for a maximum (:func:`extremum_code`)
EV_EXTREMUM = 4
#: the start of a drive segment after the first (a kink of ``ds/dt``: a boundary of the located extrema)
EV_DRIVE = 5
X_S_MIN, X_S_MAX, X_V_MIN, X_V_MAX = 0, 1, 2, 3
#: first event kind of :func:`_value` for the rate of a state variable q_i (column 2 + i): 6 + 2 i, its maximum
#: (the rate positive before it), 7 + 2 i its minimum
_KIND_Q = 6
#: the event kinds of :func:`_value` that :func:`_locate` is called with by name: v, minus the acceleration, minus
#: the release function, the section; int64 values, not literals (numba compiles a function once per literal)
_K_V, _K_VMIN, _K_RELEASE, _K_SECTION = np.int64(0), np.int64(1), np.int64(2), np.int64(3)
#: the columns of s and v as int64 (a literal argument would compile the callee once per literal)
_COL_S, _COL_V = np.int64(0), np.int64(1)


def extremum_code(column: int, maximum: bool) -> int:
    """The residual of an ``EV_EXTREMUM`` event: ``2 column + 1`` for a maximum of the state column, ``2 column``
    for a minimum (``X_S_MIN`` ... ``X_V_MAX`` for s and v)."""
    return 2 * int(column) + (1 if maximum else 0)
#: the sample accumulator ``acc`` of :func:`run_hybrid` (a batch run writes no samples): inputs, the window
#: bounds t_from <= t_mid; then over the samples of [t_from, t_mid] (early) and t >= t_mid (late) the min and max
#: of v and the count, the late samples stuck and held; over t >= t_from the min and max of v and s; the count
#: of all samples, the last one's time and phase; over t >= t_from the min and max of the first state variable
#: (column 2, where there is one); the states at the window's bounds t_from and t_mid inside a piece (:func:`_edges`):
#: the min and max of their v in the early half (t_from, t_mid) and the late one (t_mid), and of their s; the
#: last sample's state follows in acc[N_ACC:]
A_T_FROM, A_T_MID = 0, 1
A_VMIN_E, A_VMAX_E, A_N_E, A_VMIN_L, A_VMAX_L, A_N_L, A_STUCK_L, A_HOLD_L = 2, 3, 4, 5, 6, 7, 8, 9
A_VMIN, A_VMAX, A_SMIN, A_SMAX, A_N, A_T_LAST, A_PHASE_LAST = 10, 11, 12, 13, 14, 15, 16
A_QMIN, A_QMAX, A_XVMIN_E, A_XVMAX_E, A_XVMIN_L, A_XVMAX_L, A_XSMIN, A_XSMAX = 17, 18, 19, 20, 21, 22, 23, 24
N_ACC = 25
#: the steppers' scratch arrays have WORK_BASE_ROWS + WORK_ROWS_PER_DIM n rows and 3n columns, enough for each
#: stepper's own shape: radau5 (32 + 4n, 3n), affine (11n + 11, max(n + 1, 4)), dp8, rodas4 and rk4 fewer; the stepper
#: at rest has one of its own (``rwork``), which keeps the affine flow's cache between its steps
WORK_BASE_ROWS, WORK_ROWS_PER_DIM = 32, 11


@on_first_use(JUMP_SIG)
@njit(cache=True, error_model="numpy")
def no_jump(kind, y, par, V):
    """The jump of a plain run at an event: none (the driver's own reset of v is the whole transition)."""
    return


@on_first_use(REST_RUN_SIG)
@njit(cache=True, error_model="numpy")
def no_rest_run(y, f, par, V, phi, ld, dt, t_stop, tb, k_max, check, lo, hi, y1, f1, stats):
    """The ``rest_run`` of a run without a fused loop at rest: -1, none (the fixed steps at rest go to
    :func:`_rest_steps`)."""
    return -1


@on_first_use(SLIDE_RUN_SIG)
@njit(cache=True, error_model="numpy")
def no_slide_run(y, f, par, V, dt, t_stop, tb, k_max, level, lo, hi, y1, f1, stats):
    """The ``slide_run`` of a run without a fused sliding loop: -1, none (every sliding step goes through the
    stepper)."""
    return -1


@njit(cache=True, error_model="numpy", inline="always")
def _copy(dst, src, offset=0):
    """``dst[offset + j] = src[j]`` for every ``j`` (a loop: a slice assignment would build a view, and take a
    reference to its array)."""
    for j in range(src.size):
        dst[offset + j] = src[j]


@njit(cache=True, error_model="numpy", inline="always")
def _pcopy(dst, src, n):
    """``dst[j] = src[j]`` for ``j < n`` (pointers)."""
    for j in range(n):
        dst[j] = src[j]


@njit(cache=True, error_model="numpy", inline="always")
def _turns(y, f, ys, fs, V, m):
    """Whether v has an extremum (its rate turns), s has one (v crosses V) or a state variable of the ``m``
    state columns has one (its rate turns) in a piece from ``(y, f)`` to ``(ys, fs)``: where
    :func:`_extrema` locates one."""
    a0, a1, v0, v1 = f[1], fs[1], y[1], ys[1]
    if a0 > 0.0 > a1 or a0 < 0.0 < a1 or v0 < V <= v1 or v0 > V >= v1:
        return True
    for j in range(2, m):  # noqa: SIM110 (numba compiles loops, not generator expressions)
        if f[j] > 0.0 > fs[j] or f[j] < 0.0 < fs[j]:
            return True
    return False


@njit(cache=True, error_model="numpy", inline="always")
def _step(step, F, J, y, f, par, V, h, rtol, atol, y1, f1, work, counts):
    """One step of ``step`` on the driver's arrays (their pointers, the structure of ``atol``); the error norm."""
    n = y.size
    return step(F, J, n, block_structure(n, atol), vec_ptr(y), vec_ptr(f), vec_ptr(par), V, h, rtol, vec_ptr(atol),
                vec_ptr(y1), vec_ptr(f1), row_ptr(work, 0), work.shape[1], vec_ptr(counts))


@njit(cache=True, error_model="numpy", inline="always")
def _release(release, y, par):
    """The release function at ``y``."""
    return release(vec_ptr(y), vec_ptr(par))


@njit(cache=True, error_model="numpy")
def _substep(step, F, J, y, f, par, V, tau, rtol, atol, ys, fs, work, counts, info):
    """The state ``ys`` (and field ``fs``) one sub-step ``tau`` after ``y``; ``ys = y`` for ``tau = 0``.

    A sub-step is no longer than an accepted step from the same state, so its error norm is normally
    below 1; where it is not (an implicit stepper's iteration failed, or the field is not finite on
    the way) the sub-step is taken in halves, then quarters, ... (at most ``2**MAX_HALVINGS`` pieces,
    each within the tolerance), never returned unchecked.
    """
    info[I_SUBSTEPS] += 1
    if tau <= 0.0:
        _copy(ys, y)
        _copy(fs, f)
        return
    err = _step(step, F, J, y, f, par, V, tau, rtol, atol, ys, fs, work, counts)
    if err <= SUBSTEP_MAX_ERR:
        return
    yc = y.copy()
    fc = f.copy()
    done = 0.0
    h = 0.5 * tau
    halvings = 1
    while done < tau:
        h = min(h, tau - done)
        err = _step(step, F, J, yc, fc, par, V, h, rtol, atol, ys, fs, work, counts)
        if err <= SUBSTEP_MAX_ERR or halvings >= MAX_HALVINGS:
            _copy(yc, ys)
            _copy(fc, fs)
            done += h
        else:
            h *= 0.5
            halvings += 1


@njit(cache=True, error_model="numpy", inline="always")
def _value(kind, release, ys, fs, par, level):
    """Event function ``kind`` at a sub-step: 0 the velocity, 1 minus the acceleration, 2 minus the release
    function, 3 ``level - v`` (the section), 4 the acceleration, 5 ``v - level``, ``6 + 2 i`` the rate of q_i
    and ``7 + 2 i`` minus it; each positive before its event."""
    if kind >= _KIND_Q:
        r = fs[2 + (kind - _KIND_Q) // 2]
        return r if (kind - _KIND_Q) % 2 == 0 else -r
    if kind == 0:
        return ys[1]
    if kind == 1:
        return -fs[1]
    if kind == 3:
        return level - ys[1]
    if kind == 4:
        return fs[1]
    if kind == 5:
        return ys[1] - level
    return -_release(release, ys, par)


@njit(cache=True, error_model="numpy")
def _locate(kind, step, F, J, release, y, f, par, V, a, fa, b, fb, rtol, atol, ys, fs, work, counts, info, t,
            level):
    """The root in ``(a, b]`` of the event function ``kind`` (positive at ``a``, <= 0 at ``b``), Illinois method.

    ``kind`` is an int64 value at every call, never a literal, and ``level`` is always given: numba compiles a
    function once per literal value and per omitted argument (six copies of this one were compiled).

    Returns the located ``tau`` with ``ys``, ``fs`` the sub-step state and field there.
    """
    side = 0
    tiny = 4.0 * np.finfo(np.float64).eps * max(abs(t) + b, 1e-300)
    c = b
    for _ in range(MAX_ITER):
        if b - a <= tiny:
            break
        c = b - fb * (b - a) / (fb - fa)
        if not (a < c < b):
            c = 0.5 * (a + b)
        _substep(step, F, J, y, f, par, V, c, rtol, atol, ys, fs, work, counts, info)
        r = _value(kind, release, ys, fs, par, level)
        if r == 0.0:
            return c
        if r > 0.0:
            a, fa = c, r
            if side == 1:
                fb *= 0.5
            side = 1
        else:
            b, fb = c, r
            if side == -1:
                fa *= 0.5
            side = -1
    _substep(step, F, J, y, f, par, V, b, rtol, atol, ys, fs, work, counts, info)
    return b


@njit(cache=True, error_model="numpy")
def _event_in_step(phase, can_stick, step, F, J, release, y, f, y1, f1, par, V, h, rtol, atol, vtol, ys, fs, work,
                   counts, info, t):
    """``tau`` of the first event of a step from ``(y, f)`` to ``(y1, f1)`` (state in ``ys``, ``fs``), or -1."""
    if phase == SLIDE:
        if y1[1] < 0.0 and (y[1] > 0.0 or y1[1] < -vtol):
            if y[1] <= 0.0:
                _copy(ys, y)
                _copy(fs, f)
                return 0.0
            return _locate(_K_V, step, F, J, release, y, f, par, V, 0.0, y[1], h, y1[1], rtol, atol, ys, fs, work,
                           counts, info, t, 0.0)
        if can_stick and f[1] < 0.0 < f1[1] and y[1] > 0.0:
            tm = _locate(_K_VMIN, step, F, J, release, y, f, par, V, 0.0, -f[1], h, -f1[1], rtol, atol, ys, fs,
                         work, counts, info, t, 0.0)
            if ys[1] < 0.0:
                vm = ys[1]
                return _locate(_K_V, step, F, J, release, y, f, par, V, 0.0, y[1], tm, vm, rtol, atol, ys, fs,
                               work, counts, info, t, 0.0)
        return -1.0
    if phase == STUCK:
        g1 = _release(release, y1, par)
        if g1 > 0.0:
            g0 = _release(release, y, par)
            if g0 >= 0.0:
                _copy(ys, y)
                _copy(fs, f)
                return 0.0
            return _locate(_K_RELEASE, step, F, J, release, y, f, par, V, 0.0, -g0, h, -g1, rtol, atol, ys, fs,
                           work, counts, info, t, 0.0)
    return -1.0


@njit(cache=True, error_model="numpy", inline="always")
def _record(ev_t, ev_k, ev_y, ev_r, info, t, kind, y, residual):
    """Write an event; False when the event buffer is full."""
    n = info[I_EVENTS]
    if n >= ev_t.size:
        return False
    ev_t[n] = t
    ev_k[n] = kind
    for j in range(y.size):
        ev_y[n, j] = y[j]
    ev_r[n] = residual
    info[I_EVENTS] = n + 1
    return True


@njit(cache=True, error_model="numpy", inline="always")
def _start_hold(jump, can_stick, y, yp, parp, V, ev_t, ev_k, ev_y, ev_r, info, t):
    """The drive stops at ``t``: a model that can stick is held at rest (``v = 0``, the hold's jump); the hold
    event is recorded.  False (status ``ST_EVBUF``) where the event buffer is full."""
    if can_stick:
        y[1] = 0.0
        jump(_HOLD, yp, parp, V)
    if not _record(ev_t, ev_k, ev_y, ev_r, info, t, _HOLD, y, 0.0):
        info[I_STATUS] = ST_EVBUF
        return False
    return True


@njit(cache=True, error_model="numpy", inline="always")
def _hermite(a, b, fa, fb, h, th):
    """The cubic Hermite interpolant of values ``a``, ``b`` and rates ``fa``, ``fb`` at the ends of a piece of
    length ``h``, at ``th h`` (``0 <= th <= 1``)."""
    u = 1.0 - th
    return (1.0 + 2.0 * th) * u * u * a + th * u * u * h * fa + th * th * (3.0 - 2.0 * th) * b - th * th * u * h * fb


@njit(cache=True, error_model="numpy")
def _hermite_extremum(y, f, ys, fs, tau, j, rtol, atol, yx):
    """``tau`` of the extremum of column ``j`` in a piece of length ``tau`` from ``(y, f)`` to ``(ys, fs)``
    (its rate turns) from the piece's cubic Hermite interpolant, with the state there in ``yx``; -1 where the
    cubic's excursion beyond the piece's ends exceeds :data:`EXCURSION_SCALES` error scales
    ``atol_j + rtol |y_j|``, or the cubic of another column leaves its ends' range by as many of its scales
    (module docstring: the extremum is then located on sub-steps).  Over a long step the cubic of a column
    whose rates are round-off strays far beyond the step's error: at steady sliding of rate-state-ageing
    (k = 1000 N/m, V = 1e-7 m/s, a radau5 step of 6300 s) the rate of v at the step's end is round-off, and
    the cubic puts v 5.1e-12 m/s above V where the solution is within 1e-19 m/s of it."""
    a, b, da, db = y[j], ys[j], tau * f[j], tau * fs[j]
    A = 6.0 * (a - b) + 3.0 * (da + db)        # d/dth of the cubic: A th^2 + B th + C, signs of da, db at the ends
    B = -6.0 * (a - b) - 4.0 * da - 2.0 * db
    q = -0.5 * (B + math.copysign(math.sqrt(max(B * B - 4.0 * A * da, 0.0)), B))
    th = q / A if A != 0.0 else -1.0
    if not 0.0 < th < 1.0:
        th = da / q if q != 0.0 else -1.0
    if not 0.0 < th < 1.0:
        return -1.0
    x = _hermite(a, b, f[j], fs[j], tau, th)
    excursion = x - max(a, b) if f[j] > 0.0 else min(a, b) - x
    if excursion > EXCURSION_SCALES * (atol[j] + rtol * max(abs(a), abs(b))):
        return -1.0
    for k in range(y.size):
        yx[k] = _hermite(y[k], ys[k], f[k], fs[k], tau, th)
        slack = EXCURSION_SCALES * (atol[k] + rtol * max(abs(y[k]), abs(ys[k])))
        if not min(y[k], ys[k]) - slack <= yx[k] <= max(y[k], ys[k]) + slack:
            return -1.0
    return th * tau


@njit(cache=True, error_model="numpy")
def _extrema(step, F, J, release, y, f, ys, fs, par, V, tau, rtol, atol, yx, fx, work, counts, info, t, ev_t, ev_k,
             ev_y, ev_r, m):
    """Locate and record the extrema of v (its rate turns), of s (v crosses V) and of the state variables of
    the ``m`` state columns (their rates turn) in a piece ``(t, t + tau]`` from ``(y, f)`` to
    ``(ys, fs)``; False when the event buffer is full."""
    ok = True
    if f[1] > 0.0 > fs[1] or f[1] < 0.0 < fs[1]:
        vmax = f[1] > 0.0
        kind, fa, fb = (4, f[1], fs[1]) if vmax else (1, -f[1], -fs[1])
        tx = _hermite_extremum(y, f, ys, fs, tau, _COL_V, rtol, atol, yx)
        if tx < 0.0:
            tx = _locate(kind, step, F, J, release, y, f, par, V, 0.0, fa, tau, fb, rtol, atol, yx, fx, work, counts,
                         info, t, 0.0)
        ok = _record(ev_t, ev_k, ev_y, ev_r, info, t + tx, EV_EXTREMUM, yx, X_V_MAX if vmax else X_V_MIN)
    if y[1] < V <= ys[1] or y[1] > V >= ys[1]:
        smax = y[1] < V
        kind, fa, fb = (3, V - y[1], V - ys[1]) if smax else (5, y[1] - V, ys[1] - V)
        tx = _hermite_extremum(y, f, ys, fs, tau, _COL_S, rtol, atol, yx)
        if tx < 0.0:
            tx = _locate(kind, step, F, J, release, y, f, par, V, 0.0, fa, tau, fb, rtol, atol, yx, fx, work, counts,
                         info, t, V)
        ok = ok and _record(ev_t, ev_k, ev_y, ev_r, info, t + tx, EV_EXTREMUM, yx, X_S_MAX if smax else X_S_MIN)
    for j in range(2, m):
        if f[j] > 0.0 > fs[j] or f[j] < 0.0 < fs[j]:
            qmax = f[j] > 0.0
            kind = _KIND_Q + 2 * (j - 2) + (0 if qmax else 1)
            fa, fb = (f[j], fs[j]) if qmax else (-f[j], -fs[j])
            tx = _hermite_extremum(y, f, ys, fs, tau, j, rtol, atol, yx)
            if tx < 0.0:
                tx = _locate(kind, step, F, J, release, y, f, par, V, 0.0, fa, tau, fb, rtol, atol, yx, fx, work,
                             counts, info, t, 0.0)
            ok = ok and _record(ev_t, ev_k, ev_y, ev_r, info, t + tx, EV_EXTREMUM, yx, 2 * j + (1 if qmax else 0))
    return ok


@njit(cache=True, error_model="numpy", inline="always")
def _accumulate(acc, t, y, n, phase):
    """Fold a sample into the accumulator ``acc`` (a pointer, layout ``A_*``) instead of writing it."""
    v = y[1]
    if acc[A_T_FROM] <= t <= acc[A_T_MID]:
        acc[A_VMIN_E] = min(acc[A_VMIN_E], v)
        acc[A_VMAX_E] = max(acc[A_VMAX_E], v)
        acc[A_N_E] += 1.0
    if t >= acc[A_T_MID]:
        acc[A_VMIN_L] = min(acc[A_VMIN_L], v)
        acc[A_VMAX_L] = max(acc[A_VMAX_L], v)
        acc[A_N_L] += 1.0
        if phase == STUCK:
            acc[A_STUCK_L] += 1.0
        elif phase == HOLD:
            acc[A_HOLD_L] += 1.0
    if t >= acc[A_T_FROM]:
        acc[A_VMIN] = min(acc[A_VMIN], v)
        acc[A_VMAX] = max(acc[A_VMAX], v)
        acc[A_SMIN] = min(acc[A_SMIN], y[0])
        acc[A_SMAX] = max(acc[A_SMAX], y[0])
        if n > 2:
            acc[A_QMIN] = min(acc[A_QMIN], y[2])
            acc[A_QMAX] = max(acc[A_QMAX], y[2])
    acc[A_N] += 1.0
    acc[A_T_LAST] = t
    acc[A_PHASE_LAST] = phase
    for j in range(n):
        acc[N_ACC + j] = y[j]


@njit(cache=True, error_model="numpy")
def _edges(acc, step, F, J, y, f, par, V, t, t1, rtol, atol, yx, fx, work, counts, info):
    """Fold the states at the window's bounds ``t_from``, ``t_mid`` inside the piece ``(t, t1)`` from ``(y, f)``
    into the accumulator's edge entries (``A_XV*``, ``A_XS*``, ``A_Q*``): each a sub-step of the phase's stepper
    from the piece's start, as a sample of a grid (``yx``, ``fx`` scratch).  Its evaluations are not counted in
    ``counts``, ``info``: the run's counts are those of its steps, events and extrema, as without a window."""
    n = y.size
    for mark in (acc[A_T_FROM], acc[A_T_MID]):
        if not t < mark < t1:
            continue
        _substep(step, F, J, y, f, par, V, mark - t, rtol, atol, yx, fx, work, np.zeros_like(counts),
                 np.zeros_like(info))
        v, s = yx[1], yx[0]
        if mark <= acc[A_T_MID]:
            acc[A_XVMIN_E], acc[A_XVMAX_E] = min(acc[A_XVMIN_E], v), max(acc[A_XVMAX_E], v)
        if mark >= acc[A_T_MID]:
            acc[A_XVMIN_L], acc[A_XVMAX_L] = min(acc[A_XVMIN_L], v), max(acc[A_XVMAX_L], v)
        acc[A_XSMIN], acc[A_XSMAX] = min(acc[A_XSMIN], s), max(acc[A_XSMAX], s)
        if n > 2:
            acc[A_QMIN], acc[A_QMAX] = min(acc[A_QMIN], yx[2]), max(acc[A_QMAX], yx[2])


@njit(cache=True, error_model="numpy", inline="always")
def _write(out, info, t, y, n, phase):
    """Write a sample at ``t`` of the state ``y`` (a pointer to ``n`` entries) to the output ``out`` (a
    :func:`_output`), or fold it into the accumulator when there is one; False when the output buffer is full."""
    out_t, out_y, out_ph, cap, acc, use_acc = out
    if use_acc:
        _accumulate(acc, t, y, n, phase)
        return True
    k = info[I_OUT]
    if k >= cap:
        return False
    out_t[k] = t
    for j in range(n):
        out_y[k * n + j] = y[j]
    out_ph[k] = phase
    info[I_OUT] = k + 1
    return True


@njit(cache=True, error_model="numpy", inline="always")
def _output(out_t, out_y, out_ph, acc):
    """The output of a run as pointers (samples' times, states, phases), its capacity, the accumulator's pointer
    and whether the samples are folded into it (``acc`` not empty)."""
    return vec_ptr(out_t), vec_ptr(out_y), vec_ptr(out_ph), out_t.size, vec_ptr(acc), acc.size > 0


@njit(cache=True, error_model="numpy")
def _samples(t_eval, ie, t, y, f, t1, phase, step, F, J, par, V, rtol, atol, ys, fs, work, counts, info, out,
             include_end):
    """Write the grid samples in ``[t, t1)``, and at ``t1`` itself when ``include_end`` is 1 (0: the piece ends
    at an event, whose time is sampled after the transition); the next grid index.

    ``t1`` is the time the run takes next, not ``t + tau`` recomputed: a piece that ends on a boundary ends
    exactly there (``t + (tb - t)`` may fall an ulp short of ``tb``, and a grid point at ``tb`` would be lost).
    Returns -1 when the output buffer is full.
    """
    while ie < t_eval.size and (t_eval[ie] < t1 or (t_eval[ie] == t1 and include_end == 1)):
        tq = t_eval[ie]
        _substep(step, F, J, y, f, par, V, max(tq - t, 0.0), rtol, atol, ys, fs, work, counts, info)
        if not _write(out, vec_ptr(info), tq, vec_ptr(ys), ys.size, phase):
            return -1
        ie += 1
    return ie


#: what :func:`_rest_steps` ends with: no step pending, a step taken and not committed (in ``y1``, ``f1``), the run
#: stopped (its status set)
_DONE, _PENDING, _STOP = 0, 1, 2


@njit(cache=True, error_model="numpy")
def _rest_steps(stepper, F, J, release, check_release, n, nb, yp, fp, y1p, f1p, parp, V, dt, rtol, atolp, wp, ldw,
                cntp, infop, out, lop, hip, t, tb, max_steps, phase):
    """Fixed steps ``dt`` from ``t`` of a phase at rest (``phase``, no grid), each of them as :func:`_run`'s loop
    takes it when it raises nothing (an accepted step before the boundary ``tb``, finite, inside the bounds, no
    turning rate of a column after v, no release where ``check_release``): sampled at its end, committed to
    ``y``, ``f`` (pointers throughout: the loop's state stays in registers).  Returns the time reached, the
    code (``_DONE`` at ``max_steps`` or when the next step would reach ``tb``; ``_PENDING`` for a step that
    raises something, left in ``y1``, ``f1`` for :func:`_run` with its error norm; ``_STOP`` when the output
    is full) and the last error norm.
    """
    while True:
        err = stepper(F, J, n, nb, yp, fp, parp, V, dt, rtol, atolp, y1p, f1p, wp, ldw, cntp)
        plain = math.isfinite(err) and err <= 1.0
        for j in range(n):
            plain = plain and math.isfinite(y1p[j]) and math.isfinite(f1p[j]) and lop[j] <= y1p[j] <= hip[j]
        for j in range(2, n):
            plain = plain and not (fp[j] > 0.0 > f1p[j] or fp[j] < 0.0 < f1p[j])
        if not plain or (check_release and release(y1p, parp) > 0.0):
            return t, _PENDING, err
        infop[I_STEPS] += 1
        if not _write(out, infop, t + dt, y1p, n, phase):
            infop[I_STATUS] = ST_EVBUF
            return t, _STOP, err
        t = t + dt
        _pcopy(yp, y1p, n)
        _pcopy(fp, f1p, n)
        if infop[I_STEPS] >= max_steps or not dt < tb - t:
            return t, _DONE, err


#: steps of the exact-flow stepper that fill its cache for a step and drive velocity (the first evaluates the
#: Jacobian, the second builds the flow matrix), before :func:`_fused_rest_steps` goes on from the matrix
WARM_STEPS = 2


@njit(cache=True, error_model="numpy", inline="always")
def _next_mark(acc, t):
    """The first bound of the accumulator's window (``t_from``, ``t_mid``) after ``t``, else infinity: the
    samples of ``(t, mark)`` all fall in the same parts of the window (:func:`_fold_run`)."""
    if t < acc[A_T_FROM]:
        return acc[A_T_FROM]
    if t < acc[A_T_MID]:
        return acc[A_T_MID]
    return np.inf


@njit(cache=True, error_model="numpy", inline="always")
def _fold_run(acc, t0, k, stats, y, n, phase):
    """Fold the ``k`` samples of a ``rest_run`` from ``t0`` (each before :func:`_next_mark` of ``t0``; their
    ranges of s and v in ``stats``, the last one's time and state ``stats[RUN_T]``, ``y``) into the accumulator
    ``acc``: what :func:`_accumulate` makes of them one by one."""
    if k == 0:
        return
    if t0 >= acc[A_T_FROM]:
        vlo, vhi = stats[RUN_VMIN], stats[RUN_VMAX]
        if t0 >= acc[A_T_MID]:
            acc[A_VMIN_L], acc[A_VMAX_L] = min(acc[A_VMIN_L], vlo), max(acc[A_VMAX_L], vhi)
            acc[A_N_L] += k
            if phase == STUCK:
                acc[A_STUCK_L] += k
            elif phase == HOLD:
                acc[A_HOLD_L] += k
        else:
            acc[A_VMIN_E], acc[A_VMAX_E] = min(acc[A_VMIN_E], vlo), max(acc[A_VMAX_E], vhi)
            acc[A_N_E] += k
        acc[A_VMIN], acc[A_VMAX] = min(acc[A_VMIN], vlo), max(acc[A_VMAX], vhi)
        acc[A_SMIN], acc[A_SMAX] = min(acc[A_SMIN], stats[RUN_SMIN]), max(acc[A_SMAX], stats[RUN_SMAX])
        if n > 2:                   # no extremum of q inside the loop's steps: its range is that of the ends
            acc[A_QMIN], acc[A_QMAX] = min(acc[A_QMIN], y[2]), max(acc[A_QMAX], y[2])
    acc[A_N] += k
    acc[A_T_LAST] = stats[RUN_T]
    acc[A_PHASE_LAST] = phase
    for j in range(n):
        acc[N_ACC + j] = y[j]


@njit(cache=True, error_model="numpy")
def _fused_rest_steps(rest_run, stepper, F, J, release, check_release, n, nb, yp, fp, y1p, f1p, parp, V, dt, rtol,
                      atolp, wp, ldw, cntp, infop, out, lop, hip, t, tb, max_steps, phase, statsp):
    """:func:`_rest_steps` of a run whose samples go to the accumulator, through the model's ``rest_run`` (the
    contract :data:`~granfric.simulation.engine.affine.REST_RUN_SIG`) on the exact-flow stepper's cached flow
    matrix: the same steps, to the bit, in one loop per piece of the window; :data:`WARM_STEPS` steps of the
    stepper first where its cache does not hold the matrix of ``dt`` and ``V``.  The same returns."""
    row = cached_flow_row(wp, ldw, n, dt, V)
    if row < 0:
        return _rest_steps(stepper, F, J, release, check_release, n, nb, yp, fp, y1p, f1p, parp, V, dt, rtol, atolp,
                           wp, ldw, cntp, infop, out, lop, hip, t, tb, min(max_steps, infop[I_STEPS] + WARM_STEPS),
                           phase)
    acc = out[4]
    statsp[RUN_T] = t
    k = rest_run(yp, fp, parp, V, offset_ptr(wp, row * ldw), ldw, dt, _next_mark(acc, t), tb,
                 max_steps - infop[I_STEPS], check_release, lop, hip, y1p, f1p, statsp)
    pending = statsp[RUN_PENDING] > 0.0
    infop[I_STEPS] += k
    cntp[C_FIELD] += k + 1 if pending else k
    _fold_run(acc, t, k, statsp, yp, n, phase)
    return statsp[RUN_T], (_PENDING if pending else _DONE), 0.0


@njit(cache=True, error_model="numpy")
def _fused_slide_steps(slide_run, n, yp, fp, y1p, f1p, parp, V, dt, cntp, infop, out, lop, hip, t, tb, max_steps,
                       level, statsp):
    """The fixed RK4 sliding steps of a run whose samples go to the accumulator, through the model's
    ``slide_run`` (:data:`~granfric.simulation.engine.rk4.SLIDE_RUN_SIG`): the steps :func:`_run`'s loop takes,
    to the bit, in one loop per piece of the window, until one that raises something (left in ``y1``, ``f1``
    for that loop: an event, an extremum, a section crossing at ``level``, a bound) or the boundary ``tb``.
    The returns of :func:`_rest_steps`."""
    acc = out[4]
    statsp[RUN_T] = t
    k = slide_run(yp, fp, parp, V, dt, _next_mark(acc, t), tb, max_steps - infop[I_STEPS], level, lop, hip, y1p,
                  f1p, statsp)
    pending = statsp[RUN_PENDING] > 0.0
    infop[I_STEPS] += k
    cntp[C_FIELD] += 4 * (k + 1 if pending else k)
    _fold_run(acc, t, k, statsp, yp, n, SLIDE)
    return statsp[RUN_T], (_PENDING if pending else _DONE), 0.0


@njit(cache=True, error_model="numpy", inline="always")
def _phase_field(phase, V, can_stick, step, rest_step, slide, slide_jac, rest, rest_jac, work, rwork):
    """The stepper, the field, its Jacobian, the drive velocity (held: V = 0, see the module docstring) and the
    stepper's scratch array of ``phase``."""
    if phase == SLIDE:
        return step, slide, slide_jac, V, work
    if phase == STUCK:
        return rest_step, rest, rest_jac, V, rwork
    if can_stick:
        return rest_step, rest, rest_jac, 0.0, rwork
    return step, slide, slide_jac, 0.0, work


@njit(cache=True, error_model="numpy", inline="always")
def _initial_step(y, f, span, h_max, rtol, atol):
    """A first step from the field's scale: ``0.01 |y|/|f|`` in the weighted norm, at most ``span`` and ``h_max``."""
    d0 = 0.0
    d1 = 0.0
    n = y.size
    for j in range(n):
        sc = atol[j] + rtol * abs(y[j])
        d0 += (y[j] / sc) ** 2
        d1 += (f[j] / sc) ** 2
    d0 = math.sqrt(d0 / n)
    d1 = math.sqrt(d1 / n)
    h = 1e-6 * span if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    return min(h, span, h_max)


@njit(cache=True, error_model="numpy")
def _curvature_bound(F, y, f, par, V, h0, rtol, atol, order, ys, fs):
    """The first sliding step ``h0`` of :func:`_initial_step` bounded by the second derivative's scale
    (Hairer, Norsett & Wanner, Solving ODEs I, Sec. II.4): ``d2 = |f(y + h0 f) - f| / h0`` in the weighted
    norm (``ys``, ``fs`` scratch), ``h1 = (0.01 / max(|f|, d2))^(1/(order + 1))``: the step ``min(h0, h1)``
    (the reference's ``min(100 h0, h1)`` never longer than ``h0``, so only a run that needs it changes).

    Near an unstable fixed point ``|f|`` alone allows a step of the whole span, and an L-stable implicit
    step that long damps the growing mode its error estimate does not see; ``d2`` carries the Jacobian.
    """
    n = y.size
    for j in range(n):
        ys[j] = y[j] + h0 * f[j]
    F(vec_ptr(ys), vec_ptr(par), V, vec_ptr(fs))
    d1 = 0.0
    d2 = 0.0
    for j in range(n):
        sc = atol[j] + rtol * abs(y[j])
        d1 += (f[j] / sc) ** 2
        d2 += ((fs[j] - f[j]) / sc) ** 2
    big = max(math.sqrt(d1 / n), math.sqrt(d2 / n) / h0)
    if big <= 1e-15:
        return h0
    return min(h0, (0.01 / big) ** (1.0 / (order + 1.0)))


@njit(cache=True, error_model="numpy")
def _run(step, rest_step, order, slide, slide_jac, rest, rest_jac, release, jump, rest_run, slide_run, stick_mode,
         par, y, phase0, t_end, rtol, atol, h_max, dt, seg_t, seg_V, hold_from, t_eval, vtol, max_steps, lo, hi, sec_v,
         sec_n, sec_t0, out_t, out_y, out_ph, ev_t, ev_k, ev_y, ev_r, counts, info, acc, f, y1, f1, ys, fs, work,
         rwork, stats):
    """:func:`run_hybrid` on borrowed arrays (:func:`~granfric.simulation.engine.pointers.borrow`), ``y`` the
    state (``y0`` at the start), ``f`` ... ``rwork`` the driver's scratch (``rwork`` the stepper at rest's).

    The step of a phase without an event is the loop's fast path: it calls no helper that takes arrays (each
    such inlined call costs reference counts of its arrays), only the stepper and the model's functions on the
    pointers taken here, and helpers of pointers and scalars; an event, an extremum, a grid sample or a phase
    change goes to the helpers of arrays.  The fixed steps of a phase at rest without a grid go to
    :func:`_rest_steps` (a small loop, whose state stays in registers), which hands back the first step that
    raises something, taken but not committed, for this loop to go on from; in a run whose samples go to the
    accumulator and whose ``rest_run`` takes them (:func:`_fused_rest_steps`), to the model's loop at rest.
    """
    n = y.size
    project = stick_mode >= PROJECT_V
    mode = stick_mode - PROJECT_V if project else stick_mode
    can_stick = mode == CAN_STICK
    events = mode != NO_EVENTS
    yp, fp, y1p, f1p, ysp, fsp = vec_ptr(y), vec_ptr(f), vec_ptr(y1), vec_ptr(f1), vec_ptr(ys), vec_ptr(fs)
    parp, atolp, cntp, infop = vec_ptr(par), vec_ptr(atol), vec_ptr(counts), vec_ptr(info)
    nb = block_structure(n, atol)
    m = nb if nb > 0 else n             # the model's state columns (the first nb of an augmented state)
    out = _output(out_t, out_y, out_ph, acc)
    grid = t_eval.size > 0
    statsp, lop, hip = vec_ptr(stats), vec_ptr(lo), vec_ptr(hi)
    fused = out[5] and dt > 0.0 and not grid and rest_run(yp, fp, parp, 0.0, yp, 0, dt, 0.0, 0.0, 0, False, lop,
                                                          hip, y1p, f1p, statsp) == 0
    fused_slide = out[5] and dt > 0.0 and not grid and slide_run(yp, fp, parp, 0.0, dt, 0.0, 0.0, 0, 0.0, lop, hip,
                                                                 y1p, f1p, statsp) == 0
    level = sec_v if sec_n > 0 else np.nan
    phase = phase0
    iseg = 0
    while iseg + 1 < seg_t.size and seg_t[iseg + 1] <= 0.0:
        iseg += 1
    V0 = seg_V[iseg]
    stepper, F, J, V, W = _phase_field(phase, V0, can_stick, step, rest_step, slide, slide_jac, rest,
                                       rest_jac, work, rwork)
    wp, ldw = row_ptr(W, 0), W.shape[1]
    F(yp, parp, V, fp)
    t = 0.0
    ie = 0
    if not grid:
        _write(out, infop, 0.0, yp, n, phase)
    else:
        ie = _samples(t_eval, np.int64(0), t, y, f, t, phase, stepper, F, J, par, V, rtol, atol, ys, fs, W, counts,
                      info, out, np.int64(1))
    h = dt if dt > 0.0 else _initial_step(y, f, t_end, h_max, rtol, atol)
    if dt <= 0.0 and phase == SLIDE:
        h = _curvature_bound(F, y, f, par, V, h, rtol, atol, order, ys, fs)
    zero_phases = 0
    n_sec = 0
    expo = -1.0 / (order + 1.0)
    while t < t_end:
        if info[I_STEPS] >= max_steps:
            info[I_STATUS] = ST_MAXSTEPS
            return t
        tb = t_end
        if iseg + 1 < seg_t.size and seg_t[iseg + 1] < tb:
            tb = seg_t[iseg + 1]
        if phase != HOLD and t < hold_from < tb:
            tb = hold_from
        ht = min(h, tb - t)
        at_boundary = ht == tb - t
        if phase != SLIDE and dt > 0.0 and h == dt and not at_boundary and not grid:
            if fused and (phase == STUCK or can_stick):
                t, code, err = _fused_rest_steps(rest_run, stepper, F, J, release, phase == STUCK, n, nb, yp, fp, y1p,
                                                 f1p, parp, V, dt, rtol, atolp, wp, ldw, cntp, infop, out, lop, hip,
                                                 t, tb, max_steps, phase, statsp)
            else:
                t, code, err = _rest_steps(stepper, F, J, release, phase == STUCK, n, nb, yp, fp, y1p, f1p, parp, V,
                                           dt, rtol, atolp, wp, ldw, cntp, infop, out, lop, hip, t, tb, max_steps,
                                           phase)
            if code == _STOP:
                return t
            if code == _DONE:
                continue
            ht = min(h, tb - t)
            at_boundary = ht == tb - t
        elif phase == SLIDE and fused_slide and h == dt and not at_boundary:
            t, code, err = _fused_slide_steps(slide_run, n, yp, fp, y1p, f1p, parp, V, dt, cntp, infop, out, lop, hip,
                                              t, tb, max_steps, level, statsp)
            if code == _DONE:
                continue
            ht = min(h, tb - t)
            at_boundary = ht == tb - t
        else:
            err = stepper(F, J, n, nb, yp, fp, parp, V, ht, rtol, atolp, y1p, f1p, wp, ldw, cntp)
        ok = math.isfinite(err)
        for j in range(n):
            ok = ok and math.isfinite(y1[j]) and math.isfinite(f1[j])
        if not ok and dt > 0.0:
            info[I_STATUS] = ST_NONFINITE
            return t
        if not ok or err > 1.0:
            info[I_REJECTED] += 1
            h = ht * (0.25 if not ok else max(SHRINK, SAFETY * err ** expo))
            if h < 16.0 * np.finfo(np.float64).eps * max(abs(t), 1e-300):
                info[I_STATUS] = ST_NONFINITE if not ok else ST_SOLVER_FAILED
                return t
            continue
        info[I_STEPS] += 1
        if phase == SLIDE:
            maybe = events and ((y1[1] < 0.0 and (y[1] > 0.0 or y1[1] < -vtol))
                                or (can_stick and f[1] < 0.0 < f1[1] and y[1] > 0.0))
        else:
            maybe = phase == STUCK and release(y1p, parp) > 0.0
        tau = -1.0
        if maybe:
            tau = _event_in_step(phase, can_stick, stepper, F, J, release, y, f, y1, f1, par, V, ht, rtol, atol,
                                 vtol, ys, fs, W, counts, info, t)
        event = tau >= 0.0
        if not event:
            tau = ht
            _pcopy(ysp, y1p, n)
            _pcopy(fsp, f1p, n)
            if project and phase == SLIDE:
                jump(JUMP_PROJECT, ysp, parp, V)
        # samples of the piece (t, t_next]
        t_next = tb if (at_boundary and not event) else t + tau
        if grid:
            if ie < t_eval.size and t_eval[ie] <= t_next:
                ie = _samples(t_eval, ie, t, y, f, t_next, phase, stepper, F, J, par, V, rtol, atol, y1, f1, W,
                              counts, info, out, 0 if event else 1)
                if ie < 0:
                    info[I_STATUS] = ST_EVBUF
                    return t
        else:
            if out[5] and (t < acc[A_T_FROM] < t_next or t < acc[A_T_MID] < t_next):
                _edges(acc, stepper, F, J, y, f, par, V, t, t_next, rtol, atol, y1, f1, W, counts, info)
            if not _write(out, infop, t_next, ysp, n, phase):
                info[I_STATUS] = ST_EVBUF
                return t
        if tau > 0.0 and _turns(y, f, ys, fs, V, m) and not _extrema(
                stepper, F, J, release, y, f, ys, fs, par, V, tau, rtol, atol, y1, f1, W, counts, info, t, ev_t, ev_k,
                ev_y, ev_r, m):
            info[I_STATUS] = ST_EVBUF
            return t
        if sec_n > 0 and phase == SLIDE and t + tau > sec_t0 and y[1] < sec_v <= ys[1]:
            tc = _locate(_K_SECTION, stepper, F, J, release, y, f, par, V, 0.0, sec_v - y[1], tau, sec_v - ys[1],
                         rtol, atol, y1, f1, W, counts, info, t, sec_v)
            if t + tc > sec_t0:
                if not _record(ev_t, ev_k, ev_y, ev_r, info, t + tc, EV_SECTION, y1, y1[1] - sec_v):
                    info[I_STATUS] = ST_EVBUF
                    return t
                n_sec += 1
                if n_sec >= sec_n:
                    while info[I_OUT] > 0 and out_t[info[I_OUT] - 1] > t + tc:
                        info[I_OUT] -= 1          # samples past the crossing are not part of the run
                    _write(out, infop, t + tc, y1p, n, phase)
                    info[I_STATUS] = ST_OK
                    return t + tc
        for j in range(n):
            if not (lo[j] <= ys[j] <= hi[j]):
                if grid:
                    _write(out, infop, t + tau, ysp, n, phase)
                info[I_STATUS] = ST_RANGE
                return t + tau
        t = t_next
        _pcopy(yp, ysp, n)
        _pcopy(fp, fsp, n)
        if event:
            zero_phases = zero_phases + 1 if tau == 0.0 else 0
            if zero_phases > MAX_ZERO_PHASES:
                info[I_STATUS] = ST_CHATTER
                return t
            if phase == SLIDE:
                if not can_stick:
                    info[I_STATUS] = ST_CANNOT_STICK
                    return t
                residual = y[1]
                y[1] = 0.0
                if release(yp, parp) < 0.0:
                    phase = STUCK
                    jump(_STICK, yp, parp, V)
                    if not _record(ev_t, ev_k, ev_y, ev_r, info, t, _STICK, y, residual):
                        info[I_STATUS] = ST_EVBUF
                        return t
            else:
                y[1] = 0.0
                phase = SLIDE
                jump(_SLIP, yp, parp, V)
                if not _record(ev_t, ev_k, ev_y, ev_r, info, t, _SLIP, y, release(yp, parp)):
                    info[I_STATUS] = ST_EVBUF
                    return t
            if not grid and not _write(out, infop, t, yp, n, phase):
                info[I_STATUS] = ST_EVBUF
                return t
            if t >= hold_from and phase != HOLD:      # an event on the hold's start: the hold starts with it
                phase = HOLD
                if not _start_hold(jump, can_stick, y, yp, parp, V, ev_t, ev_k, ev_y, ev_r, info, t):
                    return t
        elif at_boundary and t == tb and t < t_end:
            if tb == hold_from and phase != HOLD:
                phase = HOLD
                if not _start_hold(jump, can_stick, y, yp, parp, V, ev_t, ev_k, ev_y, ev_r, info, t):
                    return t
            if iseg + 1 < seg_t.size and seg_t[iseg + 1] <= t:
                while iseg + 1 < seg_t.size and seg_t[iseg + 1] <= t:
                    iseg += 1
                if not _record(ev_t, ev_k, ev_y, ev_r, info, t, EV_DRIVE, y, 0.0):
                    info[I_STATUS] = ST_EVBUF
                    return t
        else:
            if dt > 0.0:
                h = dt
            else:
                h = ht * min(GROW, max(SHRINK, SAFETY * err ** expo)) if err > 0.0 else ht * GROW
                h = min(h, h_max)
            continue
        stepper, F, J, V, W = _phase_field(phase, seg_V[iseg], can_stick, step, rest_step, slide, slide_jac,
                                           rest, rest_jac, work, rwork)
        wp, ldw = row_ptr(W, 0), W.shape[1]
        F(yp, parp, V, fp)
    info[I_STATUS] = ST_OK
    return t


_SIG = types.float64(STEP, STEP, types.int64, FIELD, JACOBIAN, FIELD, JACOBIAN, SCALAR, JUMP, REST_RUN, SLIDE_RUN,
                     types.int64, VEC, VEC,
                     types.int64, types.float64, types.float64, VEC, types.float64, types.float64, VEC, VEC,
                     types.float64, VEC,
                     types.float64, types.int64, VEC, VEC, types.float64, types.int64, types.float64, VEC, MAT, IVEC,
                     VEC, IVEC, MAT, VEC, IVEC, IVEC, VEC)


@on_first_use(_SIG)
@njit(cache=True, error_model="numpy")
def run_hybrid(step, rest_step, order, slide, slide_jac, rest, rest_jac, release, jump, rest_run, slide_run, stick_mode,
               par, y0, phase0, t_end, rtol, atol, h_max, dt, seg_t, seg_V, hold_from, t_eval, vtol, max_steps, lo, hi,
               sec_v, sec_n, sec_t0, out_t, out_y, out_ph, ev_t, ev_k, ev_y, ev_r, counts, info, acc):
    """Integrate the hybrid system from ``(0, y0)`` in ``phase0`` to ``t_end`` (see the module docstring).

    Samples go to ``out_t``, ``out_y``, ``out_ph`` (the grid ``t_eval``, or
    every step when it is empty), or, when ``acc`` is not empty (``N_ACC + n``
    entries, the layout ``A_*``), are folded into ``acc`` and not written (the
    output buffers may then be empty); events to ``ev_t``, ``ev_k``, ``ev_y``,
    ``ev_r`` (the residual: the velocity located at a stick, ``g`` at a
    release); ``info`` gets the status and the counts (``I_*``), ``counts``
    the evaluations.  The run stops (``ST_RANGE``) at the first step that ends
    outside ``[lo, hi]`` (per component, infinite where unbounded), after
    writing a sample there.  With ``sec_n > 0`` it ends at the ``sec_n``-th upward
    crossing of ``v = sec_v`` after ``sec_t0``, the crossing its last sample.
    ``dt > 0`` is a fixed step (module docstring), 0 the step-size control.
    ``stick_mode``: :data:`CAN_STICK`, :data:`CANNOT_STICK` or :data:`NO_EVENTS` (module docstring).
    ``rest_run``: the model's loop at rest on the exact flow (a compiled field's ``rest_run_ptr``, with
    ``rest_step`` the exact-flow stepper), which takes the fixed steps at rest of a run into ``acc``, or
    :func:`no_rest_run`; ``slide_run`` in the same way the model's RK4 loop of the sliding field
    (``slide_run_ptr``, with ``step`` its ``rk4_slide_ptr``), or :func:`no_slide_run`.  Returns the time
    reached.
    """
    y = y0.copy()
    n = y.size
    f, y1, f1, ys, fs = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    work = np.zeros((WORK_BASE_ROWS + WORK_ROWS_PER_DIM * n, 3 * n))
    rwork = np.zeros_like(work)
    stats = np.zeros(N_RUN_STATS)
    b = borrow
    t = _run(step, rest_step, order, slide, slide_jac, rest, rest_jac, release, jump, rest_run, slide_run, stick_mode,
             b(par), b(y), phase0, t_end, rtol, b(atol), h_max, dt, b(seg_t), b(seg_V), hold_from, b(t_eval), vtol,
             max_steps, b(lo), b(hi), sec_v, sec_n, sec_t0, b(out_t), b(out_y), b(out_ph), b(ev_t), b(ev_k), b(ev_y),
             b(ev_r), b(counts), b(info), b(acc), b(f), b(y1), b(f1), b(ys), b(fs), b(work), b(rwork), b(stats))
    keep_alive(y, f, y1, f1, ys, fs, work, rwork, stats)
    return t

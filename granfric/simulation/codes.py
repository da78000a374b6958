"""Integer codes shared by the compiled kernels and the Python drivers, with their meanings.

The kernels return plain integers (numba treats these module constants as
compile-time values); the drivers turn them into words here and nowhere else:
:data:`STATUS_NAMES` (short names, per point of a batch) and
:data:`STATUS_MESSAGES` (the ``status`` sentence of a single run).
"""
from __future__ import annotations

__all__ = [
    "EVENTS_PER_STEP",
    "EVENT_NAMES",
    "EV_HOLD",
    "EV_SLIP",
    "EV_STICK",
    "EXT_BOUNDARY",
    "EXT_KIND_NAMES",
    "EXT_MAX",
    "EXT_MIN",
    "HOLD",
    "MAX_ZERO_PHASES",
    "REGIME_NAMES",
    "REG_FAILED",
    "REG_OSC",
    "REG_STEADY",
    "REG_STICKSLIP",
    "REG_UNDECIDED",
    "SLIDE",
    "STATUS_MESSAGES",
    "STATUS_NAMES",
    "STUCK",
    "ST_CHATTER",
    "ST_EVBUF",
    "ST_MAXSTEPS",
    "ST_NONFINITE",
    "ST_OK",
    "ST_SOLVER_FAILED",
    "VAR_NAMES",
    "VAR_S",
    "VAR_V",
    "VAR_Z",
    "VTOL_REL",
]

#: phases of the hybrid system
SLIDE, STUCK, HOLD = 0, 1, 2

#: kinds of events (transitions)
EV_STICK, EV_SLIP, EV_HOLD = 0, 1, 2
EVENT_NAMES = {EV_STICK: "stick", EV_SLIP: "slip", EV_HOLD: "hold"}

#: status of a run (compiled kernels: 0-4; ST_SOLVER_FAILED: a scipy solver gave up)
ST_OK, ST_NONFINITE, ST_MAXSTEPS, ST_EVBUF, ST_CHATTER, ST_SOLVER_FAILED = 0, 1, 2, 3, 4, 5
STATUS_NAMES = {ST_OK: "success", ST_NONFINITE: "non-finite state", ST_MAXSTEPS: "max_steps reached",
                ST_EVBUF: "event buffer full", ST_CHATTER: "chattering", ST_SOLVER_FAILED: "solver failed"}
#: status sentence of a single run, formatted with ``t`` (s, where the run stopped), ``max_steps``,
#: ``events_per_step``, ``method`` and ``detail`` (the solver's own message)
STATUS_MESSAGES = {
    ST_OK: "success",
    ST_NONFINITE: "state became non-finite after t = {t:.6g} s",
    ST_MAXSTEPS: "max_steps = {max_steps} reached at t = {t:.6g} s (partial result)",
    ST_EVBUF: "event buffer full at t = {t:.6g} s",
    ST_CHATTER: "more than {events_per_step} transitions inside one step at t = {t:.6g} s (chattering); "
                "partial result",
    ST_SOLVER_FAILED: "{method} failed at t = {t:.6g} s: {detail}",
}

#: regimes of a run summary (decided by :func:`granfric.simulation.regime.decide`)
REG_FAILED, REG_STEADY, REG_STICKSLIP, REG_OSC, REG_UNDECIDED = -1, 0, 1, 2, 3
REGIME_NAMES = {REG_STEADY: "steady", REG_STICKSLIP: "stick-slip", REG_OSC: "oscillating",
                REG_UNDECIDED: "undecided", REG_FAILED: "failed"}

#: the state variables, as column indices of ``(s, v, z)``
VAR_S, VAR_V, VAR_Z = 0, 1, 2
VAR_NAMES = {VAR_S: "s", VAR_V: "v", VAR_Z: "z"}
#: kinds of the entries of :class:`granfric.simulation.contract.Extrema`: a located smooth minimum or
#: maximum of one variable, or the state at a phase boundary (transition, drive change, start, end)
EXT_MIN, EXT_BOUNDARY, EXT_MAX = -1, 0, 1
EXT_KIND_NAMES = {EXT_MIN: "min", EXT_BOUNDARY: "boundary", EXT_MAX: "max"}

#: most transitions located inside one step before the run is declared chattering
EVENTS_PER_STEP = 64
#: phases of zero length in a row (a stick and a release at one time, and so on) after which an adaptive run
#: stops as chattering
MAX_ZERO_PHASES = 4
#: the RK4 kernels locate a stick event to ``|v| <= VTOL_REL * V`` (V the largest drive velocity)
VTOL_REL = 1e-13

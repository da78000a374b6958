"""Integer codes shared by the compiled kernels and the Python drivers, with their meanings.

The kernels return plain integers (numba treats these module constants as
compile-time values); the drivers turn them into words here and nowhere else.
"""
from __future__ import annotations

__all__ = [
    "AMP_TOL",
    "DECAY",
    "EVENTS_PER_STEP",
    "EVENT_NAMES",
    "EV_HOLD",
    "EV_SLIP",
    "EV_STICK",
    "HOLD",
    "REGIME_NAMES",
    "REG_FAILED",
    "REG_OSC",
    "REG_STEADY",
    "REG_STICKSLIP",
    "SLIDE",
    "STATUS_NAMES",
    "STUCK",
    "ST_CHATTER",
    "ST_EVBUF",
    "ST_MAXSTEPS",
    "ST_NONFINITE",
    "ST_OK",
]

#: phases of the hybrid system
SLIDE, STUCK, HOLD = 0, 1, 2

#: kinds of events (transitions)
EV_STICK, EV_SLIP, EV_HOLD = 0, 1, 2
EVENT_NAMES = {EV_STICK: "stick", EV_SLIP: "slip", EV_HOLD: "hold"}

#: status of a compiled run
ST_OK, ST_NONFINITE, ST_MAXSTEPS, ST_EVBUF, ST_CHATTER = 0, 1, 2, 3, 4
STATUS_NAMES = {ST_OK: "success", ST_NONFINITE: "non-finite state", ST_MAXSTEPS: "max_steps reached",
                ST_EVBUF: "event buffer full", ST_CHATTER: "chattering"}

#: regimes of a run summary
REG_FAILED, REG_STEADY, REG_STICKSLIP, REG_OSC = -1, 0, 1, 2
REGIME_NAMES = {REG_STEADY: "steady", REG_STICKSLIP: "stick-slip", REG_OSC: "oscillating", REG_FAILED: "failed"}

#: most transitions located inside one step before the run is declared chattering
EVENTS_PER_STEP = 64

#: amplitude of v (max - min over the second half of the window) below which a
#: slide is steady, relative to V
AMP_TOL = 1e-4
#: an oscillation whose v amplitude in the second half of the window is below
#: DECAY times the amplitude of the first half is decaying, i.e. steady
DECAY = 0.8
